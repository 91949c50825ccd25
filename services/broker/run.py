"""Entry points for the CLI (the lead wires them into ``services/cli.py``):

* :func:`run_scene` — ``wavecouple run SCENE``: the embedded default.  Opens the Zenoh router on
  127.0.0.1 inside the broker, starts the far field and one near field per zone as child
  processes, drives the run with a progress bar, writes ``results.h5`` and then the report,
  and stops every child it started on success, failure, Ctrl-C (exit 130) or SIGTERM (exit 143).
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
from wavecouple.services import checkpoints
from wavecouple.services.broker.lockstep import form_run, initial_state, run_lockstep
from wavecouple.services.logs import Progress   # the bar of `wavecouple run`, `validate` and `case`
from wavecouple.services.protocol import BrokerLink, RunFailed
from wavecouple.services.broker.results import open_writer
from wavecouple.services.access import RunAccess
from wavecouple.services.transport import Link, open_router, open_serving_router

_LOG = logging.getLogger("wavecouple.broker")


def new_run_id() -> str:
    return "r" + uuid.uuid4().hex[:10]


# --------------------------------------------------------------------------- stopping on a signal


class Stopped(KeyboardInterrupt):
    """The run stopped by a signal: SIGINT (Ctrl-C) or SIGTERM (a batch scheduler, ``kill``).  ``reason``
    goes into results.h5's status; ``exit_code`` is 128 + the signal's number, as shells report it."""

    WORDS = {signal.SIGINT: "interrupted (Ctrl-C)", signal.SIGTERM: "terminated (SIGTERM)"}

    def __init__(self, signum: int = signal.SIGINT):
        self.signum = int(signum)
        super().__init__(self.WORDS.get(self.signum, f"stopped by signal {self.signum}"))

    @property
    def reason(self) -> str:
        return str(self.args[0])

    @property
    def exit_code(self) -> int:
        return 128 + self.signum

    @classmethod
    def of(cls, e: KeyboardInterrupt) -> "Stopped":
        """A plain KeyboardInterrupt (no handler of ours installed) is Ctrl-C."""
        return e if isinstance(e, Stopped) else cls(signal.SIGINT)


class StopSignals:
    """While entered (main thread only), SIGINT and SIGTERM raise :class:`Stopped`, once: a later signal,
    or one during :meth:`hold` (the clean-up: Shutdown, results.h5's status, stopping the children), is
    remembered in ``signum`` and logged, not raised, so that the clean-up runs to its end.  A signal
    ignored when the run starts (a job started with ``&``) stays ignored, as Python itself does."""

    def __init__(self):
        self.signum: int | None = None
        self.held = False
        self._old: dict = {}

    def __enter__(self) -> "StopSignals":
        for s in (signal.SIGINT, signal.SIGTERM):
            try:
                if signal.getsignal(s) is not signal.SIG_IGN:
                    self._old[s] = signal.signal(s, self._handler)
            except ValueError:  # not the main thread: the caller's handlers stay
                break
        return self

    def __exit__(self, *exc) -> bool:
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()
        return False

    def hold(self) -> None:
        self.held = True

    def _handler(self, signum, frame) -> None:
        first = self.signum is None
        if first:
            self.signum = signum
        if first and not self.held:
            raise Stopped(signum)
        _LOG.warning(f"{signal.Signals(signum).name}: already stopping; closing the services and results.h5 first")


def resume_checkpoint(scene, resume, out_dir: Path) -> checkpoints.Resume:
    """The verified checkpoint to resume ``scene`` from: ``resume`` a checkpoint folder, or ``latest``
    (the newest complete one under ``out_dir``).  Reads only; raises CheckpointError with the reason."""
    out_dir = Path(out_dir)
    results = out_dir / "results.h5"
    if str(resume) == "latest":
        cp = checkpoints.latest(out_dir, scene, results=results)
    else:
        cp = checkpoints.verify(Path(resume), scene, results=results)
    _LOG.info(f"checkpoint {cp.folder} verified: step {cp.step} (t = {cp.t:g} s), {len(cp.files)} service file(s)")
    return cp


# --------------------------------------------------------------------------- the broker proper


def broker_main(link: Link, scene, run_id: str, out_dir: Path, *, progress: bool = True,
                poll: Callable[[], None] | None = None, checkpoint_at=None,
                quiet: bool = False, resume=None, label: str = "",
                signals: StopSignals | None = None,
                process_alive: Callable[[str], bool | None] | None = None,
                retry_as: str | None = None) -> tuple[bool, str]:
    """Form the run, drive it, write ``out_dir/results.h5``.  Returns (ok, reason); a signal
    (:class:`Stopped`) is recorded as the status, then raised again.
    ``checkpoint_at``: {step: folder} or a :class:`~wavecouple.services.checkpoints.Schedule`.
    ``resume``: a verified :class:`~wavecouple.services.checkpoints.Resume` (or a checkpoint folder, verified
    here) of an interrupted run of this scene in ``out_dir``: every service restores its state from it,
    results.h5 is continued from that step.  ``label``: the progress lines' prefix (the validation
    campaign's run).  ``signals``: held during the clean-up, so that a second signal cannot cut it short.
    ``retry_as``: the run id of the next try, named in the Shutdown of a failed run (not of a stopped one)
    so that the services still running join it."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    bl = BrokerLink(link, run_id, poll=poll, quiet=quiet, process_alive=process_alive)
    results = None
    bar = Progress(progress, label=label)
    status, ok = "failed: unknown", False
    stopped = None
    try:
        if resume is not None and not isinstance(resume, checkpoints.Resume):
            try:
                resume = resume_checkpoint(scene, resume, out_dir)
            except checkpoints.CheckpointError as e:
                raise RunFailed(f"cannot resume: {e}") from None
        plan = form_run(bl, scene, run_id, checkpoints=None if resume is None else resume.files,
                        checkpoint_sha256=None if resume is None else resume.sha256)
        zones = {z.name: dict(x=z.x_req, nbodies=z.nbodies, nlayers=(len(z.layer_z["left"]), len(z.layer_z["right"])))
                 for z in plan.zones.values()}
        try:
            results = open_writer(out_dir / "results.h5", scene_json=plan.scene_json, version=__version__,
                                   run_id=run_id, mode=plan.mode, gauges_x=plan.gauges, zones=zones,
                                   resume_step=None if resume is None else resume.step,
                                   attrs=dict(farfield_path=plan.farfield_path,
                                              farfield_path_reason=plan.farfield_path_reason))
        except (OSError, ValueError) as e:
            raise RunFailed(str(e)) from None
        if resume is not None:
            state = resume.state
            state.run_id = run_id
            _LOG.info(f"resumed from {resume.folder} at step {state.step} (t = {state.t:g} s)")
        else:
            state = initial_state(plan)
        import wavecouple.services.coupling.interface  # noqa: F401 - its scipy import is not the first step's wall time
        bar.start()
        run_lockstep(bl, plan, state, results, progress=bar, checkpoint_at=checkpoint_at)
        status, ok = "complete", True
        reason = f"complete: {state.step} steps, {state.t:g} s simulated"
    except RunFailed as e:
        status, reason = f"failed: {e}", str(e)
    except KeyboardInterrupt as e:
        stopped = Stopped.of(e)
        status, reason = f"failed: {stopped.reason}", stopped.reason
    except Exception as e:  # noqa: BLE001 - a broker bug still ends the run cleanly, with its reason
        reason = f"broker error: {type(e).__name__}: {e}"
        _LOG.exception(reason)
        status = f"failed: {reason}"
    finally:
        if signals is not None:
            signals.hold()
        bar.close()
        try:
            bl.broadcast(Shutdown(run_id=run_id, step=-1, t=0.0, sender="broker", reason=status,
                                  ok=status == "complete",
                                  retry=retry_as if status != "complete" and stopped is None else None))
        except Exception:  # noqa: BLE001 - the session may be gone already
            pass
        if results is not None:
            results.finish(status, time.perf_counter() - t0,
                           extra={"refused": json.dumps(dict(bl.refused)),
                                  "services": json.dumps({s: dict(host=r.host, pid=r.pid, version=r.version)
                                                          for s, r in bl.members.items()})})
    if sum(bl.refused.values()):
        _LOG.warning(f"refused messages: {dict(bl.refused)}")
    if stopped is not None:
        raise stopped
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

    def alive(self, name: str) -> bool | None:
        """Whether the child ``name`` still runs (None: not started here)."""
        p = self.procs.get(name)
        return None if p is None else p.poll() is None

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


def service_argv(role: str, zone: str | None, endpoint: str, run_id: str, factory: str | None = None, *,
                 zenoh_config: Path | None = None) -> list[str]:
    argv = [f"wavecouple.services.{role}.service", "--connect", endpoint, "--run-id", run_id, "--wait", "120"]
    if zenoh_config is not None:  # a path: the password stays in the file, off the command line
        argv += ["--zenoh-config", str(zenoh_config)]
    if zone is not None:
        argv += ["--zone", zone]
    if factory:
        argv += ["--factory", factory]
    return argv


# --------------------------------------------------------------------------- CLI entry points


def checkpoint_schedule(scene, out_dir: Path, *, every: int | None = None, at: dict | None = None,
                        keep: int | None = checkpoints.KEEP_DEFAULT) -> checkpoints.Schedule:
    """The run's checkpoint steps, decided step by step (nothing is listed per future step)."""
    from wavecouple.services.broker.lockstep import number_of_steps

    return checkpoints.Schedule(out_dir, every=every, at=at, nsteps=number_of_steps(scene), keep=keep)


def run_scene(scene, out_dir: Path, *, progress: bool = True, listen: str | None = None, report: bool = True,
              factories: dict[str, str] | None = None, checkpoint_at: dict | None = None,
              child_env: dict[str, dict] | None = None, resume: Path | str | None = None,
              checkpoint_every: int | None = None, keep_checkpoints: int | None = checkpoints.KEEP_DEFAULT,
              label: str = "", restarts: int = 0) -> int:
    """``wavecouple run``: the whole coupled run on this machine.  Returns 0 on success, 1 on failure
    (the reason is printed), 2 when the checkpoint to resume from is refused (nothing is touched then),
    130 on SIGINT (Ctrl-C) and 143 on SIGTERM (every child is stopped either way).
    ``listen``: router endpoint (default ``tcp/127.0.0.1:0``, a free port).
    ``factories``: {'farfield'|'nearfield': 'module:function'} solver factories (tests: fakes).
    ``child_env``: extra environment per service name (tests).  ``checkpoint_every``: every that many
    steps every service saves its state into ``out_dir/checkpoint-<step>`` (and at the steps of
    ``checkpoint_at``, {step: folder}); ``keep_checkpoints``: after each, only the newest that many
    complete checkpoints stay (None: all).  ``resume``: such a folder of an interrupted run of this
    scene into this ``out_dir``, or ``"latest"`` for its newest complete one; it is verified
    (checkpoints.verify) before anything starts, and results.h5 is continued from it.
    ``label``: the progress lines' prefix.  ``restarts``: when the run fails (a service died, hung past its
    deadline, or failed), stop everything and start again from the newest complete checkpoint (from the
    start without one), up to that many times; each fault is in results.h5's ``resumed`` attribute and
    the report, and the result equals an uninterrupted run's bit for bit."""
    out_dir = Path(out_dir)
    if resume is not None and (resume := _verified_resume(scene, resume, out_dir, "wavecouple run")) is None:
        return 2  # verified before anything is started or written
    for attempt in range(restarts + 1):
        rc = _run_once(scene, out_dir, progress=progress, listen=listen, report=report, factories=factories,
                       checkpoint_at=checkpoint_at, child_env=child_env, resume=resume,
                       checkpoint_every=checkpoint_every, keep_checkpoints=keep_checkpoints, label=label)
        if rc != 1 or attempt == restarts:  # done, refused, or stopped by a signal: not a fault to recover
            return rc
        resume = restart_point(scene, out_dir)
        _LOG.warning(f"restart {attempt + 1} of {restarts}: from "
                     f"{resume.folder if resume else 'the start (no checkpoint yet)'}")
    return rc


def _verified_resume(scene, resume, out_dir: Path, who: str):
    """A user's ``resume`` (a folder or "latest") through :func:`resume_checkpoint`; None, with the reason
    logged under ``who``, when it is refused."""
    try:
        return resume_checkpoint(scene, resume, out_dir)
    except checkpoints.CheckpointError as e:
        _LOG.error(f"{who}: cannot resume: {e}")
        return None


def restart_point(scene, out_dir: Path) -> checkpoints.Resume | None:
    """Where a failed try starts again: the newest complete checkpoint under ``out_dir`` (verified as
    ``--resume latest``), or None (from the start) when there is none."""
    try:
        return resume_checkpoint(scene, "latest", out_dir)
    except checkpoints.CheckpointError:
        return None


def _run_once(scene, out_dir: Path, *, progress: bool, listen: str | None, report: bool,
              factories: dict[str, str] | None, checkpoint_at: dict | None, child_env: dict[str, dict] | None,
              resume: checkpoints.Resume | None, checkpoint_every: int | None, keep_checkpoints: int | None,
              label: str) -> int:
    """One try of :func:`run_scene` (the same arguments but ``restarts``; ``resume`` verified)."""
    from wavecouple.services.broker.lockstep import needed_services

    factories = factories or {}
    child_env = child_env or {}
    schedule = checkpoint_schedule(scene, out_dir, every=checkpoint_every, at=checkpoint_at, keep=keep_checkpoints)
    out_dir.mkdir(parents=True, exist_ok=True)
    run_id = new_run_id()
    # the run's own credentials and access control: only the services started here can connect, each
    # saying only its own messages (wavecouple.services.access)
    access = RunAccess(run_id, needed_services(scene))
    try:
        session, eps = open_router(listen or "tcp/127.0.0.1:0", extra=access.router_config())
    except BaseException:
        access.close()
        raise
    link = Link(session)
    kids = Children(out_dir / "logs")
    ok, reason, stopped = False, "not started", None
    with StopSignals() as signals:
        try:
            # the broker's subscriptions exist before any child starts (BrokerLink is built in broker_main,
            # but registration repeats until configured, so a child that is early loses nothing)
            for name in needed_services(scene):
                role, _, zone = name.partition("/")
                kids.start(name, service_argv(role, zone or None, eps[0], run_id, factories.get(role),
                                              zenoh_config=access.client_config(name)),
                           env=child_env.get(name))
            ok, reason = broker_main(link, scene, run_id, out_dir, progress=progress, poll=kids.check,
                                     checkpoint_at=schedule or None, resume=resume, label=label, signals=signals,
                                     process_alive=kids.alive)
        except KeyboardInterrupt as e:
            stopped = Stopped.of(e)
            ok, reason = False, stopped.reason
        finally:
            signals.hold()  # from here a signal is remembered, not raised: every child is stopped
            kids.stop(grace_s=5.0 if ok else 1.0)
            link.close()
            access.close()
    if stopped is None and signals.signum is not None:  # it came during the clean-up of a finished run
        stopped = Stopped(signals.signum)
    if stopped is not None:
        _LOG.error(f"wavecouple run {reason}: the services are stopped; results so far in {out_dir / 'results.h5'}"
                   f" (service logs in {out_dir / 'logs'})")
        return stopped.exit_code
    if not ok:
        _LOG.error(f"wavecouple run failed: {reason} (service logs in {out_dir / 'logs'})")
        return 1
    _LOG.info(f"wavecouple run: {reason}; results in {out_dir / 'results.h5'}")
    if report:
        _write_report(out_dir)
    return 0


def serve_broker(scene, *, connect: list[str] | None = None, listen: list[str] | None = None,
                 zenoh_config: str | None = None, run_id: str | None = None, out_dir: Path | str = "out",
                 progress: bool = True, report: bool = True, insecure: bool = False,
                 checkpoint_every: int | None = None, keep_checkpoints: int | None = checkpoints.KEEP_DEFAULT,
                 restarts: int = 0, resume: Path | str | None = None) -> int:
    """``wavecouple serve broker``: the broker alone (the services are started elsewhere).

    ``scene``: a Scene or a path to a scene TOML/JSON.  Opens a router listening on ``listen``
    (default ``tcp/127.0.0.1:7447``; an address other hosts reach needs TLS or user/password in
    ``zenoh_config``, or ``insecure``) and, if given, connected to ``connect``; waits for the services
    (scene.coupling.timeout_s), runs, writes ``out_dir/results.h5`` and the report.  ``checkpoint_every``,
    ``keep_checkpoints``, ``resume``: as :func:`run_scene` (each service writes its file on its own host;
    the manifest holds its checksum).  ``restarts``: when the run fails, up to that many times, resume
    from the newest complete checkpoint as a new run: its id is in the failed run's Shutdown, which the
    surviving services follow; a service that died registers again when its host starts it again
    (a restart policy: deploy/), within scene.coupling.timeout_s.  Returns 0, 1 (failed), 2 (refused
    input or checkpoint).
    """
    if scene is None:
        _LOG.error("serve broker: a scene is required (a Scene or the path of a scene TOML/JSON)")
        return 2
    if isinstance(scene, (str, Path)):
        scene = load_any_scene(scene)
    out_dir = Path(out_dir)
    if resume is not None and (resume := _verified_resume(scene, resume, out_dir, "serve broker")) is None:
        return 2  # verified before anything is opened or written
    try:
        session, listen = open_serving_router(listen=listen, connect=connect, config_file=zenoh_config,
                                              insecure=insecure)
    except ValueError as e:
        _LOG.error(f"serve broker: {e}")
        return 2
    link = Link(session)
    rid = run_id or new_run_id()
    ok, reason = False, "not started"
    with StopSignals() as signals:   # a signal is recorded in results.h5, then raised (cli: exit 128 + signal)
        try:
            for attempt in range(restarts + 1):
                _LOG.info(f"run {rid}: listening on {listen or 'the endpoints of ' + str(zenoh_config)}; "
                          "waiting for the services")
                retry_as = new_run_id() if attempt < restarts else None
                schedule = checkpoint_schedule(scene, out_dir, every=checkpoint_every, keep=keep_checkpoints)
                ok, reason = broker_main(link, scene, rid, out_dir, progress=progress, signals=signals,
                                         checkpoint_at=schedule or None, resume=resume, retry_as=retry_as)
                if ok or retry_as is None:
                    break
                resume = restart_point(scene, out_dir)
                _LOG.warning(f"restart {attempt + 1} of {restarts} after: {reason}; run {retry_as} from "
                             f"{resume.folder if resume else 'the start (no checkpoint yet)'}")
                rid = retry_as
        finally:
            link.close()
    (_LOG.info if ok else _LOG.error)(f"wavecouple serve broker: {reason}")
    if ok and report:
        _write_report(out_dir)
    return 0 if ok else 1


def load_any_scene(path, overrides=None):
    """A scene from TOML (the user format) or JSON (``scene.model_dump(mode='json')``, as tests write it)."""
    from wavecouple.schemas.scene import load_scene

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
    p.add_argument("--checkpoint-every", type=int, default=None, metavar="N",
                   help="every N steps, checkpoint every service into OUT/checkpoint-<step>")
    p.add_argument("--keep-checkpoints", type=checkpoints.keep_option, default=checkpoints.KEEP_DEFAULT,
                   metavar="K", help=f"keep the newest K complete checkpoints, or 'all' (default {checkpoints.KEEP_DEFAULT})")
    p.add_argument("--resume", default=None, metavar="DIR|latest",
                   help="continue an interrupted run from OUT/checkpoint-<n>, or from its newest complete one")
    a = p.parse_args(argv)
    logs.setup()
    scene = load_any_scene(a.scene, a.set)
    fac = {"farfield": "wavecouple.services.broker.fakes:farfield", "nearfield": "wavecouple.services.broker.fakes:nearfield"} if a.fake else None
    if a.serve:  # the broker alone, as `wavecouple serve broker`: services are started by someone else
        return serve_broker(scene, listen=[a.listen] if a.listen else None, out_dir=a.out,
                            progress=not a.no_progress, report=not a.no_report)
    cps = {n: Path(a.out) / f"checkpoint-{n}" for n in a.checkpoint_at}
    if a.checkpoint_every is not None and a.checkpoint_every < 1:
        _LOG.error(f"--checkpoint-every = {a.checkpoint_every}: give a number of coupling steps >= 1")
        return 2
    return run_scene(scene, Path(a.out), progress=not a.no_progress, listen=a.listen, report=not a.no_report,
                     factories=fac, checkpoint_at=cps or None, resume=a.resume, checkpoint_every=a.checkpoint_every,
                     keep_checkpoints=a.keep_checkpoints)


if __name__ == "__main__":
    raise SystemExit(main())
