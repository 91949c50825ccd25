"""Build a :class:`~wavecouple.services.farfield.solver.FarField` from a scene (wavecouple.schemas.scene.Scene).

Attribute names used (see ``schemas/scene.py``): ``scene.flume.length``,
``.depth`` (m or None), ``.bathymetry`` ([[x, depth], ...] or None);
``scene.wave.theory, .height, .period, .ramp, .seed, .gamma``;
``scene.farfield.dx, .levels, .order, .dt, .generation, .absorption,
.smoothing, .breaking_filter`` and, if the scene has it,
``scene.farfield.generation_target`` ("theory" or "stream", see FarField) and
``scene.farfield.solver`` ("auto", "linear" or "nonlinear", decided by
:func:`scene_path`).
"""

from __future__ import annotations

import numpy as np

from .grid import depth_profile
from .path import PathChoice, choose_path
from .solver import FarField

__all__ = ["farfield_from_scene", "scene_path", "wave_depth"]


def wave_depth(scene) -> float:
    """Still-water depth (m) the incident wave is computed for: the flat depth,
    or the bathymetry's depth at the inner edge of the generation zone (at x = 0
    without one)."""
    f = scene.flume
    if f.bathymetry is None:
        return float(f.depth)
    gen = scene.farfield.generation
    if gen is None:
        xg = 0.0
    else:
        x0, x1 = gen
        xg = x1 if x0 <= f.length - x1 else x0
    return float(depth_profile(np.array([xg]), None, f.bathymetry)[0])


def scene_path(scene) -> PathChoice:
    """The far-field path of ``scene`` (:func:`.path.choose_path`): its wave at the flume's
    shallowest still-water depth, two-way coupling, second-order generation."""
    f, w = scene.flume, scene.wave
    if f.bathymetry is None:
        dmin = float(f.depth)
    else:   # piecewise linear: the shallowest point is an end or a node
        xs = [0.0, float(f.length)] + [float(x) for x, _ in f.bathymetry if 0.0 < x < f.length]
        dmin = float(depth_profile(np.array(xs), None, f.bathymetry).min())
    coupling = getattr(scene, "coupling", None)
    two_way = (coupling is not None and coupling.mode == "two-way" and bool(getattr(scene, "zones", [])))
    return choose_path(solver=str(getattr(scene.farfield, "solver", None) or "auto"), height=float(w.height),
                       period=float(w.period), depth_min=dmin, two_way=two_way,
                       second_order=int(getattr(w, "order", 1) or 1) == 2)


def farfield_from_scene(scene, **overrides) -> FarField:
    """The far field of ``scene`` (its wave built by :func:`wavecouple.services.waves.make_wave`);
    ``overrides`` are passed on to :class:`FarField` (e.g. ``solver="direct"``)."""
    from wavecouple.services.waves import make_wave

    f, w, ff = scene.flume, scene.wave, scene.farfield
    wave_kw = dict(theory=w.theory, height=w.height, period=w.period, depth=wave_depth(scene),
                   seed=getattr(w, "seed", 1), gamma=getattr(w, "gamma", 3.3))
    if int(getattr(w, "order", 1) or 1) != 1:
        wave_kw["order"] = int(w.order)
    wave = make_wave(**wave_kw)
    path = scene_path(scene)
    kw = dict(length=f.length, dx=ff.dx, depth=f.depth,
              bathymetry=None if f.bathymetry is None else [list(p) for p in f.bathymetry],
              levels=ff.levels, order=ff.order, dt=ff.dt, wave=wave, ramp=w.ramp,
              generation=None if ff.generation is None else tuple(ff.generation),
              absorption=None if ff.absorption is None else tuple(ff.absorption),
              smoothing=bool(ff.smoothing), breaking_filter=bool(ff.breaking_filter),
              generation_target=str(getattr(ff, "generation_target", None) or "theory"),
              solver="linear" if path.path == "linear" else "gmres",
              initial=str(getattr(ff, "initial", None) or "still"))
    if f.bathymetry is not None:
        kw["depth"] = None
    kw.update(overrides)
    far = FarField(**kw)
    if "solver" not in overrides:
        far.path = path
    return far
