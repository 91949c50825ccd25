"""Far field alone in the paper's 50 m flume: Table II waves II, III, IV
generated in [0, 20] m and absorbed in [30, 50] m, dx 0.1 m, 10 σ levels,
dt 0.05 s, order 6; gauge at x = 22.5 m, crest and trough averaged over the
last five periods of a 40 s run (issue 3).  Also the reflection coefficient
of the absorbing zone (three-gauge Mansard & Funke separation) for wave II."""

import numpy as np
import pytest

from wavecouple.services.broker.accuracy import crest_trough
from wavecouple.services.farfield.analysis import record_gauges, reflection_coefficient
from wavecouple.services.farfield.solver import FarField
from wavecouple.services.waves import make_wave

FLUME = dict(length=50.0, dx=0.1, levels=10, order=6, dt=0.05, generation=(0.0, 20.0),
             absorption=(30.0, 50.0))
GAUGES = [22.5, 24.0, 24.52, 25.3]     # 22.5 m: the paper's; the others L/10, L/4 apart


def run_flume(theory, H, T, d, initial, ramp=0.0, t_end=40.0, **kw):
    w = make_wave(theory=theory, height=H, period=T, depth=d)
    ff = FarField(depth=d, wave=w, ramp=ramp, initial=initial, **dict(FLUME, **kw))
    t, eta = record_gauges(ff, t_end, GAUGES)
    c, tr, _ = crest_trough(t, eta[:, 0], T, last_periods=5)
    return w, ff, t, eta, c, tr


@pytest.mark.slow
def test_wave_II_stokes2_cold_start_and_reflection():
    """Wave II (Stokes 2nd, H 0.08 m, T 2 s, d 1 m) from still water with a 2T ramp,
    generated with ``generation_target="stream"`` (the zone relaxes toward the
    stream-function wave of the same H, T, d: the steady nonlinear wave that
    the Stokes-2 expansion approximates; a Stokes-2 target is not a steady
    solution and gave H +0.33 %): crest and trough within 1 % of Stokes 2nd
    order, height within the issue's 0.2 %; absorbing-zone reflection < 2 %
    from gauges 24.0, 24.52, 25.3 m over t ∈ [26, 40] s."""
    w, ff, t, eta, c, tr = run_flume("stokes2", 0.08, 2.0, 1.0, "still", ramp=4.0,
                                     generation_target="stream")
    assert not ff.linear and ff.method == "gmres"
    print(f"wave II: crest {c / w.crest - 1:+.4%} trough {tr / w.trough - 1:+.4%} "
          f"H {(c - tr) / w.height - 1:+.4%}")
    assert abs(c / w.crest - 1) < 0.01
    assert abs(tr / w.trough - 1) < 0.01
    assert ff.target.name == "stream" and ff.wave is w
    assert abs((c - tr) / w.height - 1) < 0.002
    m = t >= 40.0 - 7 * 2.0 - 1e-9
    Kr = reflection_coefficient(t[m][1:], eta[m][1:, 1:], GAUGES[1:], 1.0, 2.0)
    print(f"wave II: crest {c / w.crest - 1:+.4%} trough {tr / w.trough - 1:+.4%} "
          f"H {(c - tr) / w.height - 1:+.4%} Kr {Kr:.4f}")
    assert Kr < 0.02, Kr


@pytest.mark.slow
@pytest.mark.parametrize("H,d", [(0.15, 0.7), (0.06, 0.3)], ids=["III", "IV"])
def test_waves_III_IV_stream_function(H, d):
    """Waves III (H 0.15 m, d 0.7 m) and IV (H 0.06 m, d 0.3 m), T 2 s, against
    Fenton's stream function, hot start (theory in the flume at t = 0, faded out
    over the absorbing zone; waves then generated for 40 s): crest and trough
    within 1 % and height within 0.2 % (measured III +0.03 %, −0.14 %, −0.04 %;
    IV −0.03 %, +0.14 %, +0.03 %).  A cold start instead sends a front carrying
    the waves' mass transport that leaves a long-wave slosh of the mean level
    (±2.5 mm for III, period ≈ 20 s) still present at 30–40 s."""
    w, ff, t, eta, c, tr = run_flume("stream", H, 2.0, d, "wave")
    assert abs(c / w.crest - 1) < 0.01
    assert abs(tr / w.trough - 1) < 0.01
    assert abs((c - tr) / w.height - 1) < 0.002
    # stable, and the wave height at 22.5 m steady over the run: period 10 vs 20
    c10, t10, _ = crest_trough(t, eta[:, 0], 2.0, (t[0], 20.0), last_periods=1)
    c20, t20, _ = crest_trough(t, eta[:, 0], 2.0, (t[0], 40.0), last_periods=1)
    assert abs((c20 - t20) / (c10 - t10) - 1) < 0.01


@pytest.mark.parametrize("name, theory", [("wave2_stokes2", "stokes2"), ("wave3_stokes3", "stokes3"),
                                          ("wave4_stream", "stream")])
def test_shipped_scenes_use_the_far_field_measured_here(name, theory):
    """The accuracy asserted above is at the shipped scenes' far-field resolution and settings."""
    from pathlib import Path

    from wavecouple.schemas.scene import load_scene

    root = Path(__file__).resolve().parents[2]
    for suffix in ("", "_quick"):
        s, _ = load_scene(root / "scenes" / f"{name}{suffix}.toml")
        ff = s.farfield
        assert (s.flume.length, ff.dx, ff.levels, ff.order, ff.dt) == (50.0, 0.1, 10, 6, 0.05)
        assert tuple(ff.generation) == (0.0, 20.0) and tuple(ff.absorption) == (30.0, 50.0)
        assert s.wave.theory == theory
        if theory == "stokes2":
            assert ff.generation_target == "stream"


@pytest.mark.slow
def test_cold_start_mean_level_is_the_absorbers_reflection():
    """Wave III from still water (the shipped scene's 4 s ramp): in the paper's 50 m flume the mean level at
    22.5 m is +1.9 mm over the last five periods of 40 s and the trough 97 % of theory (bench/farfield_cold_start.py).
    The cause is the start-up front's long wave (+11 mm, running ahead at √(gd)), reflected by the 20 m
    absorption zone: with that zone moved 40 m further (a 90 m flume, nothing else changed) the reflection
    returns after the record, the mean level is within 1 mm and crest and trough within 1 % of theory."""
    w, ff, t, eta, c, tr = run_flume("stream", 0.15, 2.0, 0.7, "still", ramp=4.0,
                                     length=90.0, absorption=(70.0, 90.0))
    m = t >= 40.0 - 5 * 2.0 - 1e-9
    print(f"III cold, 90 m: crest {c / w.crest:.2%} trough {tr / w.trough:.2%} mean {1e3 * eta[m, 0].mean():+.2f} mm")
    assert abs(eta[m, 0].mean()) < 1e-3
    assert abs(c / w.crest - 1) < 0.01 and abs(tr / w.trough - 1) < 0.01
