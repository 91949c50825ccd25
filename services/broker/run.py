"""Entry points for the CLI (the lead wires them into ``services/cli.py``):

* :func:`run_scene` — ``wavecouple run SCENE``: the embedded default.  Opens the Zenoh router on
  127.0.0.1 inside the broker, starts the far field and one near field per zone as child
  processes, drives the run with a progress bar, writes ``results.h5`` and then the report,
  and stops every child it started on success, failure or Ctrl-C.
* :func:`serve_broker` — ``wavecouple serve broker``: the broker alone, on any host (the per-role
  dispatch of ``wavecouple serve`` is :func:`wavecouple.services.serve.serve`; the broker starts the
  solvers only as processes, never imports them: tests/test_architecture.py).
"""
from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Callable

from wavecouple.schemas.messages import Shutdown
from wavecouple.services import BLAS_THREADS
from wavecouple.services import __version__
from wavecouple.services import logs
from wavecouple.services.broker.lockstep import form_run, initial_state, resume_files, run_lockstep
from wavecouple.services.logs import Progress   # the bar of `wavecouple run`, `validate` and `case`
from wavecouple.services.protocol import BrokerLink, RunFailed
from wavecouple.services.broker.results import open_writer
from wavecouple.services.transport import Link, open_router, open_serving_router

_LOG = logging.getLogger("wavecouple.broker")


def new_run_id() -> str:
    return "r" + uuid.uuid4().hex[:10]


# --------------------------------------------------------------------------- the broker proper


def broker_main(link: Link, scene, run_id: str, out_dir: Path, *, progress: bool = True,
                poll: Callable[[], None] | None = None, checkpoint_at: dict | None = None,
                quiet: bool = False, resume: Path | None = None, label: str = "") -> tuple[bool, str]:
    """Form the run, drive it, write ``out_dir/results.h5``.  Returns (ok, reason).
    ``resume``: a checkpoint folder of an interrupted run of this scene in ``out_dir``: every service
    restores its state from it, results.h5 is continued from that step.  ``label``: the progress lines'
    prefix (the validation campaign's run)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    bl = BrokerLink(link, run_id, poll=poll, quiet=quiet)
    results = None
    bar = Progress(progress, label=label)
    status, ok = "failed: unknown", False
    try:
        resumed, files = resume_files(scene, resume) if resume is not None else (None, None)
        plan = form_run(bl, scene, run_id, checkpoints=files)
        zones = {z.name: dict(x=z.x_req, nbodies=z.nbodies, nlayers=(len(z.layer_z["left"]), len(z.layer_z["right"])))
                 for z in plan.zones.values()}
        try:
            results = open_writer(out_dir / "results.h5", scene_json=plan.scene_json, version=__version__,
                                   run_id=run_id, mode=plan.mode, gauges_x=plan.gauges, zones=zones,
                                   resume_step=None if resumed is None else resumed.step,
                                   attrs=dict(farfield_path=plan.farfield_path,
                                              farfield_path_reason=plan.farfield_path_reason))
        except (OSError, ValueError) as e:
            raise RunFailed(str(e)) from None
        if resumed is not None:
            state = resumed
            state.run_id = run_id
            _LOG.info(f"resumed from {resume} at step {state.step} (t = {state.t:g} s)")
        else:
            state = initial_state(plan)
        import wavecouple.services.coupling.interface  # noqa: F401 - its scipy import is not the first step's wall time
        bar.start()
        run_lockstep(bl, plan, state, results, progress=bar, checkpoint_at=checkpoint_at)
        status, ok = "complete", True
        reason = f"complete: {state.step} steps, {state.t:g} s simulated"
    except RunFailed as e:
        status, reason = f"failed: {e}", str(e)
    except KeyboardInterrupt:
        status, reason = "failed: interrupted (Ctrl-C)", "interrupted (Ctrl-C)"
    except Exception as e:  # noqa: BLE001 - a broker bug still ends the run cleanly, with its reason
        reason = f"broker error: {type(e).__name__}: {e}"
        _LOG.exception(reason)
        status = f"failed: {reason}"
    finally:
        bar.close()
        try:
            bl.broadcast(Shutdown(run_id=run_id, step=-1, t=0.0, sender="broker",
                                  reason=status, ok=status == "complete"))
        except Exception:  # noqa: BLE001 - the session may be gone already
            pass
        if results is not None:
            results.finish(status, time.perf_counter() - t0,
                           extra={"refused": json.dumps(dict(bl.refused)),
                                  "services": json.dumps({s: dict(host=r.host, pid=r.pid, version=r.version)
                                                          for s, r in bl.members.items()})})
    if sum(bl.refused.values()):
        _LOG.warning(f"refused messages: {dict(bl.refused)}")
    return ok, reason


def _write_report(out_dir: Path) -> None:
    try:
        from wavecouple.services.broker.report import write_report
    except ImportError as e:
        _LOG.warning(f"no report: wavecouple.services.broker.report is not available ({e})")
        return
    try:
        write_report(out_dir)
    except Exception as e:  # noqa: BLE001 - the run itself succeeded; say so and go on
        _LOG.warning(f"report failed: {type(e).__name__}: {e}")


# --------------------------------------------------------------------------- children


class Children:
    """The service processes started by the embedded broker; logs under ``out_dir/logs``."""

    def __init__(self, log_dir: Path):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}
        self._files = []

    def start(self, name: str, argv: list[str], env: dict | None = None) -> None:
        fh = open(self.log_dir / f"{name.replace('/', '-')}.log", "wb")
        self._files.append(fh)
        e = dict(os.environ, PYTHONUNBUFFERED="1")
        e[logs.LEVEL_ENV] = logs.child_level()   # the services log as the broker does (logs.setup in serve_role)
        for k in BLAS_THREADS:   # one BLAS thread per service (services.BLAS_THREADS); the user's setting wins
            e.setdefault(k, "1")
        e.update(env or {})
        self.procs[name] = subprocess.Popen([sys.executable, "-m", *argv], stdout=fh, stderr=subprocess.STDOUT,
                                            env=e, start_new_session=True)
        _LOG.debug(f"started {name} (pid {self.procs[name].pid}): {' '.join(argv)}; its log: {fh.name}")

    def check(self) -> None:
        """Raise RunFailed if a child exited with an error (covers deaths before registration)."""
        for name, p in self.procs.items():
            rc = p.poll()
            if rc is not None and rc != 0:
                tail = self.tail(name)
                # the same words as a vanished liveliness token (protocol.wait_for): whichever is seen first
                raise RunFailed(f"{name} died: its process exited with code {rc}" + (f": {tail}" if tail else ""))

    def tail(self, name: str, n: int = 3) -> str:
        try:
            lines = (self.log_dir / f"{name.replace('/', '-')}.log").read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return " | ".join(lines[-n:])

    def stop(self, grace_s: float = 5.0) -> None:
        deadline = time.monotonic() + grace_s
        for p in self.procs.values():
            try:
                p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for p in self.procs.values():
            if p.poll() is None:
                p.terminate()
        for p in self.procs.values():
            try:
                p.wait(2.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(2.0)
        for fh in self._files:
            fh.close()


def service_argv(role: str, zone: str | None, endpoint: str, run_id: str, factory: str | None = None) -> list[str]:
    argv = [f"wavecouple.services.{role}.service", "--connect", endpoint, "--run-id", run_id, "--wait", "120"]
    if zone is not None:
        argv += ["--zone", zone]
    if factory:
        argv += ["--factory", factory]
    return argv


# --------------------------------------------------------------------------- CLI entry points


def _on_sigterm_interrupt():
    """SIGTERM behaves like Ctrl-C (children are stopped either way); returns the old handler."""
    def handler(signum, frame):
        raise KeyboardInterrupt()
    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        return None


def run_scene(scene, out_dir: Path, *, progress: bool = True, listen: str | None = None, report: bool = True,
              factories: dict[str, str] | None = None, checkpoint_at: dict | None = None,
              child_env: dict[str, dict] | None = None, resume: Path | None = None,
              checkpoint_every: int | None = None, label: str = "") -> int:
    """``wavecouple run``: the whole coupled run on this machine.  Returns 0 on success, 1 on failure
    (the reason is printed).  ``listen``: router endpoint (default ``tcp/127.0.0.1:0``, a free port).
    ``factories``: {'farfield'|'nearfield': 'module:function'} solver factories (tests: fakes).
    ``child_env``: extra environment per service name (tests).  ``checkpoint_every``: every that many
    steps every service saves its state into ``out_dir/checkpoint-<step>``; ``resume``: such a folder
    of an interrupted run of this scene into this ``out_dir`` (results.h5 is continued from it).
    ``label``: the progress lines' prefix."""
    from wavecouple.services.broker.lockstep import needed_services

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    factories = factories or {}
    child_env = child_env or {}
    run_id = new_run_id()
    if checkpoint_every:
        from wavecouple.services.broker.lockstep import number_of_steps
        checkpoint_at = dict(checkpoint_at or {})
        checkpoint_at.update({n: out_dir / f"checkpoint-{n}"
                              for n in range(checkpoint_every, number_of_steps(scene), checkpoint_every)})
    session, eps = open_router(listen or "tcp/127.0.0.1:0")
    link = Link(session)
    kids = Children(out_dir / "logs")
    old = _on_sigterm_interrupt()
    ok, reason = False, "not started"
    try:
        # the broker's subscriptions exist before any child starts (BrokerLink is built in broker_main,
        # but registration repeats until configured, so a child that is early loses nothing)
        for name in needed_services(scene):
            role, _, zone = name.partition("/")
            kids.start(name, service_argv(role, zone or None, eps[0], run_id, factories.get(role)),
                       env=child_env.get(name))
        ok, reason = broker_main(link, scene, run_id, out_dir, progress=progress, poll=kids.check,
                                 checkpoint_at=checkpoint_at, resume=resume, label=label)
    except KeyboardInterrupt:
        reason = "interrupted (Ctrl-C)"
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
        kids.stop(grace_s=5.0 if ok else 1.0)
        link.close()
    if not ok:
        _LOG.error(f"wavecouple run failed: {reason} (service logs in {out_dir / 'logs'})")
        return 1
    _LOG.info(f"wavecouple run: {reason}; results in {out_dir / 'results.h5'}")
    if report:
        _write_report(out_dir)
    return 0


def serve_broker(scene, *, connect: list[str] | None = None, listen: list[str] | None = None,
                 zenoh_config: str | None = None, run_id: str | None = None, out_dir: Path | str = "out",
                 progress: bool = True, report: bool = True) -> int:
    """``wavecouple serve broker``: the broker alone (the services are started elsewhere).

    ``scene``: a Scene or a path to a scene TOML/JSON.  Opens a router listening on ``listen``
    (default ``tcp/0.0.0.0:7447``) and, if given, connected to ``connect``; waits for the services
    (scene.coupling.timeout_s), runs, writes ``out_dir/results.h5`` and the report.
    """
    if scene is None:
        _LOG.error("serve broker: a scene is required (a Scene or the path of a scene TOML/JSON)")
        return 2
    if isinstance(scene, (str, Path)):
        scene = load_any_scene(scene)
    session, listen = open_serving_router(listen=listen, connect=connect, config_file=zenoh_config)
    link = Link(session)
    rid = run_id or new_run_id()
    _LOG.info(f"run {rid}: listening on {listen or 'the endpoints of ' + str(zenoh_config)}; waiting for the services")
    try:
        ok, reason = broker_main(link, scene, rid, Path(out_dir), progress=progress)
    finally:
        link.close()
    (_LOG.info if ok else _LOG.error)(f"wavecouple serve broker: {reason}")
    if ok and report:
        _write_report(Path(out_dir))
    return 0 if ok else 1


def load_any_scene(path, overrides=None):
    """A scene from TOML (the user format) or JSON (``scene.model_dump(mode='json')``, as tests write it)."""
    import json

    from wavecouple.schemas.scene import apply_overrides, load_scene, parse_set, validate_scene

    if str(path).endswith(".json"):
        data = apply_overrides(json.loads(Path(path).read_text()), parse_set(overrides))
        return validate_scene(data, str(path))[0]
    return load_scene(path, overrides)[0]


def main(argv: list[str] | None = None) -> int:
    """``python -m wavecouple.services.broker.run SCENE [--out DIR] [--fake] [--listen EP]`` (tests and debugging;
    the user-facing command is ``wavecouple run``)."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m wavecouple.services.broker.run")
    p.add_argument("scene")
    p.add_argument("--out", default="out")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--fake", action="store_true", help="fake solvers (wavecouple.services.broker.fakes)")
    p.add_argument("--listen", default=None)
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--serve", action="store_true", help="broker only (like `wavecouple serve broker`)")
    p.add_argument("--no-report", action="store_true")
    p.add_argument("--checkpoint-at", type=int, action="append", default=[],
                   help="after this many steps, checkpoint every service into OUT/checkpoint-<n>")
    p.add_argument("--resume", default=None, help="continue an interrupted run from OUT/checkpoint-<n>")
    a = p.parse_args(argv)
    logs.setup()
    scene = load_any_scene(a.scene, a.set)
    fac = {"farfield": "wavecouple.services.broker.fakes:farfield", "nearfield": "wavecouple.services.broker.fakes:nearfield"} if a.fake else None
    if a.serve:  # the broker alone, as `wavecouple serve broker`: services are started by someone else
        return serve_broker(scene, listen=[a.listen] if a.listen else None, out_dir=a.out,
                            progress=not a.no_progress, report=not a.no_report)
    cps = {n: Path(a.out) / f"checkpoint-{n}" for n in a.checkpoint_at}
    return run_scene(scene, Path(a.out), progress=not a.no_progress, listen=a.listen, report=not a.no_report,
                     factories=fac, checkpoint_at=cps or None, resume=Path(a.resume) if a.resume else None)


if __name__ == "__main__":
    raise SystemExit(main())
