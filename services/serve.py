"""``wavecouple serve ROLE``: one service on this host, dispatched by role.

The broker package never imports the solvers (docs/architecture.md; tests/test_architecture.py),
so the choice between broker, far field and near field is made here, above all three.
"""
from __future__ import annotations

import sys
from pathlib import Path


def serve(role: str, *, zone: str | None = None, connect: list[str] | None = None, listen: list[str] | None = None,
          zenoh_config: str | None = None, run_id: str | None = None, scene=None, out_dir: Path | str = "out",
          progress: bool = True, report: bool = True, factory: str | None = None, insecure: bool = False,
          **recovery) -> int:
    """Run one service on this host; returns its exit code.

    * broker: needs ``scene`` (a Scene or a path to a scene TOML); ``recovery``: checkpoint_every,
      keep_checkpoints, restarts, resume; see :func:`wavecouple.services.broker.run.serve_broker`.
    * farfield / nearfield (``zone`` required): connect to the broker at ``connect``; join the run
      ``run_id`` or the first broker that announces one.
    """
    connect, listen = list(connect or []), list(listen or [])
    if role == "broker":
        from wavecouple.services.broker.run import serve_broker
        return serve_broker(scene, connect=connect, listen=listen, zenoh_config=zenoh_config, run_id=run_id,
                            out_dir=out_dir, progress=progress, report=report, insecure=insecure, **recovery)
    if not connect and not zenoh_config:
        print(f"serve {role}: --connect ENDPOINT (the broker's router) or --zenoh-config FILE is required",
              file=sys.stderr)
        return 2
    if role == "farfield":
        from wavecouple.services.farfield.service import serve as ff_serve
        return ff_serve(connect=connect, listen=listen, zenoh_config=zenoh_config, run_id=run_id, factory=factory)
    if role == "nearfield":
        if not zone:
            print("serve nearfield: --zone NAME is required", file=sys.stderr)
            return 2
        from wavecouple.services.nearfield.service import serve as nf_serve
        return nf_serve(zone=zone, connect=connect, listen=listen, zenoh_config=zenoh_config, run_id=run_id,
                        factory=factory)
    print(f"serve: unknown role {role!r} (broker, farfield, nearfield)", file=sys.stderr)
    return 2
