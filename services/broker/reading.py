"""Reading ``results.h5`` (the layout: :mod:`.results`): :func:`open_results` reads a file, or its run
folder, as far as it goes, into a :class:`RunData`; the run report, the validation campaign, the export
and ``wavecouple.open_results`` use it.  It never raises on a missing, partial or damaged file.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from wavecouple.services.broker.snapshots import read_snapshot, snapshot_times

__all__ = ["open_results", "RunData", "ZoneData"]

# --------------------------------------------------------------------------- reading

# the per-step zone series that open_results trims to the finished steps; every other dataset of a
# zone (layer_left, phi, particles, fluid_volume, ...) is kept as stored, in ZoneData.series
_ZONE_SURFACES = ("eta_sph", "eta", "eta_ff")


@dataclass
class ZoneData:
    """One zone of a results.h5: ``time`` (s, finished steps), ``x`` (m, x_req), the surfaces ``eta_sph``,
    ``eta``, ``eta_ff`` (m, (nt, nq) or None), ``attrs``, ``bodies`` (index → position (nt, 3)),
    ``snapshot`` (the last particle snapshot: t, x, z, u, w, p, rho, kind, pid), ``snapshot_times`` (s, every
    snapshot's; read one with :func:`.snapshots.read_snapshot`) and ``series``: the zone's other datasets."""
    name: str
    time: np.ndarray
    x: np.ndarray
    eta_sph: np.ndarray | None = None
    eta: np.ndarray | None = None
    eta_ff: np.ndarray | None = None
    attrs: dict[str, Any] = field(default_factory=dict)
    bodies: dict[str, np.ndarray] = field(default_factory=dict)
    snapshot: dict[str, Any] | None = None
    snapshot_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    series: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class RunData:
    """A results.h5 read as far as it goes; what could not be read is in ``notes``."""
    path: Path
    status: str = "failed: results.h5 unreadable"
    scene: dict[str, Any] = field(default_factory=dict)
    version: str = "?"
    wall_time_s: float | None = None
    gauge_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gauge_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gauge_eta: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    zones: dict[str, ZoneData] = field(default_factory=dict)
    farfield_path: str = ""
    farfield_path_reason: str = ""
    resumed: list[dict] = field(default_factory=list)  # the earlier tries of a resumed run: run_id, steps, status
    notes: list[str] = field(default_factory=list)


def _s(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def _arr(grp, name, notes, where, dtype=float):
    try:
        if name not in grp:
            return None
        return np.asarray(grp[name][()], dtype=dtype)
    except Exception as e:  # noqa: BLE001 - a damaged dataset must not stop the reader
        notes.append(f"{where}/{name}: unreadable ({type(e).__name__}: {e})")
        return None


def _trim(time: np.ndarray | None, *series: np.ndarray | None) -> tuple[np.ndarray, list]:
    """Common finished steps: the shortest length, then drop trailing steps that are NaN
    everywhere (pre-allocated rows of a run killed before writing them)."""
    if time is None:
        time = np.zeros(0)
    n = time.shape[0]
    for s in series:
        if s is not None:
            n = min(n, s.shape[0])
    ok = np.isfinite(time[:n])
    for s in series:
        if s is not None and s.ndim > 1 and s.shape[1] > 0:
            ok &= np.any(np.isfinite(s[:n].reshape(n, -1)), axis=1)
    while n > 0 and not ok[n - 1]:
        n -= 1
    return time[:n], [None if s is None else s[:n] for s in series]


def _read_zone(name: str, zg, notes: list[str]) -> ZoneData:
    where = f"/zones/{name}"
    t = _arr(zg, "time", notes, where)
    x = _arr(zg, "x", notes, where)
    if x is None:
        notes.append(f"{where}: no x (x_req) dataset")
        x = np.zeros(0)
    surf = [_arr(zg, k, notes, where) for k in _ZONE_SURFACES]
    surf = [s if (s is not None and s.ndim == 2 and s.shape[1] == x.size) else None for s in surf]
    tt, (es, e, eff) = _trim(t, *surf)
    z = ZoneData(name=name, time=tt, x=x, eta_sph=es, eta=e, eta_ff=eff,
                 attrs={k: (v.item() if hasattr(v, "item") else _s(v)) for k, v in zg.attrs.items()})
    for k in zg:
        if k not in ("time", "x", "bodies", "snapshots") + _ZONE_SURFACES and hasattr(zg[k], "shape"):
            v = _arr(zg, k, notes, where, dtype=None)
            if v is not None:
                z.series[k] = v
    if "bodies" in zg:
        for bi, bg in zg["bodies"].items():
            p = _arr(bg, "position", notes, f"{where}/bodies/{bi}")
            if p is not None and p.ndim == 2 and p.shape[1] >= 2:
                n = min(p.shape[0], tt.size) if tt.size else p.shape[0]
                z.bodies[bi] = p[:n]
    try:
        z.snapshot_times = snapshot_times(zg)
        if z.snapshot_times.size:
            z.snapshot = read_snapshot(zg, z.snapshot_times.size - 1)
    except Exception as e:  # noqa: BLE001 - a damaged snapshot must not stop the reader
        notes.append(f"{where}/snapshots: unreadable ({type(e).__name__}: {e})")
    return z


def open_results(path) -> RunData:
    """Read a results.h5 (or the run folder holding one) as far as it goes: status, scene, gauges
    (``gauge_time`` s, ``gauge_x`` m, ``gauge_eta`` m, the finished steps), zones (:class:`ZoneData`).
    Never raises on a missing, partial or damaged file: the status says so and ``notes`` lists why."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.h5"
    run = RunData(path=p)
    notes = run.notes
    if not p.exists():
        run.status = f"failed: {p.name} not found"
        notes.append(f"{p}: not found")
        return run
    try:
        f = h5py.File(p, "r", locking=False)
    except Exception as e:  # noqa: BLE001
        run.status = f"failed: {p.name} unreadable ({type(e).__name__})"
        notes.append(f"{p}: cannot be opened ({type(e).__name__}: {e})")
        return run
    with f:
        a = f.attrs
        run.status = _s(a.get("status", "failed: no status attribute (run stopped before writing it)"))
        run.version = _s(a.get("version", "?"))
        run.farfield_path = _s(a.get("farfield_path", ""))
        run.farfield_path_reason = _s(a.get("farfield_path_reason", ""))
        try:
            run.resumed = list(json.loads(_s(a.get("resumed", "[]"))))
        except (TypeError, ValueError):
            notes.append("resumed attribute is not valid JSON")
        try:
            run.wall_time_s = float(a["wall_time_s"]) if "wall_time_s" in a else None
        except (TypeError, ValueError):
            run.wall_time_s = None
        if "scene" in a:
            try:
                run.scene = json.loads(_s(a["scene"]))
            except (TypeError, ValueError) as e:
                notes.append(f"scene attribute is not valid JSON ({e})")
        else:
            notes.append("no scene stored in results.h5")
        if "gauges" in f:
            g = f["gauges"]
            t = _arr(g, "time", notes, "/gauges")
            x = _arr(g, "x", notes, "/gauges")
            eta = _arr(g, "eta", notes, "/gauges")
            if t is not None and x is not None and eta is not None and eta.ndim == 2 and eta.shape[1] == x.size:
                run.gauge_x = x
                run.gauge_time, (run.gauge_eta,) = _trim(t, eta)
            elif t is not None or eta is not None:
                notes.append("/gauges: time, x, eta missing or of inconsistent shapes")
        for name, zg in (f["zones"].items() if "zones" in f else []):
            run.zones[name] = _read_zone(name, zg, notes)
    return run
