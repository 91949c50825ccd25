"""The product's log and progress lines.

* One logger per package area, under ``wavecouple``: ``wavecouple.broker``, ``wavecouple.farfield``,
  ``wavecouple.nearfield`` (a zone's service: ``wavecouple.nearfield.<zone>``), ``wavecouple.validation``,
  ``wavecouple.cli``.
* :func:`setup`, called once by each entry point (the ``wavecouple`` CLI, ``python -m
  wavecouple.services.broker.run``, a service process, the validation campaign): records to stderr as
  ``2025-01-31T14:02:07.123+01:00 INFO wavecouple.broker: message``, Python's warnings among them (logger
  ``py.warnings``, on one line).  A service process started by the
  embedded broker takes its level from :data:`LEVEL_ENV`, so that its log in DIR/logs/ reads like the
  broker's.  A library user who never calls it gets Python's default (warnings and errors only).
* :class:`Progress`: the progress of a run of known length — a one-line bar on a terminal, plain log
  lines elsewhere (a log file, CI), the time left measured from the first finished step.
"""
from __future__ import annotations

import logging
import math
import os
import shutil
import sys
import time
from datetime import datetime
from typing import Callable

ROOT = "wavecouple"
LEVEL_ENV = "WAVECOUPLE_LOG_LEVEL"
FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"
LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR")

_open_bar: "Progress | None" = None   # the terminal bar whose line is open: a log record ends that line first


class IsoFormatter(logging.Formatter):
    """:data:`FORMAT` with an ISO 8601 timestamp in local time, milliseconds and UTC offset."""

    def __init__(self):
        super().__init__(FORMAT)

    def formatTime(self, record, datefmt=None):  # noqa: N802 - logging's name
        return datetime.fromtimestamp(record.created).astimezone().isoformat(timespec="milliseconds")


class _StderrHandler(logging.StreamHandler):
    """To whatever ``sys.stderr`` is when each record comes (a redirected or captured stream too)."""

    def __init__(self):
        logging.Handler.__init__(self)

    @property
    def stream(self):
        return sys.stderr

    def emit(self, record):
        if _open_bar is not None:
            _open_bar.break_line()
        super().emit(record)


def _one_line(record: logging.LogRecord) -> bool:
    """A warning's text (message, then its source line) on the record's one line."""
    record.msg, record.args = " | ".join(ln.strip() for ln in record.getMessage().splitlines() if ln.strip()), None
    return True


def level_of(name: str | int | None, field: str = LEVEL_ENV) -> int:
    """A level from its name (any case) or number; None: INFO."""
    if name is None or name == "":
        return logging.INFO
    if isinstance(name, int):
        return name
    lvl = logging.getLevelName(str(name).strip().upper())
    if not isinstance(lvl, int):
        raise ValueError(f"{field} = {name!r} is not a log level: give one of {', '.join(LEVELS)}")
    return lvl


def setup(level: str | int | None = None) -> int:
    """Send the ``wavecouple`` loggers' records to stderr in :data:`FORMAT`; returns the level set.

    ``level``: a name or number; None: ``$WAVECOUPLE_LOG_LEVEL`` when set, else INFO — but a second call
    with None (a service started inside the CLI's process) keeps the level the first one set.
    Raises ValueError for an unknown level name."""
    root = logging.getLogger(ROOT)
    done = any(isinstance(h, _StderrHandler) for h in root.handlers)
    if not done:
        h = _StderrHandler()
        h.setFormatter(IsoFormatter())
        root.addHandler(h)
        logging.captureWarnings(True)   # Python's warnings as records too: every line of a log file has one format
        warned = logging.getLogger("py.warnings")
        warned.addFilter(_one_line)
        warned.addHandler(h)
    if level is not None or not done:
        root.setLevel(level_of(level if level is not None else os.environ.get(LEVEL_ENV), LEVEL_ENV))
    return root.getEffectiveLevel()


def child_level() -> str:
    """The level for a service process started by this one: this one's, but at least INFO (-q quiets the
    terminal, not the services' logs in DIR/logs/, which are read when a service fails)."""
    lvl = logging.getLogger(ROOT).getEffectiveLevel()
    return logging.getLevelName(min(lvl, logging.INFO))


def clock(s: float) -> str:
    """Seconds as H:MM:SS ('--:--:--' when unknown)."""
    if not math.isfinite(s) or s < 0:
        return "--:--:--"
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


# a small own bar, not tqdm: tqdm writes '\r' into log files too, and its rate is not from the first finished step
class Progress:
    """The progress of a run of known length (coupling steps, output times).

    On a terminal (``stream.isatty()``): one line, redrawn with '\\r' at most every ``every_s`` seconds.
    Elsewhere (a log file, CI): never a '\\r', but an INFO log line at the first finished step, then every
    ``log_fraction`` of the steps or ``log_every_s`` seconds, whichever comes first, and at the end.
    The time left is measured from the first finished step, not from the start, which also holds the
    solvers' start-up (the SPH kernels compile for 1–2 min on a cold cache):
    rate = (steps done − steps at the first) / (now − time of the first).
    Hidden when the ``wavecouple`` log is set above INFO (-q).
    """

    BAR = 20   # characters of the terminal bar

    def __init__(self, enabled: bool = True, stream=None, every_s: float = 0.25, *, label: str = "",
                 log_every_s: float = 30.0, log_fraction: float = 0.1, clock: Callable[[], float] = time.perf_counter,
                 logger: logging.Logger | None = None):
        self.enabled = enabled
        self.stream = stream
        self.every_s = every_s
        self.label = label
        self.log_every_s = log_every_s
        self.log_fraction = log_fraction
        self.clock = clock
        self.log = logger or logging.getLogger(f"{ROOT}.broker")
        self.t0 = clock()
        self.first: tuple[float, int] | None = None   # (time, steps done) at the first finished step
        self._last = -math.inf       # time of the last line drawn or logged
        self._next_mark = 0          # steps done at which the next log line is due (non-terminal)
        self._shown = False          # a terminal line is open
        self._width = 0              # its length: a shorter redraw pads over the rest

    def start(self) -> None:
        """The run starts now (wall time from here; the rate from its first finished step)."""
        self.t0 = self.clock()
        self.first = None
        self._last = -math.inf

    # ---- what is shown
    def _out(self):
        return self.stream if self.stream is not None else sys.stderr

    def _tty(self) -> bool:
        try:
            return bool(self._out().isatty())
        except (AttributeError, ValueError):   # no isatty, or a closed stream
            return False

    def _hidden(self) -> bool:
        return not self.enabled or (self.log.hasHandlers() and not self.log.isEnabledFor(logging.INFO))

    def eta(self, done: int, total: int, now: float) -> float:
        """Seconds left at ``done`` of ``total`` steps (NaN until a second step has finished)."""
        if self.first is None:
            return math.nan
        t1, d1 = self.first
        if done <= d1 or now <= t1:
            return math.nan
        return (total - done) * (now - t1) / (done - d1)

    def figures(self, done: int, total: int, now: float, t: float | None = None, t_end: float | None = None) -> str:
        """'step 12/400 (3 %), t = 0.60/20.00 s, ETA 0:06:37, wall 0:00:14, 1.05 s/step' (the label first):
        the most wanted first, as a narrow terminal cuts the line's end."""
        eta = self.eta(done, total, now)
        per = (now - self.first[0]) / (done - self.first[1]) if self.first and done > self.first[1] else math.nan
        parts = [f"step {done}/{total} ({100.0 * done / total:.0f} %)" if total else f"step {done}"]
        if t is not None and t_end is not None:
            parts.append(f"t = {t:.2f}/{t_end:.2f} s")
        parts += [f"ETA {clock(eta)}", f"wall {clock(now - self.t0)}"]
        if math.isfinite(per):
            parts.append(f"{per:.3g} s/step")
        return (f"{self.label}: " if self.label else "") + ", ".join(parts)

    # ---- updates
    def __call__(self, state, plan) -> None:
        """The lockstep loop's callback: ``state.step`` of ``plan.nsteps`` steps done, at ``state.t``."""
        self.update(state.step, plan.nsteps, t=state.t, t_end=plan.nsteps * plan.dt)

    def update(self, done: int, total: int, *, t: float | None = None, t_end: float | None = None) -> None:
        if self._hidden():
            return
        now = self.clock()
        if self.first is None:
            self.first = (now, done)
        if self._tty():
            self._draw(done, total, now, t, t_end)
        else:
            self._log_line(done, total, now, t, t_end)

    def _draw(self, done, total, now, t, t_end) -> None:
        global _open_bar
        if now - self._last < self.every_s and done < total:
            return
        self._last = now
        frac = min(max(done / total, 0.0), 1.0) if total else 0.0
        n = int(self.BAR * frac)
        line = f"[{'#' * n}{'-' * (self.BAR - n)}] " + self.figures(done, total, now, t, t_end)
        width = shutil.get_terminal_size().columns - 1   # a wrapped line would not be redrawn by '\r'
        out = self._out()
        out.write("\r" + line[:width].ljust(min(width, self._width)))
        out.flush()
        self._width = len(line[:width])
        self._shown = True
        _open_bar = self

    def _log_line(self, done, total, now, t, t_end) -> None:
        due = (done == self.first[1] or done >= total or done >= self._next_mark
               or now - self._last >= self.log_every_s)
        if not due:
            return
        self._last = now
        step = max(1, math.ceil(self.log_fraction * total)) if total else 1
        self._next_mark = (done // step + 1) * step
        line = self.figures(done, total, now, t, t_end)
        if self.log.hasHandlers():
            self.log.info(line)
        else:   # logging not set up (library use): the plain line, as the bar would have shown it
            out = self._out()
            out.write(line + "\n")
            out.flush()

    def break_line(self) -> None:
        """End the open terminal line (a log record follows; the next update draws the bar again)."""
        global _open_bar
        if self._shown:
            out = self._out()
            out.write("\n")
            out.flush()
            self._shown = False
            self._width = 0
            self._last = -math.inf
        if _open_bar is self:
            _open_bar = None

    def close(self) -> None:
        self.break_line()
