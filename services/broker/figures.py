"""The report's figure helpers and the zone figure from a particle snapshot (the paper's Fig. 3).

Drawn with matplotlib's Agg canvas (no pyplot, no global backend).
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from .reading import ZoneData

__all__ = ["figure", "save", "surface_mask", "plot_zone_particles"]


def figure(nrows: int, height: float = 2.2, width: float = 9.0, *, sharex: bool = True, ratios=None):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, max(2.5, height * nrows + 0.6)))
    FigureCanvasAgg(fig)
    kw = {"gridspec_kw": {"height_ratios": ratios}} if ratios else {}
    axes = fig.subplots(nrows, 1, squeeze=False, sharex=sharex, **kw)[:, 0]
    return fig, axes


def save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def surface_mask(eta: np.ndarray, depth: float | None, dp: float | None, *, x=None, ends=None) -> np.ndarray:
    """η_SPH with the gauges that found no surface set to NaN: a reading within 3 dp of the bed is the
    gauge's start height (it walks up from 2h above the bed), and a gauge within the kernel's support
    2h of a zone end (``x``, ``ends``) sums a kernel partly outside the fluid, so it reads low."""
    from wavecouple.services.coupling.interface import smoothing_length

    eta = np.array(eta, dtype=float)
    if depth is not None and dp:
        eta[eta < -float(depth) + 3.0 * float(dp)] = np.nan
    if x is not None and ends and dp:
        r = 2.0 * smoothing_length(float(dp))
        x = np.asarray(x, float)
        eta[..., (x < ends[0] + r) | (x > ends[1] - r)] = np.nan
    return eta


def _limits(curves: list[np.ndarray], floor: float = 2e-3) -> tuple[float, float] | None:
    vals = np.concatenate([np.ravel(c)[np.isfinite(np.ravel(c))] for c in curves if c is not None] or [np.zeros(0)])
    if vals.size == 0:
        return None
    lo, hi = float(vals.min()), float(vals.max())
    pad = max(0.15 * (hi - lo), floor)
    return lo - pad, hi + pad


def plot_zone_particles(z: ZoneData, *, extent, relaxation: list[tuple[float, float]], depth: float | None,
                        dp: float | None, theory: Callable[[np.ndarray, float], np.ndarray] | None,
                        theory_label: str, path: Path, colour: str = "speed") -> Path | None:
    """Top: every particle of the zone's last snapshot, fluid coloured by ``colour`` (``speed``, m/s, or
    ``pressure``, Pa; colour bar), boundary, layer and body particles in grey, orange and black, the far
    field's η over the zone, the relaxation zones shaded (``extent``: the zone's x0, x1, m).  Bottom: the surface at the same time, to its
    own scale: η_SPH (gauges that found no surface masked), the returned η, the far-field η and the
    theory (``theory(x, t)``, NaN where its wave has not arrived)."""
    s = z.snapshot
    if s is None or z.time.size == 0:
        return None
    t = float(s["t"])
    i = int(np.argmin(np.abs(z.time - t)))
    near = abs(float(z.time[i]) - t) <= 1e-6 * max(1.0, t)
    fig, (ax, bx) = figure(2, height=2.6, width=10.0, ratios=[1.6, 1.0])
    kind = np.asarray(s["kind"])
    fl = kind == 0
    val = np.hypot(s["u"], s["w"]) if colour == "speed" else np.asarray(s["p"])
    size = 2.0 if fl.sum() < 20000 else 0.6
    sc = ax.scatter(s["x"][fl], s["z"][fl], c=val[fl], s=size, lw=0, cmap="viridis", zorder=2)
    cb = fig.colorbar(sc, cax=ax.inset_axes([1.005, 0.0, 0.012, 1.0]))  # inset: both panels keep one width
    cb.set_label("speed |u| (m/s)" if colour == "speed" else "pressure (Pa)")
    for code, c, label in ((1, "0.55", "boundary"), (2, "C1", "coupling layers"), (3, "k", "body")):
        m = kind == code
        if m.any():
            ax.scatter(s["x"][m], s["z"][m], s=size, lw=0, color=c, label=label, zorder=3)
    eta_sph = surface_mask(z.eta_sph[i], depth, dp, x=z.x, ends=extent) if (near and z.eta_sph is not None) else None
    moving = kind != 1  # fluid, layers and bodies: the zone proper (the bed runs on beyond it)
    if moving.any():
        lo, hi = float(s["x"][moving].min()), float(s["x"][moving].max())
        ax.set_xlim(lo - 0.04 * (hi - lo), hi + 0.04 * (hi - lo))
    curves = []
    for a in (ax, bx):
        for x0, x1 in relaxation:
            a.axvspan(x0, x1, color="C3", alpha=0.08, zorder=0)
    if near and z.eta_ff is not None:
        ax.plot(z.x, z.eta_ff[i], color="C1", lw=1.0, label="far field η", zorder=4)
        bx.plot(z.x, z.eta_ff[i], color="C1", lw=1.2, label="far field η", zorder=3)
        curves.append(z.eta_ff[i])
    if eta_sph is not None:
        bx.plot(z.x, eta_sph, "o", ms=3, color="C0", label="η_SPH", zorder=4)
        curves.append(eta_sph)
    if near and z.eta is not None:
        bx.plot(z.x, z.eta[i], color="C2", lw=1.5, label="η returned (relaxed, filtered)", zorder=5)
        curves.append(z.eta[i])
    if theory is not None:
        xx = np.linspace(float(z.x[0]), float(z.x[-1]), 400)
        th = np.asarray(theory(xx, t), float)
        if np.isfinite(th).any():
            bx.plot(xx, th, "k--", lw=0.9, label=theory_label, zorder=2)
            curves.append(th)
    lim = _limits(curves)
    if lim:
        bx.set_ylim(*lim)
    ax.set_title(f"Zone {z.name}: particles at t = {t:g} s (shaded: relaxation zones)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="lower left", fontsize=7, ncol=4, framealpha=0.9, markerscale=4)
    bx.set_title("surface at the same time" + ("" if near else " (no step stored at the snapshot's time)"))
    bx.set_xlabel("x (m)")
    bx.set_ylabel("η (m)")
    bx.grid(alpha=0.3)
    if curves:
        bx.legend(loc="lower left", fontsize=7, ncol=4, framealpha=0.9)
    return save(fig, path)
