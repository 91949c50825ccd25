"""The coupling step as pure functions (docs/architecture.md#the-coupling-step): from the far
field's state and each zone's state of step n to what each side gets next, and the rows to record.

One step n, whoever carries the messages (the broker over Zenoh, or :mod:`.inprocess`)::

    points(c, layers)              → the far field's sample points (its Step)
    drive(c, layers, ff)           → each zone's Drive (layer displacements at t_n, t_{n+1}, relaxation
                                     targets) and the layers at t_{n+1}
    step(c, ff, nfs, layers_next)  → the far field's Feedback (η, Φ̃ per zone; two-way only) and the
                                     rows of results.h5

Inputs and outputs are numpy arrays and the pydantic models of :mod:`wavecouple.schemas.messages`
(message bodies, without their envelope): nothing here sends, waits or writes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wavecouple.schemas.messages import SIDES, FarfieldState, NearfieldState, Overwrite, Points, RelaxTarget
from wavecouple.services.coupling.interface import update_layers
from wavecouple.services.coupling.zone import ZonePlan

__all__ = ["Coupling", "Layers", "StepResult", "LAYER_METHOD", "number_of_steps", "points", "drive", "step", "returned_surface",
           "relax_targets", "writer_zones", "wall_limit_reached"]

# scene.coupling.layer_update → interface.update_layers(method=...)
LAYER_METHOD = {"euler": "euler", "heun": "ab2", "ab2": "ab2"}  # 'heun' (older scenes) = the 2nd-order update


def number_of_steps(scene) -> int:
    """The run's coupling steps: run.duration in steps of farfield.dt (at least one)."""
    return max(1, int(round(scene.run.duration / scene.farfield.dt - 1e-9)))


@dataclass(frozen=True)
class Coupling:
    """What the coupling step needs of the run, fixed once it has formed: the zones and the scene's
    coupling settings."""
    zones: dict[str, ZonePlan]
    mode: str
    dt: float
    method: str          # interface.update_layers' method
    restoring_s: float   # the layers' pull back to rest, s
    filter: bool
    feedback: str

    @classmethod
    def from_scene(cls, scene, zones: dict[str, ZonePlan]) -> "Coupling":
        c = scene.coupling
        # layers follow u at their current positions and so carry the Stokes drift: bound it (interface.update_layers)
        return cls(zones=dict(zones) if c.mode != "none" else {}, mode=c.mode, dt=float(scene.farfield.dt),
                   method=LAYER_METHOD[c.layer_update], restoring_s=c.layer_restoring_s or 4.0 * scene.wave.period,
                   filter=c.filter, feedback=c.feedback)

    @property
    def coupled(self) -> bool:
        return self.mode != "none" and bool(self.zones)


@dataclass(frozen=True)
class Layers:
    """Every zone's end-layer displacements from rest at one time (zone → side → m), and the far-field
    u they moved with over the step before (zone → side → m/s; absent before the first step)."""
    disp: dict[str, dict[str, np.ndarray]]
    u_prev: dict[str, dict[str, np.ndarray]]

    @classmethod
    def at_rest(cls, c: Coupling) -> "Layers":
        return cls(disp={z.name: {s: np.zeros(len(z.layer_z[s])) for s in SIDES} for z in c.zones.values()},
                   u_prev={})

    def uprev(self, zone: str, side: str) -> np.ndarray | None:
        return self.u_prev.get(zone, {}).get(side)


@dataclass(frozen=True)
class StepResult:
    """What step n gives: the far field's overwrite per zone (empty unless two-way) and, per zone, the
    row of results.h5 (eta_sph, eta, eta_ff, phi, layer_left, layer_right, diagnostics, bodies)."""
    feedback: dict[str, Overwrite]
    rows: dict[str, dict]


def points(c: Coupling, layers: Layers) -> dict[str, dict[str, Points]]:
    """The far field's sample points of a Step: each end layer at its current position, and the
    relaxation grids."""
    if not c.coupled:
        return {}
    return {z.name: {**{s: Points(x=z.layer_x_rest[s] + layers.disp[z.name][s], z=z.layer_z[s]) for s in SIDES},
                     **z.relax_points}
            for z in c.zones.values()}


def drive(c: Coupling, layers: Layers, ff: FarfieldState) -> tuple[dict[str, dict], Layers]:
    """Each zone's Drive body over [t_n, t_{n+1}] (t_end and the envelope are the carrier's) from the
    far field's state of step n, and the layers at t_{n+1} (eq. 3 or Adams–Bashforth 2)."""
    disp, used, drives = {}, {}, {}
    for z in (c.zones.values() if c.coupled else []):
        v = ff.velocities[z.name]
        used[z.name] = {s: v[s].u_start for s in SIDES}
        disp[z.name] = {s: update_layers(layers.disp[z.name][s], v[s].u_start, c.dt, u_prev=layers.uprev(z.name, s),
                                         method=c.method, restoring_s=c.restoring_s) for s in SIDES}
        drives[z.name] = dict(zone=z.name, left_start=layers.disp[z.name]["left"], left_end=disp[z.name]["left"],
                              right_start=layers.disp[z.name]["right"], right_end=disp[z.name]["right"],
                              x_req=z.x_req, relax=relax_targets(z, v))
    return drives, Layers(disp=disp, u_prev=used)


def step(c: Coupling, ff: FarfieldState, nfs: dict[str, NearfieldState], layers_next: Layers) -> StepResult:
    """The interface maths of step n (relaxation eq. 5, filter, surface potential eq. 4): from the far
    field's and every zone's state (zone name → NearfieldState), what the far field overwrites before
    step n+1 and what is recorded."""
    feedback, rows = {}, {}
    for z in (c.zones.values() if c.coupled else []):
        ns, surf = nfs[z.name], ff.surface[z.name]
        eta, phi = returned_surface(z, ns.eta_sph, ns.u_s, ns.w_s, surf.eta, surf.phi, filter=c.filter,
                                    feedback=c.feedback)
        feedback[z.name] = Overwrite(x_lo=z.x0, x_hi=z.x1, x=z.x_req, eta=eta, phi=phi)
        rows[z.name] = dict(eta_sph=ns.eta_sph, eta=eta, eta_ff=surf.eta, phi=phi,
                            layer_left=layers_next.disp[z.name]["left"], layer_right=layers_next.disp[z.name]["right"],
                            diagnostics=ns.diagnostics, bodies=ns.bodies, snapshots=ns.snapshots)
    return StepResult(feedback=feedback if c.mode == "two-way" else {}, rows=rows)


def writer_zones(rows: dict[str, dict]) -> dict[str, dict]:
    """The rows of :func:`step` as the results writer takes them (diagnostics and bodies as dicts)."""
    return {name: {**r, "diagnostics": r["diagnostics"].model_dump(), "bodies": [b.model_dump() for b in r["bodies"]],
                   "snapshots": [dict(t=s.t, kind=s.kind, pid=s.pid, **{k: s.fields[i] for i, k in enumerate(s.ROWS)})
                                 for s in r.get("snapshots", ())]}
            for name, r in rows.items()}


def relax_targets(zp: ZonePlan, vel: dict) -> dict[str, RelaxTarget]:
    """The far-field velocities at t_n and t_{n+1} on the zone's relaxation grids, for the Drive."""
    out = {}
    for side, (xs, zs) in zp.relax_grid.items():
        v = vel[f"relax_{side}"]
        out[side] = RelaxTarget(x=xs, z=zs, uw=v.uw)  # rows u_start, w_start, u, w = u_start, w_start, u_end, w_end
    return out


def returned_surface(zp: ZonePlan, eta_sph, u_s, w_s, eta_ff, phi_ff, *, filter: bool, feedback: str = "eta-phi"):
    """η and Φ̃ sent back over x_req: SPH gaps bridged, filtered and relaxed (eq. 5), Φ̃ integrated from
    the upstream edge (eq. 4) and relaxed with the same weights.

    A gap is where the near field found no free surface (NaN): a floating body's footprint, where its
    gauge would read the hull, or a dry spot.  A gap between SPH values is bridged linearly: η from
    the SPH surface either side, the velocities of the Φ̃ integral likewise, and with η-only feedback
    the far field's own Φ̃ from its values either side (a far field left free there, or with an imposed
    η over its own Φ̃, grew a grid-scale mode at the body until it broke: measured on wec_quick).  A
    gap that reaches an end of the zone takes the far field's surface.  With η-only feedback and
    ``filter``, the far field's Φ̃ in the zone also loses its grid-scale modes (5-point Savitzky–Golay):
    under the imposed η its kinematic condition no longer damps them."""
    x = zp.x_req
    eta_sph = np.asarray(eta_sph, float)
    eta_ff = np.asarray(eta_ff, float)
    gap = ~np.isfinite(eta_sph)
    inner = np.zeros_like(gap)
    if gap.any():
        eta_in = np.where(gap, eta_ff, eta_sph)
        if (~gap).sum() >= 2:
            have = np.flatnonzero(~gap)
            inner = gap & (x > x[have[0]]) & (x < x[have[-1]])
            eta_in[inner] = np.interp(x[inner], x[have], eta_sph[have])
    else:
        eta_in = eta_sph
    eta_f = zp.surface_filter @ eta_in if (filter and zp.surface_filter is not None) else eta_in
    eta = zp.relax(eta_f, eta_ff)

    def fill(v):
        v = np.asarray(v, float)
        ok = np.isfinite(v)
        if ok.all():
            return v
        return np.interp(x, x[ok], v[ok]) if ok.sum() >= 2 else np.zeros_like(x)

    if feedback == "eta":
        phi = np.array(phi_ff, float)
        if inner.any():
            phi[inner] = np.interp(x[inner], x[~inner], phi[~inner])
        if filter:
            # under an imposed η the far field's kinematic condition no longer damps its Φ̃: remove the
            # grid-scale modes (5-point quadratic Savitzky–Golay, ±2 dx; a 4 m wave changes by ~1e-4)
            phi = zp.relax(zp.phi_filter @ phi, phi)  # = savgol_surface(x, phi, 2 dx), cached
        return eta, phi
    phi_ff = np.asarray(phi_ff, float)
    phi_sph = zp.potential(fill(u_s), fill(w_s), eta, float(phi_ff[0]))
    if feedback == "eta-phi-fit":
        # eq. 4 fixes Φ̃ only up to a constant: take the one that best meets the far field's own Φ̃ where
        # the far field keeps its solution (weight 1 − w of eq. 5, both ends), not its value at one point
        wgt = zp.ff_weights.copy()
        if not wgt.sum() > 0:  # no relaxation length: the two edge points
            wgt = np.zeros_like(x)
            wgt[[0, -1]] = 1.0
        phi_sph = phi_sph + float(np.sum(wgt * (np.asarray(phi_ff, float) - phi_sph)) / np.sum(wgt))
    if feedback == "eta-phi-matched":
        # remove the integral's linear drift so that Φ̃ also meets the far field at the downstream edge
        phi_sph = phi_sph - (phi_sph[-1] - float(phi_ff[-1])) * (x - x[0]) / (x[-1] - x[0])
    phi = zp.relax(phi_sph, phi_ff)
    return eta, phi


def wall_limit_reached(scene, wall_s: float, steps: int) -> str | None:
    """Why the run stops now, past its ``run.wall_limit_s`` after ``wall_s`` s and ``steps`` steps; None to go on."""
    limit = scene.run.wall_limit_s
    if limit is None or wall_s <= limit:
        return None
    return (f"wall-clock limit: run.wall_limit_s = {limit:g} s reached after {steps} steps ({wall_s:.1f} s); "
            "every finished step is in results.h5")
