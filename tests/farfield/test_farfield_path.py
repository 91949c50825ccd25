"""The far field's path (wavecouple.services.farfield.path): linear only where the whole flume is linear."""
import math
from types import SimpleNamespace as NS

import pytest

from wavecouple.schemas.scene import SceneError, validate_scene
from wavecouple.services.farfield.build import farfield_from_scene, scene_path
from wavecouple.services.farfield.path import LINEAR_BOUND_HARMONIC_MAX, bound_harmonic_ratio, choose_path
from wavecouple.services.waves import make_wave
from wavecouple.services.waves.linear import solve_dispersion

BAR = [[0.0, 0.4], [6.0, 0.4], [12.0, 0.1], [14.0, 0.1], [17.0, 0.4], [40.0, 0.4]]


def scene(*, theory="stokes2", height=0.02, period=2.02, depth=None, bathymetry=BAR, mode="none", zones=(),
          solver="auto", length=40.0):
    return NS(flume=NS(length=length, depth=depth, bathymetry=bathymetry),
              wave=NS(theory=theory, height=height, period=period, ramp=4.0, seed=1, gamma=3.3, order=1),
              farfield=NS(dx=0.1, levels=8, order=6, dt=0.025, generation=[0.0, 5.0], absorption=[28.0, 40.0],
                          smoothing=False, breaking_filter=False, solver=solver),
              coupling=NS(mode=mode), zones=list(zones), run=NS(duration=1.0, gauges=[]))


def test_bound_harmonic_ratio_is_stokes_second_order():
    """a2/a1 equals the second harmonic of wavecouple.services.waves' Stokes-2 wave over a1 = H/2 (an
    independent implementation), from shallow to deep water, to 1e-9; and its two limits."""
    for H, T, d in [(0.02, 2.02, 0.1), (0.02, 2.02, 0.4), (0.08, 2.0, 1.0), (0.05, 1.0, 5.0)]:
        w = make_wave(theory="stokes2", height=H, period=T, depth=d)
        assert bound_harmonic_ratio(height=H, period=T, depth=d) == pytest.approx(w._E[1] / w._E[0], rel=1e-9)
    k = solve_dispersion(2 * math.pi / 1.0, 50.0)          # deep: π H / (2 L)
    assert bound_harmonic_ratio(height=0.01, period=1.0, depth=50.0) == pytest.approx(k * 0.005 / 2, rel=1e-9)
    H, T, d = 0.001, 40.0, 0.5                               # shallow: 3 Ur / (32 π²)
    L = 2 * math.pi / solve_dispersion(2 * math.pi / T, d)
    assert bound_harmonic_ratio(height=H, period=T, depth=d) == pytest.approx(
        3 * H * L * L / d ** 3 / (32 * math.pi ** 2), rel=2e-3)


def test_shallow_bar_with_small_offshore_steepness_takes_the_nonlinear_path():
    """Beji & Battjes' case A (H 2 cm, T 2.02 s, 0.4 m deep, the bar's crest 0.1 m deep): offshore
    H·k = 0.034 (the old rule's linear side of 0.05), over the crest a2/a1 = 79 %: nonlinear, said so."""
    s = scene()
    k_off = solve_dispersion(2 * math.pi / 2.02, 0.4)
    assert 0.02 * k_off < 0.05
    p = scene_path(s)
    assert p.path == "nonlinear" and p.depth == pytest.approx(0.1)
    assert p.bound_harmonic > 0.5 and p.ursell > 50
    assert "0.1 m" in p.reason and "%" in p.reason
    ff = farfield_from_scene(s)
    assert not ff.linear and ff.method == "gmres" and ff.path is not None and ff.path.path == "nonlinear"


def test_flat_small_airy_takes_the_linear_path_and_two_way_never_does():
    """A flat 1 m deep flume, Airy H 1 cm, T 1.5 s (a2/a1 0.56 %): linear far field alone and one-way;
    two-way coupled it is nonlinear; an explicit farfield.solver wins in every mode."""
    flat = dict(theory="airy", height=0.01, period=1.5, depth=1.0, bathymetry=None)
    p = scene_path(scene(**flat))
    assert p.path == "linear" and p.bound_harmonic < LINEAR_BOUND_HARMONIC_MAX
    ff = farfield_from_scene(scene(**flat))
    assert ff.linear and ff.method == "linear"
    assert scene_path(scene(**flat, mode="one-way", zones=[NS(name="z1")])).path == "linear"
    two = scene_path(scene(**flat, mode="two-way", zones=[NS(name="z1")]))
    assert two.path == "nonlinear" and "two-way" in two.reason
    assert scene_path(scene(**flat, mode="two-way", zones=[NS(name="z1")], solver="linear")).path == "linear"
    assert scene_path(scene(solver="linear")).path == "linear"
    assert scene_path(scene(**flat, solver="nonlinear")).path == "nonlinear"
    # twice the height: 1.1 % > 1 %, nonlinear even alone
    assert scene_path(scene(**dict(flat, height=0.02))).path == "nonlinear"


def test_second_order_generation_needs_the_nonlinear_path():
    assert choose_path(solver="auto", height=0.001, period=2.0, depth_min=1.0, second_order=True).path == "nonlinear"
    with pytest.raises(ValueError, match="farfield.solver"):
        choose_path(solver="gmres", height=0.01, period=2.0, depth_min=1.0)


def _scene_dict(**over):
    d = {"name": "p", "flume": {"length": 40.0, "bathymetry": BAR},
         "wave": {"theory": "stokes2", "height": 0.02, "period": 2.02},
         "farfield": {"dx": 0.05, "dt": 0.025, "generation": [0.0, 5.0], "absorption": [28.0, 40.0]},
         "coupling": {"mode": "none"}, "run": {"duration": 1.0}}
    for k, v in over.items():
        a, b = k.split(".")
        d[a][b] = v
    return d


def test_scene_key_and_its_refusals():
    s, _ = validate_scene(_scene_dict())
    assert s.farfield.solver == "auto" and s.wave.order == 1
    s, _ = validate_scene(_scene_dict(**{"farfield.solver": "linear"}))
    assert scene_path(s).path == "linear"
    with pytest.raises(SceneError, match="farfield.solver"):
        validate_scene(_scene_dict(**{"farfield.solver": "gmres"}))
    with pytest.raises(SceneError, match="wave.order = 2 applies to theory 'jonswap' only"):
        validate_scene(_scene_dict(**{"wave.order": 2}))
    with pytest.raises(SceneError, match="farfield.solver = 'linear'"):
        validate_scene(_scene_dict(**{"wave.theory": "jonswap", "wave.order": 2, "farfield.solver": "linear"}))
