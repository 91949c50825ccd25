"""The near field's side of one coupling step, free of transport: a Drive in, a NearfieldState out.

The near-field service (:mod:`.service`) and the in-process run (:mod:`wavecouple.services.coupling.inprocess`)
both call :func:`nearfield_state`, so that the two give the same state bit for bit.
"""
from __future__ import annotations

import time

import numpy as np

from wavecouple.schemas.messages import BodyState, Diagnostics, Drive, NearfieldState, Snapshot, snapshot_due

__all__ = ["nearfield_state", "snapshot_message"]

_DIAGNOSTICS = ("particles", "substeps", "compute_s", "dt_last", "fluid_volume", "lost_particles")


def snapshot_message(nf) -> Snapshot:
    """The zone's particles now (:meth:`NearField.snapshot`) as a message part."""
    s = nf.snapshot()
    return Snapshot(t=float(nf.t), x=s["x"], z=s["z"], u=s["u"], w=s["w"], p=s["p"], rho=s["rho"],
                    kind=s["kind"], pid=s["pid"])


def nearfield_state(nf, d: Drive, *, snapshot_every: float = 0.0) -> NearfieldState:
    """Zone ``nf`` advances by Drive ``d`` and reports η_SPH and the surface u, w at x_req (NaN under a
    floating body: no free surface there), its bodies and diagnostics, and the particle snapshots due
    (``snapshot_every`` s; the first step of a run also takes one at t = 0)."""
    tc = time.perf_counter()
    snaps = [snapshot_message(nf)] if snapshot_every > 0 and d.step == 0 and d.t == 0 else []
    relax = {side: dict(x=r.x, z=r.z, u0=r.u_start, w0=r.w_start, u1=r.u_end, w1=r.w_end) for side, r in d.relax.items()}
    nf.advance(d.t_end, left=(d.left_start, d.left_end), right=(d.right_start, d.right_end), relax=relax or None)
    xq = np.asarray(d.x_req, float)
    eta = np.asarray(nf.surface_elevation(d.x_req), float)
    u, w = (np.asarray(a, float) for a in nf.surface_velocity(d.x_req, extrapolate=True))
    # under a floating body the gauge finds the hull, not a free surface: none there (NaN); the
    # broker bridges the gap from the free surface either side (coupling.step.returned_surface)
    for lo, hi in nf.body_extents():
        under = (xq >= lo) & (xq <= hi)
        eta[under] = u[under] = w[under] = np.nan
    if snapshot_due(d.t, d.t_end, snapshot_every):
        snaps.append(snapshot_message(nf))
    diag = nf.diagnostics()
    return NearfieldState(run_id=d.run_id, step=d.step, t=nf.t, sender=f"nearfield/{d.zone}", zone=d.zone,
                          eta_sph=eta, u_s=u, w_s=w,
                          bodies=[BodyState(position=b["position"], velocity=b["velocity"], force=b["force"])
                                  for b in nf.bodies_state()],
                          diagnostics=Diagnostics(**{k: diag[k] for k in _DIAGNOSTICS}),
                          step_s=time.perf_counter() - tc, snapshots=snaps)
