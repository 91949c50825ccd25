"""``wavecouple animate RUN_DIR --zone z1 --out z1.gif|z1.mp4``: a zone's particle snapshots as a film.

One frame a snapshot (``run.snapshot_every``): the fluid particles coloured by speed (one colour scale
for the whole film, so frames compare), boundary, layer and body particles, and the far field's surface.
GIF through matplotlib's Pillow writer; MP4 through its FFmpeg writer (needs ``ffmpeg`` on the PATH).
"""
from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np

from wavecouple.services.broker.snapshots import read_snapshot, snapshot_times

__all__ = ["animate_zone"]


def animate_zone(run_dir, *, zone: str, out, fps: float = 5.0) -> Path:
    """Write the film of ``zone``'s snapshots to ``out`` (.gif or .mp4); returns its path.  Raises ValueError
    (no such zone, no snapshots, another suffix) or RuntimeError (MP4 without ffmpeg)."""
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(out)
    if out.suffix not in (".gif", ".mp4"):
        raise ValueError(f"--out {out}: the film is .gif or .mp4")
    if out.suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise RuntimeError("--out .mp4 needs ffmpeg on the PATH; write a .gif instead")
    src = Path(run_dir)
    src = src / "results.h5" if src.is_dir() else src
    with h5py.File(src, "r", locking=False) as f:
        zones = list(f["zones"]) if "zones" in f else []
        if zone not in zones:
            raise ValueError(f"--zone {zone!r}: {src} has zones {zones}")
        zg = f["zones"][zone]
        frames = [read_snapshot(zg, k) for k in range(snapshot_times(zg).size)]
        surf = [read_snapshot(f["gauges"], k) for k in range(snapshot_times(f["gauges"]).size)]
    if not frames:
        raise ValueError(f"zone {zone} of {src} has no snapshots: run with run.snapshot_every > 0")
    fluid = [s["kind"] == 0 for s in frames]
    vmax = max(float(np.hypot(s["u"], s["w"])[m].max(initial=0.0)) for s, m in zip(frames, fluid)) or 1.0
    fig = Figure(figsize=(10.0, 3.6))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    moving = frames[0]["kind"] != 1
    x0, x1 = float(frames[0]["x"][moving].min()), float(frames[0]["x"][moving].max())
    ztop = max(float(np.max(s["z"][m], initial=0.0)) for s, m in zip(frames, fluid))
    ax.set_xlim(x0 - 0.04 * (x1 - x0), x1 + 0.04 * (x1 - x0))
    ax.set_ylim(float(frames[0]["z"].min()), ztop + 0.15 * (ztop - float(frames[0]["z"].min())))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    sc = ax.scatter([], [], c=[], s=2, lw=0, cmap="viridis", vmin=0.0, vmax=vmax)
    fig.colorbar(sc, ax=ax, pad=0.01).set_label("speed |u| (m/s)")
    solid = ax.scatter([], [], s=2, lw=0, color="0.4")
    (line,) = ax.plot([], [], color="C1", lw=1.0, label="far field η")
    ax.legend(loc="lower left", fontsize=8)
    by_t = {round(s["t"], 9): s for s in surf}

    def draw(k):
        s = frames[k]
        m = fluid[k]
        sc.set_offsets(np.column_stack([s["x"][m], s["z"][m]]))
        sc.set_array(np.hypot(s["u"], s["w"])[m])
        solid.set_offsets(np.column_stack([s["x"][~m], s["z"][~m]]))
        ff = by_t.get(round(s["t"], 9))
        if ff is not None:
            line.set_data(ff["x"], ff["eta"])
        ax.set_title(f"zone {zone}, t = {s['t']:.2f} s")
        return sc, solid, line

    draw(0)  # the title and artists in place before the layout is fixed
    fig.tight_layout()
    anim = FuncAnimation(fig, draw, frames=len(frames), blit=False)
    writer = PillowWriter(fps=fps) if out.suffix == ".gif" else FFMpegWriter(fps=fps)
    out.parent.mkdir(parents=True, exist_ok=True)
    anim.save(out, writer=writer, dpi=100)
    return out
