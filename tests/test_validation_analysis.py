"""The validation campaign's own logic, on synthetic records with known answers
(no SPH, no far field: seconds).  The campaign itself: test_validation_quick.py."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wavecouple.services.broker.accuracy import effective_source, steady_window
from wavecouple.services.broker.reading import RunData, ZoneData
from wavecouple.services.validation import analysis as A
from wavecouple.services.validation import presets as P
from wavecouple.services.validation.campaign import same_scene
from wavecouple.services.validation.render import render_markdown
from wavecouple.services.validation.wec_flume import WEC_FLUME_BODY_X, flume_record_end, linear_wec_reference
from wavecouple.services.waves.decay import fit_decay
from wavecouple.services.waves import make_wave, solve_dispersion


def test_reflection_gauges_follow_mansard_funke():
    L = 5.2
    up, down = P.reflection_gauges(L, (20.0, 25.0))
    assert up[-1] == pytest.approx(19.9) and down[0] == pytest.approx(25.5)
    for g in (up, down):
        x12, x13 = g[1] - g[0], g[2] - g[0]
        assert x12 == pytest.approx(L / 10, abs=1e-3)
        assert L / 6 < x13 < L / 3 and abs(x13 - L / 5) > 0.02 * L and abs(x13 - 0.3 * L) > 0.02 * L


@pytest.mark.parametrize("kr", [0.0, 0.05, 0.3])
def test_reflection_analysis_recovers_known_reflection(kr):
    """Incident a cos(kx − ωt) + reflected Kr·a cos(kx + ωt + φ): the separation must
    return Kr to 1e-6 (exact linear waves, whole periods) and the reference-run
    difference must isolate the added reflection."""
    T, d, a = 2.0, 1.0, 0.04
    k = float(solve_dispersion(2 * math.pi / T, d))
    w = 2 * math.pi / T
    t = np.arange(0, 20.0, 0.05)
    x = np.array([18.6, 19.12, 19.9])
    X, TT = np.meshgrid(x, t)
    inc = a * np.cos(k * X - w * TT)
    absorber = 0.02 * a * np.cos(k * X + w * TT + 0.3)
    zone = kr * a * np.cos(k * X + w * TT + 1.1)
    r = A.reflection_analysis(t, inc + absorber + zone, x, d, T, 4.0, eta_ref=inc + absorber, t_ref=t)
    assert r["a_I"] == pytest.approx(a, rel=1e-6)
    assert r["Kr_ref"] == pytest.approx(0.02, abs=1e-6)
    assert r["Kr_zone"] == pytest.approx(kr, abs=1e-6)
    assert r["n_periods"] == 7


def _synthetic_results(scene, scale_crest=1.0, scale_trough=1.0, kr=0.0):
    """A RunData whose SPH and gauge records are the reference theory (scaled crest/
    trough parts) plus an optional reflected linear wave upstream."""
    case_wave = make_wave(theory="stokes2", height=0.08, period=2.0, depth=1.0)
    T = 2.0
    t = np.arange(0, 24.0 + 1e-9, 0.05)
    ramp = np.clip(t / 2.0, 0, 1)

    def eta(x, tt):
        e = np.asarray(case_wave.eta(x, tt))
        return np.where(e > 0, scale_crest * e, scale_trough * e)

    gx = np.asarray(scene["run"]["gauges"], float)
    k, w = case_wave.k, case_wave.omega
    ge = np.stack([eta(x, t) * ramp + (kr * case_wave.height / 2 * np.cos(k * x + w * t) if x < 20 else 0)
                   for x in gx], axis=1)
    xq = np.arange(20.0, 25.0 + 1e-9, 0.1)
    es = np.stack([eta(x, t) * ramp for x in xq], axis=1)
    res = RunData(path=Path("synthetic.h5"), status="complete", gauge_time=t, gauge_x=gx, gauge_eta=ge,
                  zones={"z1": ZoneData(name="z1", time=t, x=xq, eta_sph=es, eta=es)})
    _ = T
    return res


def test_analyse_wave_case_on_theory_and_scaled_theory():
    _, scene = P.preset_scene("II", "quick")
    exact = _synthetic_results(scene)
    scaled = _synthetic_results(scene, 0.95, 1.04, kr=0.06)
    out = A.analyse_wave_case("II", scene, scaled, exact)
    sph, alone = out["rows"]["sph"], out["rows"]["ff_alone"]
    # the theory itself: crest/trough to the crest_trough fit's accuracy (≤ 0.1 % of a, its docstring)
    assert alone["crest_acc"] == pytest.approx(100.0, abs=0.1)
    assert alone["trough_acc"] == pytest.approx(100.0, abs=0.1)
    assert sph["crest_acc"] == pytest.approx(95.0, abs=0.1)
    assert sph["trough_acc"] == pytest.approx(104.0, abs=0.1)
    h = 1.2 * math.sqrt(2) * scene["zones"][0]["dp"]
    assert sph["crest_acc_h"] == pytest.approx(0.05 * out["crest_theory"] / h, rel=0.02)
    assert sph["n_waves"] >= 3   # 24 s record: the steady window is the last 5 periods
    # the added upstream reflection is found (the scaled crest/trough add only harmonics
    # outside the 0.7–1.3 f_p band and a small change of the first harmonic's amplitude)
    assert out["upstream"]["Kr_zone"] == pytest.approx(0.06 / 0.995, rel=0.05)
    assert out["downstream"]["Kr"] < 1e-3
    assert out["Kt"] == pytest.approx(1.0, abs=0.03)


def test_fit_decay_recovers_period_and_damping():
    t = np.arange(0, 4.0, 0.01)
    zeta, Tn, zeq = 0.12, 1.35, -0.17
    wn = 2 * math.pi / Tn
    wd = wn * math.sqrt(1 - zeta ** 2)
    rng = np.random.default_rng(0)
    z = zeq - 0.01 * np.exp(-zeta * wn * t) * np.cos(wd * t) + 2e-5 * rng.standard_normal(t.size)
    f = fit_decay(t, z)
    assert f["T_n"] == pytest.approx(Tn, rel=2e-3)
    assert f["zeta"] == pytest.approx(zeta, abs=2e-3)
    assert f["z_eq"] == pytest.approx(zeq, abs=1e-4)


def test_cycle_damping_tells_viscous_from_coulomb_damping():
    """A damped cosine gives its ζ every cycle; a Coulomb-damped oscillator (x'' + ω²x + f sgn x' = 0,
    each half cycle 2f/ω² smaller) gives the growing ζ of that constant loss, exactly."""
    from wavecouple.services.waves.decay import cycle_damping

    t = np.arange(0, 6.0, 0.002)
    zeta, wn = 0.06, 2 * math.pi / 1.27
    z = 0.3 + 0.1 * np.exp(-zeta * wn * t) * np.cos(wn * math.sqrt(1 - zeta ** 2) * t)
    got = cycle_damping(t, z, 0.3)
    assert len(got) >= 6 and got == pytest.approx([zeta] * len(got), abs=1e-3)
    f = 0.18                           # friction per unit mass, m/s²
    step = 2 * f / wn ** 2              # the loss of amplitude each half cycle, 0.015 m
    amp = [0.1 - k * step for k in range(6)]
    tau = np.arange(0, math.pi / wn, 0.002)   # each half cycle from rest at (−1)^k a_k: friction pushes back
    x = np.concatenate([(-1) ** k * ((a - f / wn ** 2) * np.cos(wn * tau) + f / wn ** 2) for k, a in enumerate(amp[:-1])])
    got = cycle_damping(np.arange(x.size), x, min_amplitude=1e-3)
    want = [math.log(amp[k] / amp[k + 2]) / math.sqrt(4 * math.pi ** 2 + math.log(amp[k] / amp[k + 2]) ** 2)
            for k in range(3)]
    assert got == pytest.approx(want, rel=0.02) and got[-1] > 1.5 * got[0]


def test_piston_stroke_limits():
    """Biesel's H/S → kd in shallow water and → 2 in deep water."""
    from wavecouple.services.nearfield.wavemaker import piston_stroke, wavenumber

    S, k = piston_stroke(0.01, 20.0, 0.1), wavenumber(20.0, 0.1)
    assert 0.01 / S == pytest.approx(k * 0.1, rel=0.01)
    S, k = piston_stroke(0.01, 0.5, 5.0), wavenumber(0.5, 5.0)
    assert 0.01 / S == pytest.approx(2.0, rel=1e-3)


def test_stand_alone_flume_record_ends_before_the_paddle_re_reflection():
    """The WEC flume's record ends T/2 before the body's first radiated wave is back from the paddle
    (3 x_b / c_g, c_g from the linear dispersion relation solved here by bisection), and at the flume's
    body position that still leaves 3 whole periods after the ramp, the travel and 2 periods of start-up
    (the steady window); at the flume's first body position, 6 m, it would leave none."""
    g, T, d, ramp = 9.81, 1.6, 0.7, 3.2
    om = 2 * math.pi / T
    lo, hi = 1e-6, 50.0
    for _ in range(200):
        k = 0.5 * (lo + hi)
        lo, hi = (k, hi) if g * k * math.tanh(k * d) < om ** 2 else (lo, k)
    cg = 0.5 * (om / k) * (1 + 2 * k * d / math.sinh(2 * k * d))
    assert cg == pytest.approx(1.4955, abs=1e-3)
    xb = WEC_FLUME_BODY_X
    t_end = flume_record_end(xb, T, d)
    assert t_end == pytest.approx(3 * xb / cg - T / 2, rel=1e-6)
    t = np.arange(0.0, t_end + 1e-9, 0.04)
    w0, w1 = steady_window(t, T, ramp, distance=xb, depth=d, n_periods=5)
    assert w0 == pytest.approx(ramp + xb / cg + 2 * T, rel=1e-3)
    assert w1 - w0 >= 3 * T
    t6 = np.arange(0.0, flume_record_end(6.0, T, d) + 1e-9, 0.04)
    with pytest.raises(ValueError):
        steady_window(t6, T, ramp, distance=6.0, depth=d, n_periods=5)


def test_heave_amplitude_of_a_sine():
    t = np.arange(0, 16.0, 0.04)
    z = -0.2 + 0.013 * np.sin(2 * math.pi * t / 1.6)
    amp, zm, n = A.heave_amplitude(t, z, 1.6, (8.0, 16.0))
    assert amp == pytest.approx(0.013, rel=2e-3)
    assert zm == pytest.approx(-0.2, abs=1e-4)
    assert n >= 3   # whole cycles between up-crossings inside a 5-period window


@pytest.mark.parametrize("preset", ["quick", "fine", "paper"])
def test_preset_scenes_validate_and_carry_the_gauges(preset):
    for c in P.ALL_CASES:
        scene, data = P.preset_scene(c, preset)
        z = data["zones"][0]
        xc = 0.5 * (z["x"][0] + z["x"][1])
        g = data["run"]["gauges"]
        assert xc in g
        assert sum(1 for x in g if 18.0 < x < z["x"][0]) >= 3
        assert sum(1 for x in g if z["x"][1] < x < 30.0) >= 3
        if preset == "paper" and c in P.TABLE_II:
            assert z["dp"] == pytest.approx(P.TABLE_II[c]["dp"])
            assert data["wave"]["height"] == pytest.approx(P.TABLE_II[c]["height"])


def test_render_markdown_with_a_failed_case(tmp_path):
    md = render_markdown("quick", {"I": dict(ok=False, analysis_error="boom", rows={})}, dict(wall_s=1.0))
    assert "no result" in md and "boom" in md


def test_short_record_has_no_steady_window():
    """A 12 s record of wave II at the zone centre ends before the wave train from the
    20 m generation zone is steady there: no row, a note instead (never a transient
    passed off as the steady wave)."""
    _, scene = P.preset_scene("II", "quick")
    r = _synthetic_results(scene)
    n = int(12.0 / 0.05) + 1
    r.gauge_time, r.gauge_eta = r.gauge_time[:n], r.gauge_eta[:n]
    z = r.zones["z1"]
    z.time, z.eta_sph, z.eta = z.time[:n], z.eta_sph[:n], z.eta[:n]
    out = A.analyse_wave_case("II", scene, r, None)
    assert "sph" not in out["rows"] and any("steady window" in m for m in out["notes"])


def test_effective_source_of_the_paper_generation_zone():
    _, scene = P.preset_scene("II", "quick")
    xs = effective_source(scene)
    assert xs == pytest.approx(20.0 - 0.312 * 20.0, abs=0.01)
    # the exponential weight is 1 % there
    from wavecouple.services.farfield.relaxation import relaxation_weight
    assert relaxation_weight(np.array([xs / 20.0]))[0] == pytest.approx(0.01, rel=1e-6)


def test_same_scene_tolerates_only_fields_added_at_default():
    f = same_scene
    assert f({"farfield": {"dx": 0.1, "generation_target": None}}, {"farfield": {"dx": 0.1, "generation_target": "theory"}})
    assert not f({"farfield": {"dx": 0.1}}, {"farfield": {"dx": 0.05}})
    assert not f({"zones": [{"dp": 0.05}]}, {"zones": [{"dp": 0.025}]})


def test_fine_preset_is_finer_than_quick():
    """fine = the shipped quick scenes at their own dp: finer than quick's, coarser than Table II's."""
    for c in P.ALL_CASES:
        fine = P.preset_scene(c, "fine")[1]["zones"][0]["dp"]
        assert fine < P.preset_scene(c, "quick")[1]["zones"][0]["dp"]
        assert fine >= P.preset_scene(c, "paper")[1]["zones"][0]["dp"]


def test_linear_wec_reference_and_its_table():
    """The WEC case's linear potential-flow column: the shipped scene's buoy, the SPH free decay's
    extra damping (b_extra = 2 (ζ − ζ_rad)(m + a) ω_n) lowering the response and taking energy out
    of the wave, and the table that sets both SPH models against it."""
    _, data = P.preset_scene("WEC", "quick")
    lin = linear_wec_reference(data, {"zeta": 0.167, "T_n": 1.25})
    assert 1.1 < lin["T_n"] < 1.4 and 0 < lin["zeta_rad"] < 0.167
    assert lin["R"] ** 2 + lin["T"] ** 2 == pytest.approx(1.0, abs=0.01)  # no loss without extra damping
    assert lin["R_damped"] ** 2 + lin["T_damped"] ** 2 < 0.95
    wn = 2 * math.pi / lin["T_n"]
    assert lin["b_extra"] > 0
    # the damped response is the undamped one with the extra damper: |C − ω²(m+a) − iω(b+b_x)| scales it
    w = 2 * math.pi / lin["period"]
    re = lin["stiffness"] - w * w * (lin["mass"] + lin["added_mass"])
    scale = abs(complex(re, -w * lin["damping"])) / abs(complex(re, -w * (lin["damping"] + lin["b_extra"])))
    assert lin["rao_damped"] == pytest.approx(lin["rao"] * scale, rel=1e-9)
    assert wn > w  # the buoy is stiffer than the wave: below resonance
    res = {"WEC": dict(linear=lin, coupled=dict(heave_amp=0.9 * lin["rao_damped"] * 0.02, incident_amp=0.02),
                       standalone=dict(piston=dict(heave_amp=1.1 * lin["rao_damped"] * 0.02, incident_amp=0.02),
                                       decay=dict(T_n=1.25, zeta=0.167)))}
    md = render_markdown("quick", res, {})
    row = next(line for line in md.splitlines() if line.startswith("| heave / incident amplitude at T = 1.6 s"))
    assert "(-10.0 %)" in row and "(+10.0 %)" in row, row
