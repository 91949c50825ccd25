"""Particle snapshots in ``results.h5`` (``run.snapshot_every``): every zone's particles at fixed times.

Layout, beside the zone's series (docs/architecture.md, "The results file")::

    /zones/<z>/snapshots/time        (ns,)  s, the snapshots' times (attr kinds: the names of kind's codes)
    /zones/<z>/snapshots/<k>/        one group a snapshot, k = 000000, 000001, ... (attr t, s)
        x, z (m), u, w (m/s), p (Pa), rho (kg/m3)    (n,) float64, in particle-id order
        kind                                          (n,) int8: 0 fluid, 1 boundary, 2 layer, 3 body
        pid                                           (n,) int64, the particle's id, fixed for the run

    /gauges/snapshots/...            the far field's whole surface at the same times: x, eta (m)

A snapshot is ~53 bytes a particle (6 float64, an int8, an int64): 0.26 MB for a 5,000-particle zone.
"""
from __future__ import annotations

import json

import h5py
import numpy as np

from wavecouple.schemas.messages import Snapshot

__all__ = ["FIELDS", "SURFACE_FIELDS", "write_snapshots", "trim_snapshots", "snapshot_times", "read_snapshot"]

# name → (units, long name); the order of the datasets
FIELDS = {"x": ("m", "particle position x"), "z": ("m", "particle position z (up, still water at 0)"),
          "u": ("m/s", "particle velocity u"), "w": ("m/s", "particle velocity w"),
          "p": ("Pa", "pressure (gauge)"), "rho": ("kg/m3", "density"),
          "kind": ("1", "particle kind: " + ", ".join(f"{i} {k}" for i, k in enumerate(Snapshot.KINDS))),
          "pid": ("1", "particle id")}
SURFACE_FIELDS = {"x": ("m", "far-field grid point x"), "eta": ("m", "far-field surface elevation")}
_DTYPES = {"kind": "i1", "pid": "i8"}


def _group(zone_group: h5py.Group, fields: dict) -> h5py.Group:
    if "snapshots" in zone_group:
        return zone_group["snapshots"]
    g = zone_group.create_group("snapshots")
    g.attrs["fields"] = json.dumps(list(fields))
    t = g.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8", chunks=(64,))
    t.attrs["units"] = "s"
    t.attrs["long_name"] = "time of the snapshot"
    g.attrs["kinds"] = json.dumps(list(Snapshot.KINDS))
    return g


def write_snapshots(zone_group: h5py.Group, snaps: list[dict], fields: dict = FIELDS) -> None:
    """Append snapshots (dicts with t and every name of ``fields``) under ``zone_group``/snapshots."""
    if not snaps:
        return
    g = _group(zone_group, fields)
    times = g["time"]
    for s in snaps:
        k = times.shape[0]
        sg = g.create_group(f"{k:06d}")
        sg.attrs["t"] = float(s["t"])
        for name, (units, long_name) in fields.items():
            ds = sg.create_dataset(name, data=np.asarray(s[name], dtype=_DTYPES.get(name, "f8")))
            ds.attrs["units"] = units
            ds.attrs["long_name"] = long_name
        times.resize((k + 1,))
        times[k] = float(s["t"])


def trim_snapshots(zone_group: h5py.Group, t_max: float) -> None:
    """Drop the snapshots after ``t_max`` (s): a resumed run takes them again."""
    if "snapshots" not in zone_group:
        return
    g = zone_group["snapshots"]
    t = g["time"][()]
    keep = int(np.searchsorted(t, t_max + 1e-9 * max(1.0, abs(t_max)), side="right"))
    for name in [n for n in g if n.isdigit() and int(n) >= keep]:  # with any a crash left half-written
        del g[name]
    g["time"].resize((keep,))


def snapshot_times(zone_group: h5py.Group) -> np.ndarray:
    """The times (s) of the zone's complete snapshots (a group cut short by a crash is left out)."""
    if "snapshots" not in zone_group:
        return np.zeros(0)
    g = zone_group["snapshots"]
    t = np.asarray(g["time"][()], float)
    n = 0
    fields = json.loads(g.attrs.get("fields", json.dumps(list(FIELDS))))
    while n < t.size and f"{n:06d}" in g and all(f in g[f"{n:06d}"] for f in fields):
        n += 1
    return t[:n]


def read_snapshot(zone_group: h5py.Group, k: int) -> dict[str, np.ndarray | float]:
    """Snapshot ``k`` under the group (a zone's particles, or /gauges' far-field surface): t (s) and its arrays."""
    sg = zone_group["snapshots"][f"{k:06d}"]
    return {"t": float(sg.attrs["t"]), **{name: sg[name][()] for name in sg}}
