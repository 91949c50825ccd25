"""farfield_from_scene maps the scene's attribute names onto FarField."""

from types import SimpleNamespace as NS

import numpy as np

from wavecouple.services.farfield.build import farfield_from_scene, wave_depth


def scene(depth=1.0, bathymetry=None, theory="stokes2"):
    return NS(flume=NS(length=20.0, depth=depth, bathymetry=bathymetry),
              wave=NS(theory=theory, height=0.05, period=2.0, ramp=4.0, seed=3, gamma=3.3),
              farfield=NS(dx=0.2, levels=8, order=4, dt=0.05, generation=[0.0, 8.0],
                          absorption=[12.0, 20.0], smoothing=False, breaking_filter=False),
              run=NS(duration=10.0, gauges=[10.0]))


def test_flat_scene():
    ff = farfield_from_scene(scene())
    assert ff.nx == 101 and ff.dx == 0.2 and ff.order == 4 and ff.sigma.size == 8
    assert ff.dt == 0.05 and ff.ramp == 4.0 and np.all(ff.h == 1.0)
    assert [z.kind for z in ff.zones] == ["generation", "absorption"]
    assert ff.wave.depth == 1.0 and ff.wave.height == 0.05 and not ff.linear
    ff.step()
    assert ff.step_index == 1


def test_bathymetry_scene_depth_and_nonlinear_path():
    """An Airy wave (H 0.05 m, T 2 s) over a bed shoaling from 0.8 to 0.4 m: the wave is computed
    for the generation depth; its bound harmonic at 0.4 m (12 %) is far above 1 %: nonlinear path."""
    s = scene(depth=None, bathymetry=[[0.0, 0.8], [9.0, 0.8], [11.0, 0.4], [20.0, 0.4]], theory="airy")
    assert wave_depth(s) == 0.8
    ff = farfield_from_scene(s)
    assert ff.h[0] == 0.8 and ff.h[-1] == 0.4 and not ff.linear and ff.method == "gmres"
    assert ff.path.path == "nonlinear" and ff.path.depth == 0.4


def test_generation_target_stream_for_stokes():
    """generation_target="stream": a Stokes scene's zone relaxes toward the stream
    function of the same H, T, d; other theories are used as they are."""
    import pytest

    ff = farfield_from_scene(scene(), generation_target="stream")
    assert ff.wave.name == "stokes2" and ff.target.name == "stream"
    assert ff.target.height == ff.wave.height and ff.target.period == ff.wave.period
    assert ff.target.depth == ff.wave.depth
    assert farfield_from_scene(scene()).target is not None
    assert farfield_from_scene(scene(theory="airy"), generation_target="stream").target.name == "airy"
    with pytest.raises(ValueError):
        farfield_from_scene(scene(), generation_target="bogus")
