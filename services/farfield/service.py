"""The far-field service: a thin adapter from protocol messages to :class:`FarField` calls.

``python -m wavecouple.services.farfield.service --connect tcp/HOST:7447`` (or ``wavecouple serve farfield``).
The scene comes from the broker's Configure: a service host needs no scene file.

Per step n (docs/architecture.md): Step(n, t_n, points) → sample u, w at the layers' points (t_n) →
RK4 step → sample again (t_{n+1}), η and Φ̃ at every zone's x_req, η at the gauges →
FarfieldState.  In two-way mode the Feedback of step n is applied before Step n+1 is taken
(a Step that arrives first waits for it).
"""
from __future__ import annotations

import time

import numpy as np

from wavecouple.schemas.messages import Checkpoint, CheckpointDone, Configure, FarfieldReady, Feedback, Step
from wavecouple.services import __version__
from wavecouple.services.checkpoints import save_service_file
from wavecouple.services.farfield.exchange import farfield_state
from wavecouple.services.protocol import RunFailed, ServiceLink, serve_role, service_argparser, service_options

DEFAULT_FACTORY = "wavecouple.services.farfield.build:farfield_from_scene"


def restore_farfield(path: str, sha256: str | None = None):
    """(FarField, next step) from a checkpoint file this service wrote (``farfield.h5``)."""
    from wavecouple.services.checkpoints import restore
    from wavecouple.services.farfield.solver import FarField

    return restore(path, "farfield", FarField.load_checkpoint, "the far field", sha256=sha256)


def _body(link: ServiceLink, cfg: Configure, factory) -> int:
    from wavecouple.schemas.scene import validate_scene

    scene, _ = validate_scene(cfg.scene, "scene from the broker")
    t0 = time.perf_counter()
    expect = 0                 # next step to take
    if cfg.checkpoint is not None:  # resume: the state this service saved on a Checkpoint command
        ff, expect = restore_farfield(cfg.checkpoint, cfg.checkpoint_sha256)
    else:
        ff = factory(scene)
    x_req = {z.name: np.asarray(ff.grid_points_in(z.x[0], z.x[1]), float) for z in cfg.zones}
    gauges = np.asarray(cfg.gauges, float)
    nx = len(getattr(ff, "x", [])) or int(round(scene.flume.length / scene.farfield.dx)) + 1
    path = getattr(ff, "path", None)
    if path is not None:
        link.log(f"{path.path} path: {path.reason}")
    link.send(FarfieldReady(**link.header(-1, ff.t), nx=nx, dx=scene.farfield.dx, levels=scene.farfield.levels,
                            x_req=x_req, gauges=gauges, build_s=time.perf_counter() - t0,
                            path="" if path is None else path.path, path_reason="" if path is None else path.reason))
    two_way = cfg.mode == "two-way" and bool(cfg.zones)
    awaiting_feedback = None   # step whose Feedback must come before the next Step or Checkpoint
    # A Step or Checkpoint that arrived before that Feedback waits for it, in arrival order: the broker
    # sends Feedback first, but they travel on different keys, whose relative order is not guaranteed
    # (a checkpoint taken before the overwrite would resume from a state the run never had).
    held: list[Step | Checkpoint] = []
    feedback: Feedback | None = None  # received, applied before the next Step or Checkpoint
    overwrite_s = 0.0                 # its time, added to that Step's compute_s
    idle_s = max(3600.0, 10 * scene.coupling.timeout_s)
    while True:
        msg = held.pop(0) if (held and awaiting_feedback is None) else link.next_message(idle_s)
        if msg is None:
            return 0
        if isinstance(msg, Feedback):
            if msg.step != awaiting_feedback:
                link.log(f"refused Feedback for step {msg.step} (awaiting {awaiting_feedback})")
                continue
            # applied when the next Step or Checkpoint is taken, so that the Step, sent right after it,
            # is not kept waiting for this thread (its overwrite is far-field work: timed in compute_s)
            feedback, awaiting_feedback = msg, None
            continue
        if isinstance(msg, (Step, Checkpoint)) and awaiting_feedback is not None:
            held.append(msg)
            continue
        if isinstance(msg, (Step, Checkpoint)) and feedback is not None:  # the state is t_{n+1}: apply it now
            tc = time.perf_counter()
            for ow in feedback.zones.values():
                ff.overwrite(ow.x_lo, ow.x_hi, ow.x, ow.eta, ow.phi)
            feedback, overwrite_s = None, time.perf_counter() - tc
        if isinstance(msg, Checkpoint):
            done = save_service_file(msg.path, "farfield.h5", "farfield", ff.save_checkpoint, step=expect,
                                     version=__version__)
            link.send(CheckpointDone(**link.header(msg.step, ff.t), tag=msg.tag, **done))
            continue
        if not isinstance(msg, Step):
            continue
        if msg.step != expect:
            link.log(f"refused Step {msg.step} (expected step {expect})")
            continue
        if abs(msg.dt - scene.farfield.dt) > 1e-12 * scene.farfield.dt or abs(msg.t - ff.t) > 1e-6 * max(1.0, msg.dt):
            raise RunFailed(f"Step {msg.step}: t = {msg.t}, dt = {msg.dt} do not match the far field "
                            f"(t = {ff.t}, dt = {scene.farfield.dt})")
        link.send(farfield_state(ff, msg, x_req, gauges, extra_s=overwrite_s,
                                 snapshot_every=scene.run.snapshot_every))
        overwrite_s = 0.0
        expect += 1
        if two_way:
            awaiting_feedback = msg.step


def serve(**options) -> int:
    """Run the far-field service until the broker shuts it down (0 done, 1 failed, 2 refused by the broker);
    ``options`` as :func:`wavecouple.services.protocol.serve_role`."""
    return serve_role("farfield", None, _body, DEFAULT_FACTORY, **options)


def main(argv: list[str] | None = None) -> int:
    return serve(**service_options(service_argparser("farfield").parse_args(argv)))


if __name__ == "__main__":
    raise SystemExit(main())
