"""The far field's side of one coupling step, free of transport: a Step in, a FarfieldState out.

The far-field service (:mod:`.service`) and the in-process run (:mod:`wavecouple.services.coupling.inprocess`)
both call :func:`farfield_state`, so that the two give the same state bit for bit.
"""
from __future__ import annotations

import time

import numpy as np

from wavecouple.schemas.messages import FarfieldState, Step, Surface, SurfaceSnapshot, Velocities, snapshot_due

__all__ = ["farfield_state"]


def farfield_state(ff, stp: Step, x_req: dict[str, np.ndarray], gauges: np.ndarray, *,
                   extra_s: float = 0.0, snapshot_every: float = 0.0) -> FarfieldState:
    """Far field ``ff`` takes Step ``stp``: u, w at every sample set before and after its step, then η and
    Φ̃ at each zone's x_req and η at the gauges (the far-field service's step).  ``extra_s``: seconds this
    step spent before the call (the previous Feedback's overwrite), added to its compute_s; the surface
    snapshots due every ``snapshot_every`` s (and at t = 0), as the near field's particles."""
    tc = time.perf_counter()
    snaps = [_surface(ff)] if snapshot_every > 0 and stp.step == 0 and stp.t == 0 else []
    # every sample set in one call (the velocity field on the grid is built once per call)
    sets = [(z, s, p) for z, sides in stp.points.items() for s, p in sides.items()]
    px, pz = np.concatenate([p.xz for _, _, p in sets], axis=1) if sets else (np.zeros(0), np.zeros(0))
    before = ff.velocity(px, pz) if sets else (px, pz)
    ff.step()
    after = ff.velocity(px, pz) if sets else (px, pz)
    uw = np.stack([*before, *after])  # rows as Velocities.ROWS
    vel, start = {}, 0
    for z, s, p in sets:
        vel.setdefault(z, {})[s] = Velocities(uw=uw[:, start:start + len(p.x)])
        start += len(p.x)
    surf = {}
    for z, xs in x_req.items():
        eta, phi = ff.surface(xs)
        surf[z] = Surface(eta=eta, phi=phi)
    geta = ff.surface(gauges)[0] if gauges.size else np.zeros(0)
    if snapshot_due(stp.t, stp.t + stp.dt, snapshot_every):
        snaps.append(_surface(ff))
    return FarfieldState(run_id=stp.run_id, step=stp.step, t=ff.t, sender="farfield", velocities=vel, surface=surf,
                         gauges=geta, compute_s=time.perf_counter() - tc + extra_s,
                         snapshots=[s for s in snaps if s is not None])


def _surface(ff) -> SurfaceSnapshot | None:
    """The whole surface on the far field's grid now (None for a far field without a grid)."""
    x = getattr(ff, "x", None)
    return None if x is None else SurfaceSnapshot(t=float(ff.t), x=np.asarray(x, float),
                                                  eta=np.asarray(ff.surface(x)[0], float))
