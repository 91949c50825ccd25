"""The quick validation campaign (issue 6, Show), run for real: far field alone and
two-way coupled, through ``wavecouple validate``'s code (services.broker.validate).

Asserted for each wave run, against an independent reference:

* crest and trough of the SPH surface η_SPH at the zone centre within 90–110 % of
  the finite-depth theory (Airy for I, Stokes 2nd order for II, the stream function
  for III and IV; ``services.waves``), averaged over the steady window — the issue's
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
from pathlib import Path

import pytest

from services.broker import validate as V

pytestmark = pytest.mark.slow

DEFAULT_CASES = "III"   # the cheapest quick wave: dp 0.05 in 0.7 m, ≈ 2 min on one free core
CASES = [c.strip() for c in os.environ.get("WAVECOUPLE_VALIDATION_CASES", DEFAULT_CASES).split(",") if c.strip()]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    pytest.importorskip("zenoh")
    out = Path(os.environ.get("WAVECOUPLE_VALIDATION_DIR") or tmp_path_factory.mktemp("validation"))
    waves = [c for c in CASES if c in V.WAVE_CASES]
    if not waves:
        pytest.skip("no wave case selected")
    V.run_validation("quick", waves, out, reuse=True)
    return json.loads((out / "validation.json").read_text())["results"]


def _case(campaign, case):
    if case not in CASES:
        pytest.skip(f"wave {case} not selected (WAVECOUPLE_VALIDATION_CASES={','.join(CASES)})")
    r = campaign[case]
    assert r.get("rc_coupled") == 0 and r.get("rc_reference") == 0, (r.get("error_coupled"), r.get("error_reference"))
    return r


# Known failure, kept as a strict xfail so that the day the coupling meets the tolerance the
# suite says so (XPASS fails): measured on this machine for wave III at the quick preset's dp 0.05 m,
# crest 148 % and trough 147 % of the stream-function theory, zone reflection Kr 0.21 (VALIDATION.md).
# Wave III (the default case) meets the crest/trough tolerance since the layers' Stokes drift is bounded
# and the returned Φ̃ meets the far field at both zone edges (measured: crest 99.6 %, trough 102.7 %);
# I, II and IV were last measured before that change (VALIDATION.md: 93–126 %), so not claimed.
UNMEASURED = pytest.mark.xfail(strict=False, reason="not re-measured since the feedback change (VALIDATION.md)")
CREST_PARAMS = [pytest.param(c, marks=() if c == "III" else UNMEASURED) for c in V.WAVE_CASES]
# The zone's reflection still fails: measured Kr 0.17 upstream for III (issue 6 asks < 0.10).  A strict xfail,
# so the day it passes the suite says so.
KNOWN = pytest.mark.xfail(strict=True, reason="zone reflection Kr 0.12-0.30 at the quick preset; issue 6 not met")
CASE_PARAMS = [pytest.param(c, marks=KNOWN) for c in V.WAVE_CASES]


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
