"""``results.h5``, written by the broker, appended and flushed after every coupling step.

Layout (docs/architecture.md; names fixed, extras beside them; every array has a ``units`` attribute):

=====================================  ===========  ==============================================
path                                   shape        meaning
=====================================  ===========  ==============================================
``/`` attrs ``status``                              ``running`` | ``complete`` | ``failed: <reason>``
``/`` attrs ``scene``, ``version``,                 scene as JSON, package version, wall time (s),
``wall_time_s``, ``run_id``,                        run id, steps written, coupling mode
``steps``, ``mode``
``/`` attrs ``farfield_path``,                      ``linear`` | ``nonlinear``: the far field's path, and
``farfield_path_reason``                            the figure that decided it (one line)
``/gauges/time``                       (nt,)        s, time t_{n+1} after each step
``/gauges/x``                          (ng,)        m, gauge positions
``/gauges/eta``                        (nt, ng)     m, far-field η at the gauges
``/zones/<z>/time``                    (nt,)        s
``/zones/<z>/x``                       (nq,)        m, far-field points x_req inside the zone
``/zones/<z>/eta_sph``                 (nt, nq)     m, SPH surface at x_req (raw; NaN = none found)
``/zones/<z>/eta``                     (nt, nq)     m, surface as sent back (filtered, relaxed)
``/zones/<z>/eta_ff``                  (nt, nq)     m, far-field surface at x_req before feedback
``/zones/<z>/phi``                     (nt, nq)     m²/s, surface potential as sent back
``/zones/<z>/layer_left``, ``_right``  (nt, nl)     m, layer displacements at t_{n+1}
``/zones/<z>/particles``, ``substeps``, (nt,)       per-step copies of the diagnostics
``compute_s``, ``lost_particles``
``/zones/<z>/fluid_volume``            (nt,)        m², SPH fluid between the zone's layer stacks
``/zones/<z>/bodies/<i>/position``     (nt, 3)      m, m, rad: x, z, rotation
``/zones/<z>/bodies/<i>/velocity``     (nt, 3)      m/s, m/s, rad/s
``/zones/<z>/bodies/<i>/force``        (nt, 3)      N/m, N/m, N: Fx, Fz, My per unit width
``/zones/<z>`` attrs ``particles``,                 latest particle count, SPH sub-steps so far,
``substeps``, ``compute_s``                         seconds spent stepping so far
``/zones/<z>/snapshots/...``                        particles every ``run.snapshot_every`` s (:mod:`.snapshots`)
``/gauges/snapshots/...``                           the far field's whole surface x, eta at the same times
``/timing/step``                       (nt,)        coupling step index n
``/timing/wall_s``                     (nt,)        s, wall time of the coupling step: from the previous
                                                    step's end to this one's (they sum to the loop's time)
``/timing/farfield_s``                 (nt,)        s, far-field compute (reported by it)
``/timing/nearfield_s``                (nt, nz)     s, near-field advance per zone (attr ``zones``)
``/timing/broker_s``                   (nt,)        s, broker interface maths (layers, Drive, eq. 4–5)
``/timing/messaging_s``                (nt,)        s, the rest: wall − far field − slowest zone − broker
``/timing/write_s``                    (nt,)        s, appending this step to results.h5 (off the
                                                    critical path: the writer process)
=====================================  ===========  ==============================================

Reading: :func:`wavecouple.services.broker.reading.open_results` reads a results.h5 (or its run folder)
as far as it goes; the run report, the validation campaign and ``wavecouple.open_results`` use it.

Robustness: every dataset is chunked and resizable along time; each step is appended to all of
them and the file flushed, so a broker killed between two steps leaves every finished step
readable (``tests/test_broker_results.py`` kills a broker with SIGKILL mid-run and reads the file).
With ``background=True`` the appends happen, in order, on a writer thread so that the HDF5 calls
(~0.05 ms each, ~20 per step) overlap the next step's solver time instead of adding to it; a bounded
queue (64 steps) keeps a slow disk from eating memory, and :meth:`ResultsWriter.finish` drains it
before the final status is written.  The thread still shares the broker's GIL (its HDF5 calls hold
it), which slows the broker's Zenoh puts and callbacks; :class:`ResultsProcess` (the broker's
default) runs the same writer in a child process fed through a pipe: a step costs the broker one
pickle + ``send`` (~0.05 ms), and if the broker is killed the child still writes every step already
in the pipe, marks the file ``failed: the broker vanished ...`` and closes it.
"""
from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path

import h5py
import numpy as np
from h5py import h5s

from wavecouple.services.broker.snapshots import SURFACE_FIELDS, trim_snapshots, write_snapshots

__all__ = ["ResultsWriter", "ResultsProcess", "open_writer", "writer_kind", "VANISHED", "WRITERS"]

CHUNK_T = 256


class ResultsWriter:
    def __init__(self, path: Path, *, scene_json: dict, version: str, run_id: str, mode: str,
                 gauges_x, zones: dict[str, dict], background: bool = False, resume_step: int | None = None,
                 attrs: dict | None = None):
        """``zones``: name → {"x": x_req, "nbodies": int, "nlayers": (nl_left, nl_right)}; ``attrs``: more
        root attributes (strings or numbers), e.g. ``farfield_path``.

        ``resume_step``: continue the existing file of an interrupted run from that step (a checkpoint's):
        every series is cut back to its first ``resume_step`` rows (later rows were computed after the
        checkpoint and will be computed again) and appended from there; the run ids so far are kept in
        the ``resumed`` attribute."""
        self.path = Path(path)
        self._resume = resume_step is not None
        if self._resume:
            if not self.path.exists():
                raise FileNotFoundError(f"cannot resume: {self.path} does not exist")
            self.f = h5py.File(self.path, "r+")
            have = int(self.f.attrs.get("steps", 0))
            if have < resume_step:
                self.f.close()
                raise ValueError(f"cannot resume from step {resume_step}: {self.path} holds only {have} steps")
            self.f.attrs["resumed"] = json.dumps(json.loads(self.f.attrs.get("resumed", "[]"))
                                                 + [dict(run_id=str(self.f.attrs.get("run_id")), steps=have,
                                                         status=str(self.f.attrs.get("status")))])
        else:
            self.f = h5py.File(self.path, "w")
        f = self.f
        f.attrs["status"] = "running"
        f.attrs["scene"] = json.dumps(scene_json)
        f.attrs["version"] = version
        f.attrs["run_id"] = run_id
        f.attrs["mode"] = mode
        f.attrs["wall_time_s"] = 0.0
        for k, v in (attrs or {}).items():
            f.attrs[k] = v
        self.n = int(resume_step or 0)
        f.attrs["steps"] = self.n
        self._series: list[h5py.Dataset] = []
        g = self._group(f, "gauges")
        self._fixed(g, "x", np.asarray(gauges_x, float), "m")
        self.g_time = self._grow(g, "time", (), "s")
        self.g_eta = self._grow(g, "eta", (len(gauges_x),), "m")
        self.zones = {}
        zg = self._group(f, "zones")
        for name, info in zones.items():
            z = self._group(zg, name)
            nq = len(info["x"])
            self._fixed(z, "x", np.asarray(info["x"], float), "m")
            nl, nr = info.get("nlayers", (0, 0))
            d = dict(
                time=self._grow(z, "time", (), "s"),
                eta_sph=self._grow(z, "eta_sph", (nq,), "m"),
                eta=self._grow(z, "eta", (nq,), "m"),
                eta_ff=self._grow(z, "eta_ff", (nq,), "m"),
                phi=self._grow(z, "phi", (nq,), "m2/s"),
                layer_left=self._grow(z, "layer_left", (nl,), "m"),
                layer_right=self._grow(z, "layer_right", (nr,), "m"),
                particles=self._grow(z, "particles", (), "1", dtype="i8"),
                substeps=self._grow(z, "substeps", (), "1", dtype="i8"),
                compute_s=self._grow(z, "compute_s", (), "s"),
                lost_particles=self._grow(z, "lost_particles", (), "1", dtype="i8"),
                fluid_volume=self._grow(z, "fluid_volume", (), "m2"),
                bodies=[],
            )
            z.attrs["particles"] = 0
            z.attrs["substeps"] = 0
            z.attrs["compute_s"] = 0.0
            bg = self._group(z, "bodies")
            for i in range(info.get("nbodies", 0)):
                b = self._group(bg, str(i))
                d["bodies"].append(dict(position=self._grow(b, "position", (3,), "m, m, rad"),
                                        velocity=self._grow(b, "velocity", (3,), "m/s, m/s, rad/s"),
                                        force=self._grow(b, "force", (3,), "N/m, N/m, N")))
            self.zones[name] = d
        if self._resume:  # snapshots after the checkpoint are taken again
            t_keep = float(self.g_time[self.n - 1]) if self.n else -np.inf
            for name in zones:
                trim_snapshots(zg[name], t_keep)
            trim_snapshots(f["gauges"], t_keep)
        tg = self._group(f, "timing")
        tg.attrs["zones"] = json.dumps(list(zones))
        self.t_step = self._grow(tg, "step", (), "1", dtype="i8")
        self.t_wall = self._grow(tg, "wall_s", (), "s")
        self.t_ff = self._grow(tg, "farfield_s", (), "s")
        self.t_nf = self._grow(tg, "nearfield_s", (len(zones),), "s")
        self.t_broker = self._grow(tg, "broker_s", (), "s")
        self.t_msg = self._grow(tg, "messaging_s", (), "s")
        self.t_write = self._grow(tg, "write_s", (), "s")
        if not self._resume:
            _dimensions(f)
        f.flush()
        self._error: BaseException | None = None
        self._q: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        if background:
            self._q = queue.Queue(maxsize=64)
            self._thread = threading.Thread(target=self._drain, name="results-writer", daemon=True)
            self._thread.start()

    def _drain(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            if self._error is None:
                try:
                    self._append(**item)
                except BaseException as e:  # noqa: BLE001 - re-raised in the broker's thread
                    self._error = e

    # ---- helpers
    def _group(self, parent, name):
        return parent.require_group(name) if self._resume else parent.create_group(name)

    def _fixed(self, g, name, data, units):
        if self._resume:
            ds = g[name]
            if ds.shape != np.shape(data) or not np.allclose(ds[()], data):
                raise ValueError(f"cannot resume: {ds.name} of {self.path} differs from this run's")
            return ds
        ds = g.create_dataset(name, data=data)
        ds.attrs["units"] = units
        return ds

    def _grow(self, g, name, tail: tuple, units: str, dtype="f8"):
        if self._resume:
            ds = g[name]
            if ds.shape[1:] != tail:
                raise ValueError(f"cannot resume: {ds.name} has shape {ds.shape}, this run writes (n,) + {tail}")
            ds.resize(self.n, axis=0)
            self._series.append(ds)
            return ds
        # a zero-length tail (no gauges, no zones) gets an unlimited max so that its chunk is legal
        ds = g.create_dataset(name, shape=(0,) + tail, maxshape=(None,) + tuple(s or None for s in tail), dtype=dtype,
                              chunks=(CHUNK_T,) + tuple(max(1, s) for s in tail),
                              fillvalue=np.nan if dtype == "f8" else 0)
        ds.attrs["units"] = units
        self._series.append(ds)
        return ds

    def _put(self, ds, value):
        # h5py's high-level ``resize`` + ``ds[n] = v`` costs ~0.2 ms per dataset (selection parsing);
        # the low-level calls below do the same in ~0.05 ms: ~1 ms per step instead of ~5 for one zone
        tail = ds.shape[1:]
        ds.id.set_extent((self.n + 1,) + tail)
        a = np.ascontiguousarray(np.asarray(value, dtype=ds.dtype).reshape((1,) + tail))
        if a.size == 0:
            return
        fs = ds.id.get_space()
        fs.select_hyperslab((self.n,) + (0,) * len(tail), a.shape)
        ds.id.write(h5s.create_simple(a.shape), fs, a)

    # ---- one step
    def append(self, **item) -> None:
        """Append one coupling step (see :meth:`_append` for the fields); on the writer thread if any."""
        if self._error is not None:
            raise RuntimeError(f"writing {self.path} failed: {self._error}") from self._error
        if self._q is not None:
            self._q.put(item)
        else:
            self._append(**item)

    def _append(self, *, step: int, t: float, gauges_eta, zones: dict[str, dict], timing: dict,
                wall_time_s: float, surface_snapshots: list[dict] = ()) -> None:
        """Append coupling step ``step`` (state at time ``t`` = t_{n+1}) and flush.

        ``zones``: name → {eta_sph, eta, eta_ff, phi, layer_left, layer_right, diagnostics (dict),
        bodies: [ {position, velocity, force} ], snapshots: [particle snapshot dicts]} (zones absent in mode
        none); ``surface_snapshots``: the far field's whole surface, [{t, x, eta}].
        ``timing``: {wall_s, farfield_s, nearfield_s: {zone: s}, broker_s, messaging_s}.
        """
        tw = time.perf_counter()
        self._put(self.g_time, t)
        self._put(self.g_eta, np.asarray(gauges_eta, float))
        for name, d in self.zones.items():
            zd = zones.get(name)
            if zd is None:
                continue
            self._put(d["time"], t)
            for k in ("eta_sph", "eta", "eta_ff", "phi", "layer_left", "layer_right"):
                self._put(d[k], np.asarray(zd[k], float))
            diag = zd["diagnostics"]
            for k in ("particles", "substeps", "compute_s", "lost_particles", "fluid_volume"):
                self._put(d[k], diag[k])
            grp = self.f["zones"][name]
            grp.attrs["particles"] = int(diag["particles"])
            grp.attrs["substeps"] = int(diag["substeps"])
            grp.attrs["compute_s"] = float(diag["compute_s"])
            for bd, bs in zip(d["bodies"], zd["bodies"]):
                for k in ("position", "velocity", "force"):
                    self._put(bd[k], np.asarray(bs[k], float))
            write_snapshots(grp, zd.get("snapshots", ()))
        write_snapshots(self.f["gauges"], list(surface_snapshots), fields=SURFACE_FIELDS)
        self._put(self.t_step, step)
        self._put(self.t_wall, timing["wall_s"])
        self._put(self.t_ff, timing["farfield_s"])
        self._put(self.t_nf, [timing["nearfield_s"].get(z, np.nan) for z in self.zones])
        self._put(self.t_broker, timing["broker_s"])
        self._put(self.t_msg, timing["messaging_s"])
        self._put(self.t_write, time.perf_counter() - tw)
        self.n += 1
        self.f.attrs["steps"] = self.n
        self.f.attrs["wall_time_s"] = float(wall_time_s)
        self.f.flush()

    def finish(self, status: str, wall_time_s: float, extra: dict | None = None) -> None:
        if self._thread is not None:
            self._q.put(None)
            self._thread.join()
            self._thread = None
            if self._error is not None:
                status = f"{status} (results writing failed: {self._error})"
        if not self.f.id.valid:
            return
        self.f.attrs["status"] = status
        self.f.attrs["wall_time_s"] = float(wall_time_s)
        for k, v in (extra or {}).items():
            self.f.attrs[k] = v
        self.f.flush()
        self.f.close()


LONG_NAMES = {"time": "time after the coupling step", "x": "position along the flume", "eta": "surface elevation",
              "eta_sph": "SPH surface elevation (raw; NaN: none found)", "eta_ff": "far-field surface elevation",
              "phi": "surface velocity potential as sent back", "layer_left": "left layer displacement",
              "layer_right": "right layer displacement", "particles": "particles", "substeps": "SPH sub-steps so far",
              "compute_s": "near-field compute time so far", "lost_particles": "lost particles",
              "fluid_volume": "SPH fluid volume between the layer stacks, per unit width",
              "position": "x, z, rotation", "velocity": "u, w, angular velocity", "force": "Fx, Fz, My per unit width",
              "step": "coupling step index", "wall_s": "wall time of the step", "farfield_s": "far-field compute",
              "nearfield_s": "near-field advance per zone", "broker_s": "broker interface maths",
              "messaging_s": "messaging and waiting", "write_s": "appending the step to results.h5"}


def _dimensions(f: h5py.File) -> None:
    """Dimension scales and long names on every series, so that netCDF-4 readers (xarray with h5netcdf)
    see ``eta(time, x)`` with real coordinates: time and x per group, an index for the layers, the body
    components and the zones of the timing table."""
    def scale(g, name, values=None, long_name=""):
        if name not in g:
            g.create_dataset(name, data=values).attrs["units"] = "1"
        g[name].make_scale(name)
        g[name].attrs["long_name"] = long_name or LONG_NAMES.get(name, name)
        return g[name]

    def attach(ds, *scales):
        ds.attrs["long_name"] = LONG_NAMES.get(ds.name.rsplit("/", 1)[-1], ds.name)
        for i, sc in enumerate(scales):
            ds.dims[i].attach_scale(sc)

    g = f["gauges"]
    attach(g["eta"], scale(g, "time"), scale(g, "x", long_name="gauge position"))
    for zg in f["zones"].values():
        t, x = scale(zg, "time"), scale(zg, "x", long_name="far-field points inside the zone (x_req)")
        for k in ("eta_sph", "eta", "eta_ff", "phi"):
            attach(zg[k], t, x)
        for side in ("left", "right"):
            n = zg[f"layer_{side}"].shape[1]
            attach(zg[f"layer_{side}"], t, scale(zg, f"layer_{side}_index", np.arange(n), f"{side} layer, bottom first"))
        for k in ("particles", "substeps", "compute_s", "lost_particles", "fluid_volume"):
            attach(zg[k], t)
        bodies = [b for k, b in zg["bodies"].items() if isinstance(b, h5py.Group)]
        if bodies:
            c = scale(zg, "component", np.arange(3), "body component: x, z, rotation (u, w, ω; Fx, Fz, My)")
            for b in bodies:
                for k in ("position", "velocity", "force"):
                    attach(b[k], t, c)
    tg = f["timing"]
    st = scale(tg, "step")
    for k in ("wall_s", "farfield_s", "broker_s", "messaging_s", "write_s"):
        attach(tg[k], st)
    attach(tg["nearfield_s"], st, scale(tg, "zone_index", np.arange(tg["nearfield_s"].shape[1]),
                                        "zone, in the order of the attribute zones"))


# --------------------------------------------------------------------------- the writer in a child process

VANISHED = "failed: the broker vanished (its results pipe closed before the run finished)"


def _serve(recv_fd: int, send_fd: int) -> None:
    """Child process: a synchronous :class:`ResultsWriter` fed through two pipes (:class:`ResultsProcess`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the broker's to handle; it then calls finish
    inbox, outbox = Connection(recv_fd, writable=False), Connection(send_fd, readable=False)
    try:
        w = ResultsWriter(**inbox.recv(), background=False)
    except BaseException as e:  # noqa: BLE001 - reported to the broker, which raises it
        outbox.send(("error", isinstance(e, OSError), isinstance(e, ValueError), str(e)))
        return
    outbox.send(("ready",))
    t0 = time.perf_counter()
    while True:
        try:
            msg = inbox.recv()
        except (EOFError, OSError):
            w.finish(VANISHED, time.perf_counter() - t0)
            return
        if msg[0] == "append":
            try:
                w._append(**msg[1])
            except BaseException as e:  # noqa: BLE001 - the broker raises it at its next append
                failed = f"{type(e).__name__}: {e}"
                outbox.send(("error", False, False, failed))
                w.finish(f"failed: results writing failed: {failed}", time.perf_counter() - t0)
                return  # the broker sees the exit (a cheap waitpid per step) and reads why
        else:  # ("finish", status, wall_time_s, extra)
            _, status, wall, extra = msg
            w.finish(status, wall, extra)
            outbox.send(("done",))
            return


class ResultsProcess:
    """:class:`ResultsWriter` in a child process (same arguments, same ``append`` / ``finish``).

    Why: the HDF5 calls of a writer thread hold the broker's GIL for ~1–2 ms per step, and the
    broker's Zenoh puts and subscriber callbacks wait for it (bench/coupling_overhead.py).  Here the
    broker pickles each step onto a pipe (a fresh ``python -c`` child, not multiprocessing's spawn,
    which would re-import the caller's main script); the pipe's buffer, then ``send`` blocking, bound
    the memory.  Opening errors (a file that cannot be created, a resume that does not fit) are raised
    here, in the constructor, as OSError / ValueError, as the in-process writer raises them.
    """

    def __init__(self, path: Path, *, start_timeout_s: float = 120.0, **kwargs):
        self.path = Path(path)
        to_child_r, to_child_w = os.pipe()
        from_child_r, from_child_w = os.pipe()
        root = str(Path(__file__).resolve().parents[2])  # the directory holding the services package
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([root] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
        self._proc = subprocess.Popen(
            [sys.executable, "-c", f"from wavecouple.services.broker.results import _serve; _serve({to_child_r}, {from_child_w})"],
            pass_fds=(to_child_r, from_child_w), env=env, stdin=subprocess.DEVNULL)
        os.close(to_child_r)
        os.close(from_child_w)
        self._out = Connection(to_child_w, readable=False)
        self._in = Connection(from_child_r, writable=False)
        self._error: str | None = None
        try:
            self._out.send(dict(path=self.path, **kwargs))
            if not self._in.poll(start_timeout_s):
                raise OSError(f"the results writer process did not open {self.path} within {start_timeout_s:g} s")
            reply = self._in.recv()
        except (EOFError, BrokenPipeError):
            self._close()
            raise OSError(f"the results writer process died opening {self.path} "
                          f"(exit code {self._proc.returncode})") from None
        except BaseException:
            self._close()
            raise
        if reply[0] == "error":
            self._close()
            _, is_os, is_value, text = reply
            raise (OSError if is_os else ValueError if is_value else RuntimeError)(text)

    def _close(self) -> None:
        for c in (self._out, self._in):
            c.close()
        try:
            self._proc.wait(10)
        except Exception:  # noqa: BLE001 - a writer that does not stop is killed
            self._proc.kill()
            self._proc.wait()

    def _check(self) -> None:
        if self._error is None and self._proc.poll() is not None:  # the writer stops early only on an error
            self._error = f"the writer process exited (code {self._proc.returncode})"
            try:
                while self._in.poll():
                    reply = self._in.recv()
                    if reply[0] == "error":
                        self._error = reply[3]
            except (EOFError, OSError):
                pass
        if self._error is not None:
            raise RuntimeError(f"writing {self.path} failed: {self._error}")

    def append(self, **item) -> None:
        """Hand one coupling step to the writer process (fields as :meth:`ResultsWriter._append`)."""
        self._check()
        try:
            self._out.send(("append", item))
        except OSError as e:
            raise RuntimeError(f"writing {self.path} failed: the writer process is gone "
                               f"(exit code {self._proc.poll()}): {e}") from None

    def finish(self, status: str, wall_time_s: float, extra: dict | None = None, *, timeout_s: float = 120.0) -> None:
        """Write the final status once every step sent so far is on disk; stop the child."""
        try:
            self._out.send(("finish", status, float(wall_time_s), dict(extra or {})))
            deadline = time.monotonic() + timeout_s
            while self._in.poll(max(0.0, deadline - time.monotonic())):
                if self._in.recv()[0] == "done":
                    break
        except (EOFError, OSError):
            pass  # the child is gone: what it wrote is on disk, flushed step by step
        self._close()


WRITERS = ("process", "thread", "sync")


def writer_kind() -> str:
    """The results writer the environment asks for (see :func:`open_writer`)."""
    return os.environ.get("WAVECOUPLE_RESULTS_WRITER",
                          "sync" if os.environ.get("WAVECOUPLE_RESULTS_SYNC") == "1" else "process")


def open_writer(path: Path, **kwargs):
    """The broker's results writer: ``WAVECOUPLE_RESULTS_WRITER`` = ``process`` (default: a child
    process, :class:`ResultsProcess`), ``thread`` (a writer thread) or ``sync`` (on the broker's
    critical path; ``WAVECOUPLE_RESULTS_SYNC=1`` is the same).  Raises OSError / ValueError."""
    how = writer_kind()
    if how not in WRITERS:
        raise ValueError(f"WAVECOUPLE_RESULTS_WRITER={how!r} is not one of {', '.join(WRITERS)}: "
                         "unset it for the default (process)")
    if how == "process":
        return ResultsProcess(path, **kwargs)
    return ResultsWriter(path, background=how == "thread", **kwargs)
