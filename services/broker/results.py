"""``results.h5``, written by the broker, appended and flushed after every coupling step.

Layout (DESIGN.md §5; names fixed, extras beside them; every array has a ``units`` attribute):

=====================================  ===========  ==============================================
path                                   shape        meaning
=====================================  ===========  ==============================================
``/`` attrs ``status``                              ``running`` | ``complete`` | ``failed: <reason>``
``/`` attrs ``scene``, ``version``,                 scene as JSON, package version, wall time (s),
``wall_time_s``, ``run_id``,                        run id, steps written, coupling mode
``steps``, ``mode``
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
``/timing/step``                       (nt,)        coupling step index n
``/timing/wall_s``                     (nt,)        s, wall time of the whole coupling step
``/timing/farfield_s``                 (nt,)        s, far-field compute (reported by it)
``/timing/nearfield_s``                (nt, nz)     s, near-field advance per zone (attr ``zones``)
``/timing/broker_s``                   (nt,)        s, broker interface maths + results writing
``/timing/messaging_s``                (nt,)        s, the rest: wall − far field − slowest zone − broker
``/timing/write_s``                    (nt,)        s, appending this step to results.h5 (off the
                                                    critical path: a writer thread)
=====================================  ===========  ==============================================

Robustness: every dataset is chunked and resizable along time; each step is appended to all of
them and the file flushed, so a broker killed between two steps leaves every finished step
readable (``tests/test_broker_results.py`` kills a broker with SIGKILL mid-run and reads the file).
With ``background=True`` (the broker's default) the appends happen, in order, on a writer thread
so that the HDF5 calls (~0.05 ms each, ~20 per step) overlap the next step's solver time instead of
adding to it; a bounded queue (64 steps) keeps a slow disk from eating memory, and
:meth:`ResultsWriter.finish` drains it before the final status is written.
"""
from __future__ import annotations

import json
import queue
import threading
import time
from pathlib import Path

import h5py
import numpy as np
from h5py import h5s

CHUNK_T = 256


class ResultsWriter:
    def __init__(self, path: Path, *, scene_json: dict, version: str, run_id: str, mode: str,
                 gauges_x, zones: dict[str, dict], background: bool = False, resume_step: int | None = None):
        """``zones``: name → {"x": x_req, "nbodies": int, "nlayers": (nl_left, nl_right)}.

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
        tg = self._group(f, "timing")
        tg.attrs["zones"] = json.dumps(list(zones))
        self.t_step = self._grow(tg, "step", (), "1", dtype="i8")
        self.t_wall = self._grow(tg, "wall_s", (), "s")
        self.t_ff = self._grow(tg, "farfield_s", (), "s")
        self.t_nf = self._grow(tg, "nearfield_s", (len(zones),), "s")
        self.t_broker = self._grow(tg, "broker_s", (), "s")
        self.t_msg = self._grow(tg, "messaging_s", (), "s")
        self.t_write = self._grow(tg, "write_s", (), "s")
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
                wall_time_s: float) -> None:
        """Append coupling step ``step`` (state at time ``t`` = t_{n+1}) and flush.

        ``zones``: name → {eta_sph, eta, eta_ff, phi, layer_left, layer_right, diagnostics (dict),
        bodies: [ {position, velocity, force} ]} (zones absent in mode none).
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
