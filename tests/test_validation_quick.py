"""The quick validation campaign, run for real: far field alone and two-way coupled, through
``wavecouple validate``'s code (wavecouple.services.validation.campaign).

Asserted for each wave run, against an independent reference:

* crest and trough of the SPH surface η_SPH at the zone centre within 90–110 % of
  the finite-depth theory (Airy for I, Stokes 2nd order for II, the stream function
  for III and IV; ``wavecouple.services.waves``), averaged over the steady window — the campaign's
  tolerance, never loosened;
* the zone's reflection coefficient, seen by the far field upstream by the
  3-gauge least-squares separation, below 10 %: both the total upstream Kr of the
  coupled run (in the 12 s quick records the absorber's reflection has not come
  back, so it is the zone's) and Kr_zone, the part the far-field-alone run does not
  have.

Which waves: ``WAVECOUPLE_VALIDATION_CASES`` (comma-separated, default below: the
part of the quick preset that fits a few minutes on 2 cores); the full quick
campaign is ``wavecouple validate --preset quick`` (see VALIDATION.md for its cost).
``WAVECOUPLE_VALIDATION_DIR``: run folder (default: a pytest temporary folder);
finished runs of identical scenes in it are reused.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from wavecouple.services.broker.reading import open_results
from wavecouple.services.validation import campaign as V
from wavecouple.services.validation.presets import WAVE_CASES

pytestmark = pytest.mark.slow

DEFAULT_CASES = "I,II,III,IV"   # ≈ 5, 3, 2.5 and 2 min on one free core (dp 0.04, 0.05, 0.05, 0.03 m)
CASES = [c.strip() for c in os.environ.get("WAVECOUPLE_VALIDATION_CASES", DEFAULT_CASES).split(",") if c.strip()]


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory):
    return Path(os.environ.get("WAVECOUPLE_VALIDATION_DIR") or tmp_path_factory.mktemp("validation"))


@pytest.fixture(scope="module")
def campaign(campaign_dir):
    out = campaign_dir
    waves = [c for c in CASES if c in WAVE_CASES]
    if not waves:
        pytest.skip("no wave case selected")
    # two campaigns side by side, one per core (each coupled run is one SPH thread, and its far field waits
    # while the SPH steps), each case in its own out/<case>/; the campaign below then reuses every run
    # and writes the summary the tests read
    cost = dict(I=5.0, II=3.0, III=2.5, IV=2.0)   # min on one core (DEFAULT_CASES); longest first, to the lighter half
    halves, load = ([], []), [0.0, 0.0]
    for c in sorted(waves, key=lambda c: -cost.get(c, 3.0)):
        i = load.index(min(load))
        halves[i].append(c)
        load[i] += cost.get(c, 3.0)
    procs = []
    for k, part in enumerate(h for h in halves if h):
        code = (f"from pathlib import Path; from wavecouple.services.validation import campaign as V; "
                f"V.run_validation('quick', {part!r}, Path({str(out)!r}), reuse=True)")
        log = open(out / f"part{k}.log", "w")
        procs.append((subprocess.Popen([sys.executable, "-c", code], stdout=log, stderr=subprocess.STDOUT), log))
    for pr, log in procs:
        pr.wait(timeout=3600)
        log.close()
    V.run_validation("quick", waves, out, reuse=True)
    return json.loads((out / "validation.json").read_text())["results"]


def _case(campaign, case):
    if case not in CASES:
        pytest.skip(f"wave {case} not selected (WAVECOUPLE_VALIDATION_CASES={','.join(CASES)})")
    r = campaign[case]
    assert r.get("rc_coupled") == 0 and r.get("rc_reference") == 0, (r.get("error_coupled"), r.get("error_reference"))
    return r


# Measured on this machine with the shipped defaults (SPH velocity relaxation over 0.3 of the zone at each
# end at 200 1/s, returned-surface relaxation over the same 1.5 m, η-only feedback with the far field's Φ̃
# in the zone rid of its grid-scale modes, layers' Stokes drift bounded):
#   II  (dp 0.05 m): SPH crest 97.6 %, trough 97.2 % of Stokes-2; upstream Kr 0.022, Kr_zone 0.022
#   III (dp 0.05 m): SPH crest 98.1 %, trough 98.6 % of the stream function; Kr 0.021, Kr_zone 0.027
#   I   (dp 0.04 m, H/dp 0.5): SPH crest 92.1 %, trough 92.5 % of Airy; Kr 0.009, Kr_zone 0.007
#   IV  (dp 0.03 m, d/dp 10): SPH crest 96.3 %, trough 96.0 % of the stream function; Kr 0.008, Kr_zone 0.007
# (without the Φ̃ filter: II 97.5 / 97.8 % Kr 0.025, III 98.8 / 97.6 % Kr 0.069, I 91.8 / 92.8 %,
# IV 94.9 / 97.0 %; at 50 1/s: II 96.7 / 97.6 %, III 97.1 / 98.0 %, I 96.2 / 86.4 %, IV 86.8 / 87.2 %; with 1.0 m
# relaxations: II 95.5 / 95.6 %, III 93.7 / 96.4 %; before the velocity relaxation and the η-only feedback:
# III 99.6 / 102.7 % but Kr 0.17; II 112 / 126 %).
CREST_PARAMS = list(WAVE_CASES)
CASE_PARAMS = list(WAVE_CASES)


@pytest.mark.parametrize("case", CREST_PARAMS)
def test_crest_and_trough_within_10_percent_of_theory(campaign, case):
    r = _case(campaign, case)
    s = r["rows"]["sph"]
    assert s["n_waves"] >= 1
    assert 90.0 <= s["crest_acc"] <= 110.0, s
    assert 90.0 <= s["trough_acc"] <= 110.0, s


@pytest.mark.parametrize("case", CASE_PARAMS)
def test_zone_reflection_below_10_percent(campaign, case):
    r = _case(campaign, case)
    up = r["upstream"]
    assert up["n_periods"] >= 1
    assert up["Kr"] < 0.10, up
    assert up["Kr_zone"] < 0.10, up


# "Two-way coupling must not spoil the far field": the far-field surface 5 m downstream of the zone
# within 3 % of the far-field-alone run.  Measured for II: crest −2.0 %, trough −2.5 % with the quick scenes'
# 2.0 m relaxations (with 1.5 m −3.4 / −4.0 %, with 1.0 m −5.9 / −5.6 %): the far field downstream
# carries the wave the SPH zone transmits, and the free SPH wave at this dp loses ~1.5 % of its height per
# metre, so the free stretch between the relaxations sets the margin.
def test_far_field_5m_downstream_of_the_zone_within_3_percent_of_far_field_alone(campaign, campaign_dir):
    """Crest and trough of the far-field gauge at x = 30 m (5 m downstream of the zone [20, 25] m), averaged
    over the steady window, coupled two-way against the far-field-alone run of the same scene."""
    import numpy as np

    from wavecouple.services.broker.accuracy import crest_trough, steady_window

    _case(campaign, "II")
    coupled = open_results(campaign_dir / "II" / "coupled" / "results.h5")
    alone = open_results(campaign_dir / "II" / "reference" / "results.h5")
    x_down, T, ramp = 30.0, 2.0, 2.0
    window = steady_window(coupled.gauge_time, T, ramp, distance=x_down - 20.0, depth=1.0)
    got = {}
    for name, res in (("coupled", coupled), ("alone", alone)):
        j = int(np.argmin(np.abs(res.gauge_x - x_down)))
        assert abs(res.gauge_x[j] - x_down) < 1e-9
        m = (res.gauge_time >= window[0]) & (res.gauge_time <= window[1])
        got[name] = crest_trough(res.gauge_time[m], res.gauge_eta[m, j], T)[:2]
    for k in (0, 1):
        assert abs(got["coupled"][k] / got["alone"][k] - 1) < 0.03, got
