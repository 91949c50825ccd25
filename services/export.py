"""``wavecouple export RUN_DIR --to vtu|vtkhdf --out DIR``: a run's snapshots as files ParaView opens.

For every snapshot time (``run.snapshot_every``): each zone's particles (``<zone>_<k>.<ext>``: vertex
cells; point data ``velocity`` (u, 0, w) m/s, ``pressure`` Pa, ``density`` kg/m³, ``kind`` 0 fluid,
1 boundary, 2 layer, 3 body, ``pid``), the far field's surface (``farfield_<k>.<ext>``: a polyline
(x, 0, η) of line cells) and each body's outline (``<zone>_body<i>_<k>.<ext>``: a closed polyline, the convex hull
of the body's boundary particles; every body shape a scene takes is convex), plus one ``.pvd`` time
collection per series for VTU.  Points are (x, 0, z): the flume's plane is x–z, as DualSPHysics writes
a 2-D case.  VTU is written with meshio (the ``export`` extra); VTKHDF with h5py, which ParaView
(5.11 and later) reads natively, and ParaView groups the numbered files into a time series.
"""
from __future__ import annotations

import json
from pathlib import Path
from xml.sax.saxutils import quoteattr

import h5py
import numpy as np

from wavecouple.services.broker.snapshots import read_snapshot, snapshot_times

__all__ = ["export_run", "FORMATS"]

FORMATS = ("vtu", "vtkhdf")
VTK_VERTEX, VTK_LINE = 1, 3


def _segments(order: np.ndarray) -> np.ndarray:
    """Line cells joining the points in ``order`` one after the other: a polyline."""
    return np.column_stack([order[:-1], order[1:]])


def _points(x, z) -> np.ndarray:
    return np.column_stack([np.asarray(x, float), np.zeros(len(x)), np.asarray(z, float)])


def _write_vtu(path: Path, pts: np.ndarray, cell: str, conn: np.ndarray, point_data: dict) -> None:
    import meshio

    meshio.write(path, meshio.Mesh(pts, [(cell, conn)], point_data=point_data), file_format="vtu", binary=True)


def _write_vtkhdf(path: Path, pts: np.ndarray, cell: str, conn: np.ndarray, point_data: dict) -> None:
    """VTKHDF 2.x UnstructuredGrid (the layout ParaView's reader documents)."""
    conn = np.asarray(conn, dtype=np.int64)
    ncell, per = conn.shape
    with h5py.File(path, "w") as f:
        g = f.create_group("VTKHDF")
        g.attrs.create("Version", np.array([2, 1], dtype=np.int64))
        g.attrs.create("Type", np.bytes_("UnstructuredGrid"))
        g.create_dataset("NumberOfPoints", data=np.array([len(pts)], np.int64))
        g.create_dataset("NumberOfCells", data=np.array([ncell], np.int64))
        g.create_dataset("NumberOfConnectivityIds", data=np.array([conn.size], np.int64))
        g.create_dataset("Points", data=pts)
        g.create_dataset("Connectivity", data=conn.ravel())
        g.create_dataset("Offsets", data=np.arange(0, conn.size + 1, per, dtype=np.int64))
        g.create_dataset("Types", data=np.full(ncell, VTK_VERTEX if cell == "vertex" else VTK_LINE, np.uint8))
        pd = g.create_group("PointData")
        for k, v in point_data.items():
            pd.create_dataset(k, data=v)


def _pvd(path: Path, entries: list[tuple[float, str]]) -> None:
    rows = "\n".join(f'    <DataSet timestep="{float(t)!r}" part="0" file={quoteattr(name)}/>' for t, name in entries)
    path.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                    f"{rows}\n  </Collection>\n</VTKFile>\n")


def _outline(x: np.ndarray, z: np.ndarray) -> np.ndarray | None:
    """The closed convex hull of points (x, z), counter-clockwise, first point repeated; None if degenerate."""
    from scipy.spatial import ConvexHull, QhullError

    if x.size < 3:
        return None
    try:
        v = ConvexHull(np.column_stack([x, z])).vertices
    except QhullError:
        return None
    return np.append(v, v[0])


def export_run(run_dir, *, to: str = "vtu", out) -> list[Path]:
    """Write every snapshot of the run in ``run_dir`` (its folder or results.h5) under ``out``; returns the
    files written.  Raises ValueError (bad format, no snapshots) or ImportError (VTU without meshio)."""
    if to not in FORMATS:
        raise ValueError(f"--to {to!r}: choose one of {', '.join(FORMATS)}")
    if to == "vtu":
        import meshio  # noqa: F401 - fails before anything is written
    src = Path(run_dir)
    src = src / "results.h5" if src.is_dir() else src
    out = Path(out)
    write = _write_vtu if to == "vtu" else _write_vtkhdf
    written: list[Path] = []
    series: dict[str, list[tuple[float, str]]] = {}

    def emit(stem: str, k: int, t: float, pts, cell, conn, data) -> None:
        p = out / f"{stem}_{k:06d}.{to}"
        write(p, pts, cell, conn, data)
        written.append(p)
        series.setdefault(stem, []).append((t, p.name))

    with h5py.File(src, "r", locking=False) as f:
        zones = dict(f["zones"].items()) if "zones" in f else {}
        if "case" in f:  # a stand-alone SPH case (wavecouple case): one zone
            zones["case"] = f["case"]
        ff = f["gauges"] if "gauges" in f else None
        if not any(snapshot_times(zg).size for zg in zones.values()) and not (ff and snapshot_times(ff).size):
            raise ValueError(f"{src} holds no snapshots: run the scene with run.snapshot_every > 0 "
                             "(e.g. --set run.snapshot_every=1.0)")
        out.mkdir(parents=True, exist_ok=True)
        for k, t in enumerate(snapshot_times(ff) if ff is not None else ()):
            s = read_snapshot(ff, k)
            emit("farfield", k, t, _points(s["x"], s["eta"]), "line", _segments(np.arange(len(s["x"]))),
                 {"eta": np.asarray(s["eta"], float)})
        for name, zg in zones.items():
            ztime = zg["time"][()] if isinstance(zg.get("time"), h5py.Dataset) else np.zeros(0)
            bodies = [zg["bodies"][b]["position"][()] for b in sorted(zg["bodies"], key=int)] if "bodies" in zg else []
            for k, t in enumerate(snapshot_times(zg)):
                s = read_snapshot(zg, k)
                n = len(s["x"])
                vel = np.column_stack([s["u"], np.zeros(n), s["w"]])
                emit(name, k, t, _points(s["x"], s["z"]), "vertex", np.arange(n)[:, None],
                     {"velocity": vel, "pressure": np.asarray(s["p"], float), "density": np.asarray(s["rho"], float),
                      "kind": np.asarray(s["kind"], np.int32), "pid": np.asarray(s["pid"], np.int64)})
                on = np.flatnonzero(np.asarray(s["kind"]) == 3)
                if not (bodies and on.size and ztime.size):
                    continue
                i = int(np.argmin(np.abs(ztime - t)))  # the bodies' centres at the snapshot: the particles' owner
                centres = np.array([b[min(i, len(b) - 1), :2] for b in bodies])
                owner = np.argmin(np.hypot(s["x"][on, None] - centres[None, :, 0],
                                           s["z"][on, None] - centres[None, :, 1]), axis=1)
                for b in range(len(bodies)):
                    sel = on[owner == b]
                    loop = _outline(s["x"][sel], s["z"][sel])
                    if loop is not None:
                        emit(f"{name}_body{b}", k, t, _points(s["x"][sel], s["z"][sel]), "line", _segments(loop), {})
    if to == "vtu":
        for stem, entries in series.items():
            p = out / f"{stem}.pvd"
            _pvd(p, entries)
            written.append(p)
    (out / "export.json").write_text(json.dumps({"source": str(src), "format": to,
                                                 "series": {k: len(v) for k, v in series.items()}}, indent=1))
    return written
