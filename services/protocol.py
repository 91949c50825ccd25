"""Both sides of the conversation, on top of :mod:`wavecouple.services.transport`.

* :class:`BrokerLink` — the broker's side: send to a service's channel, broadcast, and
  :meth:`BrokerLink.wait_for`, the one blocking wait of the broker.  Every wait has a timeout
  whose message names who is late and what was awaited; a message for another run, for a
  step other than the awaited one, a duplicate, a spoofed sender or a malformed body is
  refused and counted (``BrokerLink.refused``), never returned; a member whose liveliness
  token vanishes, or who sends an Error, fails the wait at once (:class:`RunFailed`).
* :class:`ServiceLink` — a service's side: find the run (Announce), subscribe, declare its
  liveliness token, register repeatedly until Configure (or a refusing Error), then receive
  the broker's messages in order and notice at once when the broker is gone.
"""
from __future__ import annotations

import logging
import os
import queue
import secrets
import socket
import time
import uuid
from collections import Counter
from typing import Callable, Iterable

from wavecouple.schemas import keys
from wavecouple.schemas.codec import ContractError, decode_message
from wavecouple.schemas.messages import (Announce, Configure, Error, Message, Register, Shutdown, sender_name)
from wavecouple.services import __version__
from wavecouple.services.transport import Inbound, Link, open_session

# s an exiting child may take, once its liveliness token vanished, to end before the broker calls it hung
EXIT_SETTLE_S = 1.0


class RunFailed(RuntimeError):
    """The run cannot go on; ``str()`` is the reason written to results.h5 and printed."""


class Refused(Exception):
    """A service was refused by the broker (other version, other scene, not needed, duplicate)."""


def log(msg: str) -> None:
    """An INFO record of the broker (logger ``wavecouple.broker``; the format: :mod:`wavecouple.services.logs`)."""
    logging.getLogger("wavecouple.broker").info(msg)


# =========================================================================== broker side


class BrokerLink:
    """The broker's end of the protocol for one run."""

    def __init__(self, link: Link, run_id: str, *, poll: Callable[[], None] | None = None, quiet: bool = False,
                 process_alive: Callable[[str], bool | None] | None = None):
        self.link = link
        self.run = run_id
        self.inbox = link.inbox
        self.refused: Counter[str] = Counter()
        self._dropped_seen: Counter[str] = Counter()
        self.members: dict[str, Register] = {}   # sender -> accepted registration
        self.alive: set[str] = set()
        self.poll = poll                         # called at least every 0.2 s while waiting
        self.process_alive = process_alive       # sender → its process still runs (None: not known here)
        self.quiet = quiet
        self.on_register: Callable[[Register], None] | None = None
        link.subscribe(f"{keys.PREFIX}/{run_id}/farfield/**")
        link.subscribe(f"{keys.PREFIX}/{run_id}/nearfield/**")
        link.watch_alive(keys.alive_all(run_id))
        link.declare_alive(keys.alive(run_id, "broker"))

    # ---- sending
    def send(self, role: str, zone: str | None, msg: Message) -> None:
        self.link.publish(keys.key(self.run, role, zone, keys.KEY_KIND[msg.kind]), msg)

    def broadcast(self, msg: Message) -> None:
        self.link.publish(keys.broadcast(self.run, keys.KEY_KIND[msg.kind]), msg)

    def refuse(self, reason: str, detail: str) -> None:
        self.refused[reason] += 1
        if not self.quiet and self.refused[reason] <= 5:
            log(f"refused ({reason}): {detail}")

    def _count_dropped(self) -> None:
        """What the transport dropped unread since the last call, counted as refused (said once a batch)."""
        for reason, n in self.link.dropped.items():
            new = n - self._dropped_seen[reason]
            if new > 0:
                self.refused[reason] += new
                self._dropped_seen[reason] = n
                if not self.quiet:
                    log(f"refused ({reason}): {new} message(s) dropped unread by the transport (limits: "
                        f"{self.link.max_bytes:,} bytes, {self.link.max_queued:,} waiting)")

    # ---- receiving
    def next_event(self, deadline: float):
        """Next (kind, sender, message|None) before ``deadline`` (monotonic), or None at the deadline.

        Liveliness events come as ('alive'|'dead', sender, None); messages as ('msg', sender, msg).
        Malformed, other-run and spoofed messages are refused here and never returned; what the transport
        dropped unread (oversized, a full inbox) is counted with them (``refused``).
        """
        while True:
            if self.poll is not None:
                self.poll()
            self._count_dropped()
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            try:
                item: Inbound = self.inbox.get(timeout=min(left, 0.2))
            except queue.Empty:
                continue
            try:
                k = keys.parse(item.key)
            except ValueError:
                self.refuse("malformed", f"message on unexpected key {item.key}")
                continue
            sender = keys.sender_of(k["role"], k["zone"])
            if item.kind in ("alive", "dead"):
                (self.alive.add if item.kind == "alive" else self.alive.discard)(sender)
                return item.kind, sender, None
            if k["kind"] not in keys.SERVICE_KINDS:
                continue  # another broker's traffic on a service channel: not for us
            try:
                msg = decode_message(item.payload)
            except ContractError as e:
                self.refuse("malformed", f"from {sender} on {item.key}: {e}")
                continue
            if msg.run_id != self.run:
                self.refuse("other-run", f"{msg.kind} from {sender} for run {msg.run_id!r}, this run is {self.run!r}")
                continue
            if msg.sender != sender:
                self.refuse("spoofed", f"{msg.kind} claims sender {msg.sender!r} on the channel of {sender}")
                continue
            reg = self.members.get(sender)
            if reg is not None and msg.kind != "register" and msg.instance_key != reg.instance_key:
                self.refuse("impostor", f"{msg.kind} from {sender} without the key of its registered process "
                                        f"(pid {reg.pid} on {reg.host})")
                continue
            return "msg", sender, msg

    def wait_for(self, cls: type | tuple[type, ...], senders: Iterable[str], step: int, what: str,
                 timeout: float, check: Callable[[str, Message], None] | None = None) -> dict[str, Message]:
        """Block until every sender in ``senders`` has sent one ``cls`` message for ``step``.

        ``check(sender, msg)`` raises ContractError for a message whose content does not fit what was
        asked (shapes, zone): it is refused and counted before it is accepted, and the wait goes on.
        Returns {sender: message}.  Raises :class:`RunFailed` on timeout (naming the late senders
        and ``what``), on a member's death, or on a member's Error message.
        """
        want = set(senders)
        got: dict[str, Message] = {}
        deadline = time.monotonic() + timeout
        while len(got) < len(want):
            ev = self.next_event(deadline)
            if ev is None:
                late = sorted(want - set(got))
                raise RunFailed(f"timeout after {timeout:g} s waiting for {what} (step {step}) from "
                                f"{', '.join(late)}" + (f"; already received from {', '.join(sorted(got))}" if got else ""))
            kind, sender, msg = ev
            if kind == "dead":
                if sender in self.members or sender in want:
                    alive = self.process_alive(sender) if self.process_alive is not None else None
                    settle = time.monotonic() + EXIT_SETTLE_S
                    while alive and time.monotonic() < settle:  # an exiting process drops its token just before it ends
                        time.sleep(0.02)
                        alive = self.process_alive(sender)
                    how = ("hung: its process runs but stopped answering (its liveliness lease lapsed)" if alive
                           else "died (its liveliness token vanished)")
                    raise RunFailed(f"{sender} {how} while the broker waited for {what} (step {step})")
                continue
            if kind == "alive":
                continue
            if isinstance(msg, Error):
                if msg.fatal and (sender in self.members or sender in want):
                    raise RunFailed(f"{sender} failed: {msg.message}")
                self.refuse("error", f"non-fatal error from {sender}: {msg.message}")
                continue
            if isinstance(msg, Register):
                if sender in self.members and self.members[sender].instance == msg.instance:
                    if self.on_register is not None:
                        self.on_register(msg)  # a repeat: (re)send its Configure, idempotent
                    continue
                self.refuse("unexpected", f"Register from {sender} (pid {msg.pid}) after the run formed")
                self.send_error(msg, f"run {self.run} already has its {sender}; refused")
                continue
            if sender not in want:
                self.refuse("unexpected", f"{msg.kind} from {sender}, not awaited now ({what}, step {step})")
                continue
            if not isinstance(msg, cls):
                self.refuse("unexpected", f"{msg.kind} from {sender} while waiting for {what} (step {step})")
                continue
            if msg.step != step:
                self.refuse("wrong-step", f"{msg.kind} from {sender} for step {msg.step}, awaited step {step}")
                continue
            if sender in got:
                self.refuse("duplicate", f"second {msg.kind} from {sender} for step {step}")
                continue
            if check is not None:
                try:
                    check(sender, msg)
                except ContractError as e:
                    self.refuse("malformed", f"{msg.kind} from {sender} for step {step}: {e}")
                    continue
            got[sender] = msg
        self._count_dropped()
        return got

    def send_error(self, reg: Register, text: str) -> None:
        self.send(reg.role, reg.zone, Error(run_id=self.run, step=-1, t=0.0, sender="broker",
                                            message=text, target=reg.instance))


# =========================================================================== service side


class ServiceLink:
    """A service's end: ``start()`` returns the Configure addressed to it; ``recv()`` the next message."""

    INCOMING = ("configure", "step", "drive", "feedback", "checkpoint", "shutdown", "error")

    def __init__(self, role: str, zone: str | None, *, connect: list[str], listen: list[str] | None = None,
                 zenoh_config: str | None = None, run_id: str | None = None, version: str = __version__,
                 capabilities: Iterable[str] = ("checkpoint",), scene_hash: str | None = None,
                 wait_s: float = 600.0):
        self.role, self.zone = role, zone
        self.sender = sender_name(role, zone)
        self.version = version
        self.capabilities = list(capabilities)
        self.scene_hash = scene_hash
        self.instance = uuid.uuid4().hex[:12]
        self.instance_key = secrets.token_hex(16)   # sent only to the broker: binds this process's messages
        self.wait_s = wait_s
        self.run: str | None = run_id
        self.link = Link(open_session("client", connect=connect, listen=listen, config_file=zenoh_config,
                                      retries=50))
        self.ignored = 0
        self.retry: str | None = None   # the run id of the broker's next try, from its Shutdown

    def log(self, msg: str, level: int = logging.INFO) -> None:
        """A record of this service (INFO unless ``level``): logger ``wavecouple.farfield`` or
        ``wavecouple.nearfield.<zone>``."""
        logging.getLogger("wavecouple." + self.sender.replace("/", ".")).log(level, msg)

    # ---- joining
    def _find_run(self) -> str:
        q: queue.SimpleQueue[Inbound] = queue.SimpleQueue()
        sub = self.link.subscribe(keys.announce_any(), q)
        deadline = time.monotonic() + self.wait_s
        try:
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise RunFailed(f"no broker announced a run within {self.wait_s:g} s")
                try:
                    item = q.get(timeout=left)
                except queue.Empty:
                    continue
                try:
                    msg = decode_message(item.payload, expect=Announce)
                except ContractError as e:
                    self.log(f"ignored a malformed announce: {e}")
                    continue
                if self.sender in msg.needs:
                    self.log(f"joining run {msg.run_id}")
                    return msg.run_id
        finally:
            sub.undeclare()
            self.link._subs.remove(sub)

    def start(self) -> Configure:
        """Join the run, register until configured; raises :class:`Refused` or :class:`RunFailed`."""
        if self.run is None:
            self.run = self._find_run()
        run = self.run
        chan = keys.channel(run, self.role, self.zone)
        for kind in self.INCOMING:
            self.link.subscribe(f"{chan}/{kind}")
        self.link.subscribe(keys.broadcast(run, "shutdown"))
        self.link.subscribe(keys.broadcast(run, "checkpoint"))
        self.link.watch_alive(keys.alive(run, "broker"))
        self.link.declare_alive(keys.alive(run, self.role, self.zone))  # after subscribing: alive = listening
        reg = Register(run_id=run, step=-1, t=0.0, sender=self.sender, role=self.role, zone=self.zone,
                       version=self.version, capabilities=self.capabilities, pid=os.getpid(),
                       host=socket.gethostname(), instance=self.instance, instance_key=self.instance_key,
                       scene_hash=self.scene_hash)
        key = keys.key(run, self.role, self.zone, "register")
        deadline = time.monotonic() + self.wait_s
        next_send = 0.0
        while True:
            now = time.monotonic()
            if now > deadline:
                raise RunFailed(f"not configured by the broker of run {run} within {self.wait_s:g} s")
            if now >= next_send:
                self.link.publish(key, reg)
                next_send = now + 0.25
            msg = self.recv(timeout=max(0.01, next_send - time.monotonic()), _registering=True)
            if isinstance(msg, Configure):
                return msg

    # ---- receiving
    def recv(self, timeout: float, _registering: bool = False) -> Message | None:
        """Next message for this service, or None after ``timeout``.  Raises RunFailed when the broker is
        gone, :class:`Refused` on an Error addressed to this instance; returns Shutdown messages."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            try:
                item = self.link.inbox.get(timeout=left)
            except queue.Empty:
                return None
            if item.kind == "dead":
                # The liveliness drop and the broker's last data message travel on different keys, so
                # their order is not guaranteed: a Shutdown already in flight still counts.
                last = self._pending_shutdown(grace_s=1.0)
                if last is not None:
                    return last
                raise RunFailed("the broker is gone (its liveliness token vanished)")
            if item.kind == "alive":
                continue
            try:
                msg = decode_message(item.payload)
            except ContractError as e:
                self.ignored += 1
                self.log(f"refused a malformed message on {item.key}: {e}")
                continue
            if msg.run_id != self.run or msg.sender != "broker":
                self.ignored += 1
                continue
            if isinstance(msg, Error):
                if msg.target not in (None, self.instance):
                    continue  # addressed to another process of the same role/zone
                raise Refused(msg.message)
            if isinstance(msg, Configure):
                if msg.instance != self.instance:
                    continue
                if not _registering:
                    continue  # a repeat of the Configure we already acted upon
            return msg

    def _pending_shutdown(self, grace_s: float) -> Shutdown | None:
        """After the broker's token vanished: a Shutdown for this run that arrives within ``grace_s``."""
        deadline = time.monotonic() + grace_s
        while (left := deadline - time.monotonic()) > 0:
            try:
                item = self.link.inbox.get(timeout=left)
            except queue.Empty:
                return None
            if item.kind != "msg":
                continue
            try:
                msg = decode_message(item.payload)
            except ContractError:
                continue
            if isinstance(msg, Shutdown) and msg.run_id == self.run and msg.sender == "broker":
                return msg
        return None

    def send(self, msg: Message) -> None:
        if msg.instance_key is None:
            msg = msg.model_copy(update={"instance_key": self.instance_key})  # shallow: the arrays are not copied
        self.link.publish(keys.key(self.run, self.role, self.zone, keys.KEY_KIND[msg.kind]), msg)

    def header(self, step: int, t: float) -> dict:
        return dict(run_id=self.run, step=step, t=float(t), sender=self.sender)

    def fail(self, step: int, t: float, text: str) -> None:
        try:
            self.send(Error(**self.header(max(step, -1), t), message=text[-2000:]))
        except Exception:  # noqa: BLE001 - best effort on the way out
            pass

    def next_message(self, timeout: float):
        """The broker's next message; None after a Shutdown (logged); RunFailed when none comes in ``timeout`` s."""
        msg = self.recv(timeout=timeout)
        if msg is None:
            raise RunFailed(f"no message from the broker for {timeout:g} s")
        if isinstance(msg, Shutdown):
            self.retry = msg.retry
            self.log(f"shutdown: {msg.reason}" + (f"; the broker tries again as run {msg.retry}" if msg.retry else ""))
            return None
        return msg

    def close(self) -> None:
        self.link.close()


def run_service(link: ServiceLink, body: Callable[[ServiceLink, Configure], int]) -> int:
    """Common shell of a service process: start, run ``body``, report failures, always close.

    Exit codes: 0 shut down normally, 1 failed, 2 refused by the broker.
    """
    import traceback

    cfg = None
    try:
        cfg = link.start()
        link.log(f"configured for run {link.run}")
        return body(link, cfg)
    except Refused as e:
        link.log(f"refused by the broker: {e}")
        return 2
    except RunFailed as e:
        link.log(f"stopping: {e}", logging.ERROR)
        if link.run is not None and cfg is not None:  # the broker hears why, not only that the token vanished
            link.fail(-1, 0.0, str(e))
            time.sleep(0.1)
        return 1
    except KeyboardInterrupt:
        link.log("interrupted")
        return 130
    except Exception as e:  # noqa: BLE001 - report to the broker, then exit non-zero
        tb = traceback.format_exc()
        link.log(tb, logging.ERROR)
        if link.run is not None:
            link.fail(-1, 0.0, f"{type(e).__name__}: {e}\n{tb}")
            time.sleep(0.1)  # let the error leave before the session closes
        return 1
    finally:
        link.close()


__all__ = ["BrokerLink", "ServiceLink", "RunFailed", "Refused", "run_service", "serve_role", "service_argparser",
           "service_options", "Shutdown"]


def serve_role(role: str, zone: str | None, body: Callable, default_factory: str, *, connect: list[str],
               listen: list[str] | None = None, zenoh_config: str | None = None, run_id: str | None = None,
               factory: str | None = None, announce_version: str | None = None, wait_s: float = 600.0) -> int:
    """Run one service until the broker shuts it down: ``body(link, cfg, factory)`` does the role's work.
    A Shutdown that names the broker's next try (``retry``: a service elsewhere failed and the broker
    resumes from its last checkpoint) is followed: this service joins that run and restores its own state.
    Returns the exit code (0 done, 1 failed, 2 refused by the broker)."""
    from wavecouple.services import logs
    logs.setup()   # a service process's log (DIR/logs/ under the embedded broker); kept as set inside the CLI
    fac = load_factory(factory, default_factory)
    while True:
        link = ServiceLink(role, zone, connect=connect, listen=listen, zenoh_config=zenoh_config, run_id=run_id,
                           version=announce_version or __version__, wait_s=wait_s)
        rc = run_service(link, lambda lk, cfg: body(lk, cfg, fac))
        if rc != 0 or link.retry is None:
            return rc
        run_id = link.retry


def service_options(a) -> dict:
    """The keyword arguments of :func:`serve_role` from :func:`service_argparser`'s parsed options."""
    return dict(connect=a.connect, listen=a.listen, zenoh_config=a.zenoh_config, run_id=a.run_id,
                factory=a.factory, announce_version=a.announce_version, wait_s=a.wait)


def load_factory(spec: str | None, default: str) -> Callable:
    """'package.module:function' → the function (the services' ``--factory`` option)."""
    import importlib

    mod, _, fn = (spec or default).partition(":")
    if not fn:
        raise ValueError(f"factory {spec!r}: expected 'package.module:function'")
    return getattr(importlib.import_module(mod), fn)


def service_argparser(role: str):
    """Command-line options common to both services (``python -m wavecouple.services.<role>.service``)."""
    import argparse

    p = argparse.ArgumentParser(prog=f"python -m wavecouple.services.{role}.service",
                                description=f"run the {role} service of a wavecouple run")
    p.add_argument("--connect", action="append", default=[], help="router endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--listen", action="append", default=[], help="endpoint to listen on (rarely needed)")
    p.add_argument("--zenoh-config", default=None, help="Zenoh JSON5 config (TLS, auth)")
    p.add_argument("--run-id", default=None, help="run to join (default: the first broker that announces)")
    p.add_argument("--factory", default=None, help="solver factory 'module:function' (tests: wavecouple.services.broker.fakes:...)")
    p.add_argument("--announce-version", default=None, help=argparse.SUPPRESS)  # tests: pose as another version
    p.add_argument("--wait", type=float, default=600.0, help="seconds to wait for a broker (default 600)")
    if role == "nearfield":
        p.add_argument("--zone", required=True, help="zone name in the scene")
    return p
