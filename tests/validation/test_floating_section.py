"""FLOAT: the floating section against the laboratory (services/validation/floating_section.py).

The unit tests check the analysis on known signals and the tank's records themselves (their repetitions, the
incident wave).  The experiment comparison runs the CI-sized scene (scenes/floating_section_quick.toml: dp
0.04 m, draft/dp 5, 19.5 s, one SPH thread; 173 s coupled + 12 s far field alone on the shared 2-core VM)
coupled, at T = 1.158 s (near the heave resonance), and its far field alone for the incident wave, through
``wavecouple validate``'s code.

Tolerance of the heave RAO against the tank, TOL_HEAVE_QUICK = 7 %, the sum of what was measured:

* the recommended resolution's own error: at dp 0.02 m (scenes/floating_section.toml) the heave at this period
  is +1.0 % of the tank's (VALIDATION.md, FLOAT);
* the resolution: dp 0.04 against 0.02 m, less than 0.1 % at this period (1.632 against 1.632 m/m), 2 % allowed
  for it since the two differ by 5 % at 1.210 s (1.613 against 1.531: BENCHMARKS.md "floating bodies");
* the tank's scatter: repetitions of a run differ by 0.7–1.0 % in heave (6041, 6081), the calibration runs that
  give the incident amplitude by 0.3–0.8 % (1041, 1061): ±1.5 %;
* run-to-run noise of the coupled SPH: a change at float32-rounding level moved the quick wave campaign's
  figures by up to 2.5 % (README);

so a CI run outside it is a change of the model.  The wave 1.5 m behind the body (where the tank's probe WP_6
stood) is 0.40 of the tank's at dp 0.04 m (0.62 at dp 0.02 m: BENCHMARKS.md "floating bodies", the waves the
section sends away): it is held between TRANSMITTED_BAND_QUICK, 0.8 of that (a transmitted wave, a small
difference of two large ones, moves more than the motions with run-to-run noise) and the tank's own + 10 %.  The roll at dp 0.04 m is 25 % below the tank's (at the
recommended dp 0.02 m 15 %: the SPH's roll damping, BENCHMARKS.md "floating bodies"): it is held between
ROLL_BAND_QUICK, its measured deficit with the same noise and scatter below, the 15 % target above, so that a
model that loses more of the roll, or overshoots it, fails.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from wavecouple.services.validation import floating_section as F

# the module doc's budget: fine's error, quick against fine, the tank's scatter, the coupled run's noise
TANK_SCATTER = 0.015
TOL_HEAVE_QUICK = 0.010 + 0.020 + TANK_SCATTER + 0.025
ROLL_BAND_QUICK = (-0.250 - TANK_SCATTER - 0.025, 0.15)
TRANSMITTED_BAND_QUICK = (0.8 * 0.396, 1.10)   # the model's over the tank's (module doc)


def test_first_harmonic_recovers_amplitude_phase_and_mean_with_drift():
    t = np.arange(0.0, 20.0, 0.04)
    T = 1.158
    y = 0.3 + 0.01 * t + 0.02 * np.cos(2 * math.pi / T * t - 0.7) + 0.002 * np.cos(4 * math.pi / T * t)
    f = F.first_harmonic(t, y, T, (5.0, 5.0 + 8 * T))
    assert f["amp"] == pytest.approx(0.02, rel=1e-3) and f["phase"] == pytest.approx(0.7, abs=1e-3)
    with pytest.raises(ValueError, match="too short"):
        F.first_harmonic(t, y, T, (19.9, 20.0))


def test_settling_is_zero_for_a_steady_wave_and_the_growth_of_a_growing_one():
    t = np.arange(0.0, 20.0, 0.01)
    T = 1.21
    win = (8.0, 8.0 + 4 * T)
    steady = 0.1 + 0.02 * np.cos(2 * math.pi / T * t - 0.3) + 0.003 * np.cos(4 * math.pi / T * t)
    assert F.settling(t, steady, T, win) < 1e-3
    # amplitude growing 2 % a period: the per-period fits read the amplitude at each period's middle
    growing = 0.02 * (1 + 0.02 * (t - win[0]) / T) * np.cos(2 * math.pi / T * t)
    expected = 0.02 * 3 / (1 + 0.02 * 2)   # (last − first middle) over the mean
    assert F.settling(t, growing, T, win) == pytest.approx(expected, rel=0.02)


def test_tank_records_repeat_and_the_incident_wave_is_the_nominal_one():
    tank = F.load_tank_runs()
    for T in F.TANK:
        r = F.tank_rao(T, tank=tank)
        assert r["incident"] == pytest.approx(0.012, rel=0.02)          # H = 0.024 m nominal
        if r["heave_spread"] is not None:
            assert r["heave_spread"] < TANK_SCATTER and r["roll_spread"] < TANK_SCATTER
        if r["incident_spread"] is not None:
            assert r["incident_spread"] < TANK_SCATTER
        w0, w1 = r["window"]
        assert w1 - w0 >= 3 * T - 1e-9
    # the tank's heave RAO peaks near its heave resonance (1.17 s); roll grows toward roll's (1.28 s)
    h = {T: F.tank_rao(T, tank=tank)["heave"] for T in F.TANK}
    rl = {T: F.tank_rao(T, tank=tank)["roll"] for T in F.TANK}
    assert h[1.158] > h[1.072] and rl[1.210] > rl[1.158] > rl[1.072]


def test_the_waves_at_the_tank_probes_on_known_signals():
    """The wave 1.5 m either side of the body, model (the zone's surface over a_I) and tank (each probe with
    the model over itself in the calibration runs), on waves of known amplitude."""
    from types import SimpleNamespace

    T, xb, a_i = 1.210, 6.5, 0.012
    w, k = 2 * math.pi / T, F._k(T)
    t = np.arange(0.0, 16.0, 0.04)
    x = np.arange(4.5, 8.501, 0.05)
    # upstream: incident 1.0 and reflected 0.4 of a_I (a partial standing wave); downstream: 0.3 transmitted
    up = np.cos(w * t[:, None] - k * x[None, :]) + 0.4 * np.cos(w * t[:, None] + k * (x[None, :] - 2 * xb) + 0.5)
    eta = a_i * np.where(x[None, :] < xb, up, 0.3 * np.cos(w * t[:, None] - k * x[None, :] + 1.0))
    zd = SimpleNamespace(x=x, eta=eta, time=t)
    win = (16.0 - 4 * T, 16.0)
    p = F._model_probes(zd, T, win, xb, a_i)
    xu = xb - 1.5
    expect_up = abs(np.exp(-1j * k * xu) + 0.4 * np.exp(1j * (k * (xu - 2 * xb) + 0.5)))
    assert p["up"] == pytest.approx(expect_up, rel=2e-3) and p["down"] == pytest.approx(0.3, rel=2e-3)
    assert F._model_probes(SimpleNamespace(x=x[x < 7.5], eta=eta[:, x < 7.5], time=t), T, win, xb, a_i) is None
    # the tank: calibration runs of amplitude 12 and 11 mm at WP_4 / WP_6, model runs with 0.8 / 0.35 of them
    tt = np.arange(0.0, 30.0, 0.05)
    cos = np.cos(w * tt)
    cal = {"WP_4": 0.012 * cos, "WP_6": 0.011 * cos}
    mod = {"WP_4": 0.8 * 0.012 * cos, "WP_6": 0.35 * 0.011 * cos}
    tank = {r: dict(t=tt, **cal) for r in F.TANK[T]["calibration"]}
    tank.update({r: dict(t=tt, **mod) for r in F.TANK[T]["runs"]})
    tp = F.tank_probes(T, F.TANK[T]["runs"], tank)
    assert tp["up"] == pytest.approx(0.8, rel=1e-6) and tp["down"] == pytest.approx(0.35, rel=1e-6)
    assert tp["x"] == [-1.5, 1.5]


def test_scene_of_each_preset_validates_and_leaves_its_window():
    from wavecouple.schemas.scene import validate_scene

    for preset in ("quick", "fine"):
        for T in F.PERIODS[preset]:
            data, src = F.scene_data(preset, T)
            scene, _ = validate_scene(data, src)
            b = scene.zones[0].bodies[0]
            assert (b.bilge_radius, b.kg, b.radius_of_gyration) == (0.0512, 0.106, 0.144)
            assert b.linear_damping == {"heave": 14.8}   # the rig's (services/validation/data/README.md)
            assert 6.5 in scene.run.gauges
            w0, w1 = F.model_window(data, float(data["run"]["duration"]))
            assert round((w1 - w0) / T) >= F.MODEL_WINDOW_PERIODS


def test_a_moved_body_keeps_its_whole_window():
    """The record's length follows the body where the caller's overrides put it (1 m further from the
    wavemaker: about 1.1 s more travel at 1.210 s), so the window still holds every period it should."""
    T = 1.210
    base, _ = F.scene_data("quick", T)
    data, _ = F.scene_data("quick", T, ["zones.0.x=[4.5,10.5]", "zones.0.bodies.0.x=7.5"])
    assert data["zones"][0]["bodies"][0]["x"] == 7.5 and 7.5 in data["run"]["gauges"]
    assert float(data["run"]["duration"]) - float(base["run"]["duration"]) >= 1.0 / F._cg(T) - 0.5
    w0, w1 = F.model_window(data, float(data["run"]["duration"]))
    assert round((w1 - w0) / T) >= F.MODEL_WINDOW_PERIODS


@pytest.mark.slow
def test_coupled_heave_against_the_tank_at_the_quick_resolution(tmp_path):
    out = Path(os.environ.get("WAVECOUPLE_VALIDATION_DIR") or tmp_path)
    r = F.run_case("quick", out, reuse=True)
    assert r["ok"], {k: v.get("error") for k, v in r["periods"].items()}
    v = r["periods"]["1.158"]
    tank = v["tank"]
    # the incident wave the model puts on the body (far field alone) is the tank's within its scatter and 3 %
    assert v["incident"] == pytest.approx(tank["incident"], rel=0.03)
    assert abs(v["heave"] / tank["heave"] - 1) <= TOL_HEAVE_QUICK, (v["heave"], tank["heave"])
    lo, hi = ROLL_BAND_QUICK
    assert lo <= v["roll"] / tank["roll"] - 1 <= hi, (v["roll"], tank["roll"])
    assert v["n_periods"] >= F.MODEL_WINDOW_PERIODS
    lo, hi = TRANSMITTED_BAND_QUICK
    assert lo <= v["probes"]["down"] / tank["probes"]["down"] <= hi, (v["probes"], tank["probes"])
    assert "FLOAT" in "\n".join(F.render(r))
