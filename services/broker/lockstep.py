"""The broker's run: registration, configuration, and the lockstep loop (docs/architecture.md).

:func:`form_run` gathers the services the scene needs (refusing others), configures them and
collects their Ready build info into a :class:`Plan`.  :func:`run_lockstep` is the coupling loop,
one function to read top to bottom.  :func:`checkpoint` makes every service save its state.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from wavecouple.schemas.messages import (SIDES, Announce, Checkpoint, CheckpointDone, Configure, Drive, FarfieldReady,
                                         FarfieldState, Feedback, NearfieldReady, NearfieldState, Register, Step,
                                         ZoneInfo, check_farfield_state, check_nearfield_state, scene_hash,
                                         sender_name)
from wavecouple.services import __version__
from wavecouple.services.protocol import BrokerLink, RunFailed, log
from wavecouple.services.broker.state import BrokerState
from wavecouple.services.coupling.step import (Coupling, drive, number_of_steps, points, step, wall_limit_reached,
                                              writer_zones)
from wavecouple.services.coupling.zone import ZonePlan, zone_plan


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


# --------------------------------------------------------------------------- forming the run


def startup_timeout(scene, timeout: float) -> float:
    """The wait for a service's Ready and its first step, s: ``coupling.startup_timeout_s``, at least
    ``timeout`` (they compile the solvers' kernels, minutes on a cold numba cache)."""
    return max(float(timeout), float(scene.coupling.startup_timeout_s))


def form_run(bl: BrokerLink, scene, run_id: str, *, timeout: float | None = None, version: str = __version__,
             checkpoints: dict[str, str] | None = None, checkpoint_sha256: dict[str, str] | None = None) -> Plan:
    """Announce, accept the registrations the scene needs, configure, and wait for every Ready.
    ``checkpoints``: sender → checkpoint file each service restores before its Ready (resume), with the
    SHA-256 it had when written (``checkpoint_sha256``: the service refuses another file)."""
    checkpoints, checkpoint_sha256 = checkpoints or {}, checkpoint_sha256 or {}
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
            checkpoint=checkpoints.get(sender_name(reg.role, reg.zone)),
            checkpoint_sha256=checkpoint_sha256.get(sender_name(reg.role, reg.zone)),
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
        plan.zones[z.name] = zone_plan(z, scene.farfield.dx, ffr.x_req[z.name],
                                       layer_z={"left": nr.layer_z_left, "right": nr.layer_z_right},
                                       layer_x_rest={"left": nr.layer_x_rest_left, "right": nr.layer_x_rest_right},
                                       nbodies=len(nr.bodies), particles=nr.particles)
        if len(plan.zones[z.name].x_req) < 2:
            raise RunFailed(f"zone {z.name}: the far field has only {len(plan.zones[z.name].x_req)} grid points "
                            f"inside {list(z.x)} m; refine farfield.dx")
    bl.link.max_bytes = largest_payload(plan, ffr.nx)
    log(f"run {run_id} formed: {', '.join(needs)}; {plan.nsteps} steps of {plan.dt:g} s, mode {mode}; "
        f"messages over {bl.link.max_bytes:,} bytes are dropped unread")
    return plan


def largest_payload(plan: Plan, nx: int) -> int:
    """The size limit of a message to the broker (bytes): 4x the largest state this run can send (every
    array a float64, two snapshots included: a zone's particles 64 B each, the far field's surface 16 B a
    point) and 1 MB for the rest."""
    ff = 16 * len(plan.gauges) + 2 * 16 * nx
    nf = 0
    for z in plan.zones.values():
        nodes = sum(len(g[0]) * len(g[1]) for g in z.relax_grid.values())
        layers = sum(len(v) for v in z.layer_z.values())
        ff += 8 * (4 * (layers + nodes) + 2 * len(z.x_req))
        nf = max(nf, 2 * 64 * z.particles + 24 * len(z.x_req))
    return 4 * max(ff, nf) + 2 ** 20


def initial_state(plan: Plan) -> BrokerState:
    st = BrokerState(run_id=plan.run_id, scene_hash=plan.scene_hash)
    for z in plan.zones.values():
        st.displacement[z.name] = {s: np.zeros(len(z.layer_z[s])).tolist() for s in SIDES}
    return st


# --------------------------------------------------------------------------- the coupling step


def run_lockstep(bl: BrokerLink, plan: Plan, state: BrokerState, results=None, *,
                 progress: Callable[[BrokerState, Plan], None] | None = None,
                 checkpoint_at=None, stop_after: int | None = None) -> BrokerState:
    """Drive steps state.step … plan.nsteps−1 in lockstep (docs/architecture.md#the-coupling-step).
    Raises RunFailed.  Each step: send the Step → wait for the far field → send every zone its Drive →
    wait for the zones → the pure coupling step (wavecouple.services.coupling.step) → send the Feedback.

    Step n is recorded (its results handed to the writer, the progress shown) just after Step n+1 has
    gone to the far field, so that this work overlaps the far field's compute instead of delaying it;
    before a checkpoint, at the end and when a step fails, the finished step is recorded at once.

    ``checkpoint_at``: the steps to checkpoint after, asked as ``step in checkpoint_at`` and
    ``checkpoint_at[step]`` → folder: a {step: folder} dict or a lazy
    :class:`wavecouple.services.checkpoints.Schedule` (whose ``keep`` prunes the older ones)."""
    c = Coupling.from_scene(plan.scene, plan.zones if plan.coupled else {})
    dt, timeout = plan.dt, plan.scene.coupling.timeout_s
    hdr = lambda n, t: dict(run_id=plan.run_id, step=n, t=t, sender="broker")  # noqa: E731
    wall0 = t_done = time.perf_counter()
    last = stop_after if stop_after is not None else plan.nsteps
    finished = None  # the step just done, recorded (results, progress) while the far field computes the next

    def record(item: dict) -> None:
        if results is not None:
            results.append(**{**item, "zones": writer_zones(item["zones"])}, wall_time_s=time.perf_counter() - wall0)
        if progress is not None:
            progress(state, plan)

    # a run's first step (a resumed run's too) compiles the solvers' kernels: it gets the start-up allowance
    first, first_wait = state.step, (startup_timeout(plan.scene, timeout),
                                     " (its first step compiles the solvers' kernels: coupling.startup_timeout_s)")
    try:
        for n in range(state.step, min(plan.nsteps, last)):
            t_n, t_n1 = n * dt, (n + 1) * dt
            wait_s, note = first_wait if n == first else (timeout, "")
            layers = state.layers()

            # 1. the far field steps n → n+1, sampling u at the layers' current positions
            stp = Step(**hdr(n, t_n), dt=dt, points=points(c, layers))
            bl.send("farfield", None, stp)
            if finished is not None:  # the previous step's results go out while the far field computes
                item, finished = finished, None
                record(item)
            ff = wait_farfield(bl, plan, stp, wait_s, note)
            tb = time.perf_counter()

            # 2. the layers at t_{n+1}; every zone advances over [t_n, t_{n+1}], all in parallel
            bodies, layers_next = drive(c, layers, ff)
            drives = {zn: Drive(**hdr(n, t_n), t_end=t_n1, **kw) for zn, kw in bodies.items()}
            for zn, d in drives.items():
                bl.send("nearfield", zn, d)
            tb_nf = time.perf_counter()
            nfs = wait_nearfields(bl, plan, drives, n, wait_s, note)
            tc = time.perf_counter()

            # 3. the interface maths; two-way: the far field overwrites η, Φ̃ inside the zones before step n+1
            out = step(c, ff, nfs, layers_next)
            if out.feedback:
                bl.send("farfield", None, Feedback(**hdr(n, t_n1), zones=out.feedback))

            # 4. the step is done: new broker state; its results are recorded during the next step
            for zname, disp in layers_next.disp.items():
                state.set_layers(zname, disp, layers_next.u_prev[zname])
            state.step, state.t = n + 1, t_n1
            state.refused = dict(bl.refused)
            t_end = time.perf_counter()
            # wall: from the previous step's end, so the recording of that step (done meanwhile) counts
            nf_s = {zn: nfs[zn].step_s for zn in out.rows}
            broker_s = (tb_nf - tb) + (t_end - tc)  # interface maths (the results append is timed as write_s)
            wall_s, t_done = t_end - t_done, t_end
            messaging = wall_s - ff.compute_s - max(nf_s.values(), default=0.0) - broker_s
            finished = dict(step=n, t=t_n1, gauges_eta=ff.gauges, zones=out.rows,
                            surface_snapshots=[s.model_dump() for s in ff.snapshots],
                            timing=dict(wall_s=wall_s, farfield_s=ff.compute_s, nearfield_s=nf_s, broker_s=broker_s,
                                        messaging_s=max(messaging, 0.0)))
            over = wall_limit_reached(plan.scene, time.perf_counter() - wall0, state.step)
            if over:
                raise RunFailed(over)
            if checkpoint_at and state.step in checkpoint_at:
                item, finished = finished, None
                record(item)  # the results up to the checkpoint are on disk with it
                checkpoint(bl, plan, state, checkpoint_at[state.step], keep=getattr(checkpoint_at, "keep", None))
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


def wait_farfield(bl: BrokerLink, plan: Plan, stp: Step, wait_s: float, note: str) -> FarfieldState:
    """The far field's state of Step ``stp``, checked against it.  Raises RunFailed."""
    x_req = {z.name: z.x_req for z in plan.zones.values()} if plan.coupled else {}
    return bl.wait_for(FarfieldState, ["farfield"], stp.step, "FarfieldState" + note, wait_s,
                       check=lambda _s, m: check_farfield_state(stp, m, x_req))["farfield"]


def wait_nearfields(bl: BrokerLink, plan: Plan, drives: dict[str, Drive], n: int, wait_s: float,
                    note: str) -> dict[str, NearfieldState]:
    """Every driven zone's state of step ``n`` (zone name → state), checked against its Drive.  Raises RunFailed."""
    if not drives:
        return {}
    def fits(sender: str, msg: NearfieldState) -> None:
        zn = sender.split("/", 1)[1]
        check_nearfield_state(drives[zn], msg, plan.zones[zn].nbodies)

    got = bl.wait_for(NearfieldState, [f"nearfield/{zn}" for zn in drives], n, "NearfieldState" + note, wait_s,
                      check=fits)
    return {zn: got[f"nearfield/{zn}"] for zn in drives}

# --------------------------------------------------------------------------- checkpoint

CHECKPOINT_HISTORY = 16   # the checkpoint folders broker.json remembers


def checkpoint(bl: BrokerLink, plan: Plan, state: BrokerState, path: Path, *, keep: int | None = None) -> dict[str, str]:
    """Every service saves its state under ``path`` (each file written atomically); then the broker
    writes ``broker.json``: its state and the manifest of every file (name, size, SHA-256, step), the
    commit marker, written last and atomically: a folder without it is no checkpoint
    (wavecouple.services.checkpoints).  ``keep``: then delete the complete checkpoints beside it beyond
    the newest ``keep``.  Returns sender → file."""
    from wavecouple.services import checkpoints

    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    checkpoints.uncommit(path)  # a folder written again is no checkpoint until its new manifest
    tag = f"step{state.step}"
    bl.broadcast(Checkpoint(run_id=plan.run_id, step=state.step, t=state.t, sender="broker", path=str(path), tag=tag))
    done = bl.wait_for(CheckpointDone, list(plan.members), state.step, f"CheckpointDone ({tag})",
                       plan.scene.coupling.timeout_s)
    files = {s: m.path for s, m in done.items()}
    # bounded: a run checkpointed every step would otherwise rewrite an ever longer list each time
    state.checkpoints = (state.checkpoints + [str(path)])[-CHECKPOINT_HISTORY:]
    try:
        man = checkpoints.manifest(path, {s: dict(path=m.path, size=m.size, sha256=m.sha256) for s, m in done.items()},
                                   step=state.step, t=state.t, scene_hash=plan.scene_hash, version=__version__,
                                   state_json=state.to_json(), hosts={s: r.host for s, r in bl.members.items()})
    except checkpoints.CheckpointError as e:
        raise RunFailed(str(e)) from None
    files["broker"] = str(state.save(path / checkpoints.BROKER_FILE, manifest=man))
    log(f"checkpoint {tag} written to {path}")
    checkpoints.prune(path, keep)
    return files
