"""The near-field service for one SPH zone: a thin adapter from protocol messages to :class:`NearField` calls.

``python -m wavecouple.services.nearfield.service --zone z1 --connect tcp/HOST:7447`` (or ``wavecouple serve nearfield``).

Per step n: Drive(n, t_n → t_{n+1}, layer displacements at both ends, x_req) → NearfieldState
(:func:`.exchange.nearfield_state`: η_SPH and surface u, w at x_req, body states, diagnostics, snapshots).
"""
from __future__ import annotations

import time

import numpy as np

from wavecouple.schemas.messages import BodyInfo, Checkpoint, CheckpointDone, Configure, Drive, NearfieldReady
from wavecouple.services import __version__
from wavecouple.services.checkpoints import save_service_file
from wavecouple.services.nearfield.exchange import nearfield_state
from wavecouple.services.protocol import RunFailed, ServiceLink, serve_role, service_argparser, service_options

DEFAULT_FACTORY = "wavecouple.services.nearfield.build:nearfield_from_zone"


def restore_nearfield(path: str, zone: str, sha256: str | None = None):
    """(NearField, next step) from a checkpoint file this service wrote (``nearfield-<zone>.h5``)."""
    from wavecouple.services.checkpoints import restore
    from wavecouple.services.nearfield.solver import NearField

    return restore(path, "nearfield", NearField.load_checkpoint, f"zone {zone}", zone=zone, sha256=sha256)


def _body(link: ServiceLink, cfg: Configure, factory) -> int:
    from wavecouple.schemas.scene import validate_scene

    scene, _ = validate_scene(cfg.scene, "scene from the broker")
    zone = scene.zone(link.zone)
    t0 = time.perf_counter()
    expect = 0
    if cfg.checkpoint is not None:  # resume: the state this service saved on a Checkpoint command
        nf, expect = restore_nearfield(cfg.checkpoint, link.zone, cfg.checkpoint_sha256)
        nf.threads = (zone.sph or {}).get("threads")
    else:
        nf = factory(scene, link.zone)
    diag = nf.diagnostics()
    bodies = [BodyInfo(shape=b.shape, mass=float(s.get("mass", b.mass or 0.0)), dof=list(b.dof))
              for b, s in zip(zone.bodies, nf.bodies_state())]
    link.send(NearfieldReady(**link.header(-1, nf.t), zone=link.zone, particles=int(diag["particles"]), dp=zone.dp,
                             layer_z_left=np.asarray(nf.layer_z["left"], float),
                             layer_z_right=np.asarray(nf.layer_z["right"], float),
                             layer_x_rest_left=float(nf.layer_x_rest["left"]),
                             layer_x_rest_right=float(nf.layer_x_rest["right"]),
                             bodies=bodies, build_s=time.perf_counter() - t0))
    idle_s = max(3600.0, 10 * scene.coupling.timeout_s)
    while True:
        msg = link.next_message(idle_s)
        if msg is None:
            return 0
        if isinstance(msg, Checkpoint):
            done = save_service_file(msg.path, f"nearfield-{link.zone}.h5", "nearfield", nf.save_checkpoint,
                                     step=expect, zone=link.zone, version=__version__)
            link.send(CheckpointDone(**link.header(msg.step, nf.t), tag=msg.tag, **done))
            continue
        if not isinstance(msg, Drive):
            continue
        if msg.step != expect or msg.zone != link.zone:
            link.log(f"refused Drive for step {msg.step}, zone {msg.zone} (expected step {expect}, zone {link.zone})")
            continue
        if abs(msg.t - nf.t) > 1e-6 * max(1.0, msg.t_end - msg.t):
            raise RunFailed(f"Drive {msg.step}: starts at t = {msg.t} but the zone is at t = {nf.t}")
        link.send(nearfield_state(nf, msg, snapshot_every=scene.run.snapshot_every))
        expect += 1


def serve(*, zone: str, **options) -> int:
    """Run the near-field service of ``zone`` until the broker shuts it down (0 done, 1 failed, 2 refused);
    ``options`` as :func:`wavecouple.services.protocol.serve_role`."""
    return serve_role("nearfield", zone, _body, DEFAULT_FACTORY, **options)


def main(argv: list[str] | None = None) -> int:
    a = service_argparser("nearfield").parse_args(argv)
    return serve(zone=a.zone, **service_options(a))


if __name__ == "__main__":
    raise SystemExit(main())
