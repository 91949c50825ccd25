"""The broker's run: registration, configuration, and the lockstep loop of DESIGN.md §2.

:func:`form_run` gathers the services the scene needs (refusing others), configures them and
collects their Ready build info into a :class:`Plan`.  :func:`run_lockstep` is the coupling loop,
one function to read top to bottom.  :func:`checkpoint` makes every service save its state.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Callable

import numpy as np

from wavecouple.schemas.messages import (Announce, Checkpoint, CheckpointDone, Configure, Drive, FarfieldReady, FarfieldState,
                              Feedback, NearfieldReady, NearfieldState, Overwrite, Points, Register, RelaxTarget, Step, ZoneInfo,
                              check_farfield_state, check_nearfield_state, scene_hash)
from wavecouple.schemas.codec import ContractError
from wavecouple.services import __version__
from wavecouple.services.broker.protocol import BrokerLink, RunFailed, log
from wavecouple.services.broker.state import SIDES, BrokerState

# scene.coupling.layer_update → wavecouple.services.broker.interface.update_layers(method=...)
LAYER_METHOD = {"euler": "euler", "heun": "ab2", "ab2": "ab2"}  # 'heun' (older scenes) = the 2nd-order update


@dataclass
class ZonePlan:
    """One zone as the broker sees it, fixed once the run has formed (its operators are cached on
    first use: build a new ZonePlan rather than change one)."""
    name: str
    x0: float
    x1: float
    relaxation: float
    dp: float
    x_req: np.ndarray
    layer_z: dict[str, np.ndarray]
    layer_x_rest: dict[str, float]
    nbodies: int
    particles: int
    # SPH velocity-relaxation grids per side: (columns x, levels z), m; empty when off
    relax_grid: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    @cached_property
    def relax_points(self) -> dict[str, Points]:
        """The grid nodes, z-major, as far-field sample sets relax_left / relax_right (fixed for the
        run: built once, sent in every Step)."""
        out = {}
        for side, (xs, zs) in self.relax_grid.items():
            X, Z = np.meshgrid(xs, zs)
            out[f"relax_{side}"] = Points(x=X.ravel(), z=Z.ravel())
        return out

    # the interface maths' linear operators on x_req, fixed for the run (wavecouple.services.broker.interface)
    @cached_property
    def weights(self) -> np.ndarray:
        """Eq. 5's w on x_req (1: the SPH surface, 0: the far field's)."""
        from wavecouple.services.broker.interface import relax_weights
        return relax_weights(self.x_req, self.x0, self.x1, self.relaxation)

    @cached_property
    def surface_filter(self) -> np.ndarray | None:
        """The Savitzky–Golay filter of features shorter than h as a matrix; None where it is a no-op."""
        from wavecouple.services.broker.interface import savgol_operator, smoothing_length
        S = savgol_operator(self.x_req, smoothing_length(self.dp))
        return None if np.array_equal(S, np.eye(len(self.x_req))) else S

    @cached_property
    def phi_filter(self) -> np.ndarray:
        """The 5-point quadratic Savitzky–Golay filter (±2 dx) of the far field's Φ̃ under η-only feedback."""
        from wavecouple.services.broker.interface import savgol_operator
        return savgol_operator(self.x_req, 2.0 * (self.x_req[1] - self.x_req[0]))

    @cached_property
    def potential_ops(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(D, Q) of eq. 4's integral on x_req; None with fewer than 4 points (the trapezoid rule)."""
        from wavecouple.services.broker.interface import potential_operators
        return potential_operators(self.x_req) if len(self.x_req) >= 4 else None

    @cached_property
    def ff_weights(self) -> np.ndarray:
        """1 − w: the far field's share of the returned surface."""
        return 1.0 - self.weights

    def relax(self, sph, ff) -> np.ndarray:
        """Eq. 5: w·sph + (1 − w)·ff on x_req (interface.relax_surface, weights cached)."""
        return self.weights * sph + self.ff_weights * ff

    def potential(self, u_s, w_s, eta, phi_upstream: float) -> np.ndarray:
        """Eq. 4: Φ̃ on x_req from the surface velocities (interface.surface_potential, operators cached)."""
        if self.potential_ops is None:
            from wavecouple.services.broker.interface import surface_potential
            return surface_potential(self.x_req, u_s, w_s, eta, phi_upstream)
        D, Q = self.potential_ops
        return phi_upstream + Q @ (u_s + w_s * (D @ eta))


@dataclass
class Plan:
    scene: object
    scene_json: dict
    scene_hash: str
    run_id: str
    mode: str
    nsteps: int
    dt: float
    gauges: np.ndarray
    zones: dict[str, ZonePlan] = field(default_factory=dict)
    members: dict[str, Register] = field(default_factory=dict)
    farfield_path: str = ""          # the far field's path (linear / nonlinear) and what decided it
    farfield_path_reason: str = ""

    @property
    def coupled(self) -> bool:
        return self.mode != "none" and bool(self.zones)


def needed_services(scene) -> list[str]:
    if scene.coupling.mode == "none":
        return ["farfield"]
    return ["farfield"] + [f"nearfield/{z.name}" for z in scene.zones]


def number_of_steps(scene) -> int:
    return max(1, int(round(scene.run.duration / scene.farfield.dt - 1e-9)))


# --------------------------------------------------------------------------- forming the run


def startup_timeout(scene, timeout: float) -> float:
    """The wait for a service's Ready and its first step, s: ``coupling.startup_timeout_s``, at least
    ``timeout`` (they compile the solvers' kernels, minutes on a cold numba cache)."""
    return max(float(timeout), float(scene.coupling.startup_timeout_s))


def form_run(bl: BrokerLink, scene, run_id: str, *, timeout: float | None = None, version: str = __version__,
             checkpoints: dict[str, str] | None = None) -> Plan:
    """Announce, accept the registrations the scene needs, configure, and wait for every Ready.
    ``checkpoints``: sender → checkpoint file each service restores before its Ready (resume)."""
    checkpoints = checkpoints or {}
    timeout = scene.coupling.timeout_s if timeout is None else timeout
    sj = scene.model_dump(mode="json")
    sh = scene_hash(sj)
    mode = scene.coupling.mode
    needs = needed_services(scene)
    gauges = np.asarray(scene.run.gauges, float)
    plan = Plan(scene=scene, scene_json=sj, scene_hash=sh, run_id=run_id, mode=mode,
                nsteps=number_of_steps(scene), dt=scene.farfield.dt, gauges=gauges)
    zones = [ZoneInfo(name=z.name, x=list(z.x), dp=z.dp) for z in scene.zones] if mode != "none" else []

    def configure(reg: Register) -> None:
        bl.send(reg.role, reg.zone, Configure(
            run_id=run_id, step=-1, t=0.0, sender="broker", instance=reg.instance, scene=sj, scene_hash=sh,
            mode=mode, zone=reg.zone, zones=zones if reg.role == "farfield" else [],
            checkpoint=checkpoints.get(reg.role if reg.zone is None else f"{reg.role}/{reg.zone}"),
            gauges=list(map(float, gauges)) if reg.role == "farfield" else []))

    # 1. registration: announce until every needed service has registered
    deadline = time.monotonic() + timeout
    refusals: list[str] = []
    next_announce = 0.0
    while set(needs) - set(bl.members):
        now = time.monotonic()
        if now >= next_announce:
            missing = sorted(set(needs) - set(bl.members))
            bl.broadcast(Announce(run_id=run_id, step=-1, t=0.0, sender="broker", version=version, scene_hash=sh,
                                  needs=missing))
            next_announce = now + 0.2
        ev = bl.next_event(min(deadline, next_announce))
        if ev is None:
            if time.monotonic() >= deadline:
                missing = sorted(set(needs) - set(bl.members))
                raise RunFailed(f"timeout after {timeout:g} s waiting for the registration of {', '.join(missing)}"
                                + (f" (registered: {', '.join(sorted(bl.members))})" if bl.members else "")
                                + (f"; refused: {'; '.join(refusals[-3:])}" if refusals else ""))
            continue
        kind, sender, msg = ev
        if kind == "dead" and sender in bl.members:
            log(f"{sender} went away before the run started; waiting for it again")
            del bl.members[sender]
            continue
        if kind != "msg" or not isinstance(msg, Register):
            continue
        why = None
        if sender not in needs:
            why = f"{sender} is not needed by scene {scene.name!r} (needs {', '.join(needs)})"
        elif msg.version != version:
            why = f"{sender} runs version {msg.version}, this broker {version}: refused"
        elif msg.scene_hash is not None and msg.scene_hash != sh:
            why = f"{sender} expects scene {msg.scene_hash}, this run is scene {sh}: refused"
        elif sender in bl.members and bl.members[sender].instance != msg.instance:
            other = bl.members[sender]
            why = f"{sender} is already registered (pid {other.pid} on {other.host}): refused"
        if why:
            refusals.append(why)
            bl.refuse("registration", why)
            bl.send_error(msg, why)
            continue
        if sender not in bl.members:
            log(f"registered {sender} (pid {msg.pid} on {msg.host}, version {msg.version})")
        bl.members[sender] = msg
    plan.members = dict(bl.members)

    # 2. configure everyone (again whenever a repeated Register shows it missed its Configure)
    bl.on_register = configure
    for reg in plan.members.values():
        configure(reg)
    ready = bl.wait_for((FarfieldReady, NearfieldReady), needs, -1, "Ready (building the solvers)",
                        startup_timeout(scene, timeout))
    ffr: FarfieldReady = ready["farfield"]
    plan.farfield_path, plan.farfield_path_reason = ffr.path, ffr.path_reason
    if ffr.path:
        log(f"far field: {ffr.path} path ({ffr.path_reason})")
    for z in (scene.zones if mode != "none" else []):
        nr: NearfieldReady = ready[f"nearfield/{z.name}"]
        plan.zones[z.name] = ZonePlan(
            name=z.name, x0=float(z.x[0]), x1=float(z.x[1]), relaxation=float(z.relaxation), dp=float(z.dp),
            x_req=np.asarray(ffr.x_req[z.name], float),
            layer_z={"left": nr.layer_z_left, "right": nr.layer_z_right},
            layer_x_rest={"left": nr.layer_x_rest_left, "right": nr.layer_x_rest_right},
            nbodies=len(nr.bodies), particles=nr.particles)
        plan.zones[z.name].relax_grid = relax_grids(z, scene.farfield.dx, plan.zones[z.name].layer_z)
        if len(plan.zones[z.name].x_req) < 2:
            raise RunFailed(f"zone {z.name}: the far field has only {len(plan.zones[z.name].x_req)} grid points "
                            f"inside {list(z.x)} m; refine farfield.dx")
    log(f"run {run_id} formed: {', '.join(needs)}; {plan.nsteps} steps of {plan.dt:g} s, mode {mode}")
    return plan


def relax_grids(zone, dx_ff: float, layer_z: dict[str, np.ndarray]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Uniform (x, z) grids over the zone's SPH velocity-relaxation zones, one per end: columns at most
    one far-field dx apart (at least 3), levels spanning that end's layers (bed to above the crest)."""
    length = zone.sph_relaxation_length()
    if length <= 0:
        return {}
    nx = max(3, int(np.ceil(length / dx_ff - 1e-9)) + 1)
    x0, x1 = float(zone.x[0]), float(zone.x[1])
    out = {}
    for side, (a, b) in (("left", (x0, x0 + length)), ("right", (x1 - length, x1))):
        lz = np.asarray(layer_z[side], float)
        out[side] = (np.linspace(a, b, nx), np.linspace(lz.min(), lz.max(), max(2, lz.size)))
    return out


def resume_files(scene, path: Path) -> tuple[BrokerState, dict[str, str]]:
    """The broker state and every service's checkpoint file in a checkpoint folder (see :func:`checkpoint`),
    checked against the scene.  Raises RunFailed naming what is missing or does not match."""
    path = Path(path)
    try:
        state = BrokerState.load(path / "broker.json")
    except (OSError, ValueError, TypeError) as e:
        raise RunFailed(f"cannot resume from {path}: broker.json unreadable ({type(e).__name__}: {e}); "
                        "pass a folder written by --checkpoint-every / --checkpoint-at") from None
    sh = scene_hash(scene.model_dump(mode="json"))
    if state.scene_hash != sh:
        raise RunFailed(f"cannot resume from {path}: it is a checkpoint of scene {state.scene_hash}, this scene is "
                        f"{sh} (resume with the scene and --set options of the interrupted run)")
    files = {"farfield": path / "farfield.h5"}
    if scene.coupling.mode != "none":
        files.update({f"nearfield/{z.name}": path / f"nearfield-{z.name}.h5" for z in scene.zones})
    missing = [f"{k} ({v.name})" for k, v in files.items() if not v.exists()]
    if missing:
        raise RunFailed(f"cannot resume from {path}: no checkpoint for {', '.join(missing)}")
    return state, {k: str(v) for k, v in files.items()}


def initial_state(plan: Plan) -> BrokerState:
    st = BrokerState(run_id=plan.run_id, scene_hash=plan.scene_hash)
    for z in plan.zones.values():
        st.displacement[z.name] = {s: np.zeros(len(z.layer_z[s])).tolist() for s in SIDES}
    return st


# --------------------------------------------------------------------------- the coupling step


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


def relax_targets(zp: ZonePlan, vel: dict) -> dict[str, RelaxTarget]:
    """The far-field velocities at t_n and t_{n+1} on the zone's relaxation grids, for the Drive."""
    out = {}
    for side, (xs, zs) in zp.relax_grid.items():
        v = vel[f"relax_{side}"]
        out[side] = RelaxTarget(x=xs, z=zs, uw=v.uw)  # rows u_start, w_start, u, w = u_start, w_start, u_end, w_end
    return out


def run_lockstep(bl: BrokerLink, plan: Plan, state: BrokerState, results=None, *,
                 progress: Callable[[BrokerState, Plan], None] | None = None,
                 checkpoint_at: dict[int, Path] | None = None, stop_after: int | None = None) -> BrokerState:
    """Drive steps state.step … plan.nsteps−1 in lockstep (DESIGN.md §2).  Raises RunFailed.

    Step n is recorded (its results handed to the writer, the progress shown) just after Step n+1 has
    gone to the far field, so that this work overlaps the far field's compute instead of delaying it;
    before a checkpoint, at the end and when a step fails, the finished step is recorded at once."""
    from wavecouple.services.broker.interface import update_layers

    scene, dt, timeout = plan.scene, plan.dt, plan.scene.coupling.timeout_s
    method = LAYER_METHOD[scene.coupling.layer_update]
    # layers follow u at their current positions and so carry the Stokes drift: bound it (interface.update_layers)
    restoring_s = scene.coupling.layer_restoring_s or 4.0 * scene.wave.period
    nearfields = [f"nearfield/{z}" for z in plan.zones] if plan.coupled else []
    hdr = lambda n, t: dict(run_id=plan.run_id, step=n, t=t, sender="broker")  # noqa: E731
    wall0 = t_done = time.perf_counter()
    last = stop_after if stop_after is not None else plan.nsteps
    finished = None  # the step just done, recorded (results, progress) while the far field computes the next

    def record(item: dict) -> None:
        if results is not None:
            for zd in item["zones"].values():
                zd["diagnostics"] = zd["diagnostics"].model_dump()
                zd["bodies"] = [b.model_dump() for b in zd["bodies"]]
            results.append(**item, wall_time_s=time.perf_counter() - wall0)
        if progress is not None:
            progress(state, plan)

    # a run's first step (a resumed run's too) compiles the solvers' kernels: it gets the start-up allowance
    first, first_wait = state.step, (startup_timeout(scene, timeout),
                                     " (its first step compiles the solvers' kernels: coupling.startup_timeout_s)")
    try:
        for n in range(state.step, min(plan.nsteps, last)):
            t_n, t_n1 = n * dt, (n + 1) * dt
            wait_s, note = first_wait if n == first else (timeout, "")

            # 1. far field: step n → n+1, sampling u at the layers' current positions
            points = {z.name: {**{s: Points(x=z.layer_x_rest[s] + state.disp(z.name, s), z=z.layer_z[s]) for s in SIDES},
                               **z.relax_points}
                      for z in plan.zones.values()} if plan.coupled else {}
            step = Step(**hdr(n, t_n), dt=dt, points=points)
            bl.send("farfield", None, step)
            if finished is not None:  # the previous step's results go out while the far field computes
                item, finished = finished, None
                record(item)
            ff: FarfieldState = bl.wait_for(FarfieldState, ["farfield"], n, "FarfieldState" + note, wait_s)["farfield"]
            try:
                check_farfield_state(step, ff, {z.name: z.x_req for z in plan.zones.values()} if plan.coupled else {})
            except ContractError as e:
                raise RunFailed(f"farfield sent a malformed state at step {n}: {e}") from None
            tb = time.perf_counter()

            # 2. layer positions at t_{n+1} (eq. 3 or Adams–Bashforth 2), per zone
            new_disp, used_u = {}, {}
            for z in (plan.zones.values() if plan.coupled else []):
                v = ff.velocities[z.name]
                used_u[z.name] = {s: v[s].u_start for s in SIDES}
                new_disp[z.name] = {s: update_layers(state.disp(z.name, s), v[s].u_start, dt,
                                                     u_prev=state.uprev(z.name, s), method=method,
                                                     restoring_s=restoring_s) for s in SIDES}

            # 3. every near field advances over [t_n, t_{n+1}], all zones in parallel
            drives = {}
            for z in (plan.zones.values() if plan.coupled else []):
                drives[z.name] = Drive(**hdr(n, t_n), zone=z.name, t_end=t_n1,
                                       left_start=state.disp(z.name, "left"), left_end=new_disp[z.name]["left"],
                                       right_start=state.disp(z.name, "right"), right_end=new_disp[z.name]["right"],
                                       x_req=z.x_req, relax=relax_targets(z, ff.velocities[z.name]))
                bl.send("nearfield", z.name, drives[z.name])
            tb_nf = time.perf_counter()
            nfs = bl.wait_for(NearfieldState, nearfields, n, "NearfieldState" + note, wait_s) if nearfields else {}
            tc = time.perf_counter()

            # 4. interface maths: relaxation (eq. 5), filter, surface potential (eq. 4)
            zones_out, overwrite = {}, {}
            for z in (plan.zones.values() if plan.coupled else []):
                ns: NearfieldState = nfs[f"nearfield/{z.name}"]
                try:
                    check_nearfield_state(drives[z.name], ns, z.nbodies)
                except ContractError as e:
                    raise RunFailed(f"nearfield/{z.name} sent a malformed state at step {n}: {e}") from None
                surf = ff.surface[z.name]
                eta, phi = returned_surface(z, ns.eta_sph, ns.u_s, ns.w_s, surf.eta, surf.phi,
                                            filter=scene.coupling.filter, feedback=scene.coupling.feedback)
                overwrite[z.name] = Overwrite(x_lo=z.x0, x_hi=z.x1, x=z.x_req, eta=eta, phi=phi)
                zones_out[z.name] = dict(eta_sph=ns.eta_sph, eta=eta, eta_ff=surf.eta, phi=phi,
                                         layer_left=new_disp[z.name]["left"], layer_right=new_disp[z.name]["right"],
                                         diagnostics=ns.diagnostics, bodies=ns.bodies)

            # 5. two-way: the far field overwrites η, Φ̃ inside the zones before step n+1
            if plan.mode == "two-way" and overwrite:
                bl.send("farfield", None, Feedback(**hdr(n, t_n1), zones=overwrite))

            # 6. the step is done: new broker state; its results are recorded during the next step
            for zname in new_disp:
                state.set_layers(zname, new_disp[zname], used_u[zname])
            state.step, state.t = n + 1, t_n1
            state.refused = dict(bl.refused)
            t_end = time.perf_counter()
            # wall: from the previous step's end, so the recording of that step (done meanwhile) counts
            nf_s = {zn: nfs[f"nearfield/{zn}"].step_s for zn in zones_out}
            broker_s = (tb_nf - tb) + (t_end - tc)  # interface maths (the results append is timed as write_s)
            wall_s, t_done = t_end - t_done, t_end
            messaging = wall_s - ff.compute_s - max(nf_s.values(), default=0.0) - broker_s
            finished = dict(step=n, t=t_n1, gauges_eta=ff.gauges, zones=zones_out,
                            timing=dict(wall_s=wall_s, farfield_s=ff.compute_s, nearfield_s=nf_s, broker_s=broker_s,
                                        messaging_s=max(messaging, 0.0)))
            if checkpoint_at and state.step in checkpoint_at:
                item, finished = finished, None
                record(item)  # the results up to the checkpoint are on disk with it
                checkpoint(bl, plan, state, checkpoint_at[state.step])
    except BaseException:
        if finished is not None:  # the step finished before the failure is kept
            try:
                record(finished)
            except Exception as e:  # noqa: BLE001 - the failure in flight is the one to report
                log(f"step {finished['step']} could not be recorded: {type(e).__name__}: {e}")
        raise
    if finished is not None:
        item, finished = finished, None
        record(item)
    return state


# --------------------------------------------------------------------------- checkpoint


def checkpoint(bl: BrokerLink, plan: Plan, state: BrokerState, path: Path) -> dict[str, str]:
    """Every service saves its state under ``path``; the broker adds ``broker.json``.  Returns sender → file."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    tag = f"step{state.step}"
    bl.broadcast(Checkpoint(run_id=plan.run_id, step=state.step, t=state.t, sender="broker", path=str(path), tag=tag))
    done = bl.wait_for(CheckpointDone, list(plan.members), state.step, f"CheckpointDone ({tag})",
                       plan.scene.coupling.timeout_s)
    files = {s: m.path for s, m in done.items()}
    state.checkpoints.append(str(path))
    files["broker"] = str(state.save(path / "broker.json"))
    log(f"checkpoint {tag} written to {path}")
    return files
