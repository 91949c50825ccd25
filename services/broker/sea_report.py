"""The irregular-sea section of the run report: Hm0, Tp and wave statistics at every far-field
gauge and at each zone centre, against the target sea, and their spectra (``spectra.png``).

The target is the scene's own sea (wavecouple.services.waves.make_wave with its Hs, Tp, γ, seed and order)
evaluated at the same x and the same times as the model, so that model and target share one
realisation: their difference is the model's error, not the sampling variability of a short
record.  Each record is taken from the sea's arrival to its end: the ramp, the travel from the
generation zone's effective source (wavecouple.services.broker.accuracy.effective_source) at the group
velocity of the frequency below which 95 % of the target's variance lies (the short components
travel slowest; timed by the peak's speed the target would hold components the model has not
yet brought), and two peak periods.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from wavecouple.services.waves.sea_state import sea_state

from .accuracy import DEFAULT_START_EXTRA_PERIODS, effective_source, group_velocity

__all__ = ["sea_state_rows", "sea_state_table", "plot_spectra", "energy_frequency"]

ARRIVAL_ENERGY = 0.95    # the window waits for the components holding this share of the variance
MIN_PERIODS = 5          # a record shorter than this many peak periods after the arrival is not analysed


def energy_frequency(*, hs: float, tp: float, gamma: float, share: float = ARRIVAL_ENERGY,
                     f_range: tuple[float, float] = (0.5, 3.0)) -> float:
    """The frequency (Hz) below which ``share`` of the JONSWAP variance over ``f_range`` × 1/Tp lies."""
    from wavecouple.services.waves import jonswap_spectrum

    f = np.linspace(f_range[0] / tp, f_range[1] / tp, 4001)
    c = np.cumsum(jonswap_spectrum(f, hs=hs, tp=tp, gamma=gamma))
    return float(np.interp(share * c[-1], c, f))


def _window(scene: dict, t: np.ndarray, x: float, theory, depth_at) -> tuple[float, float]:
    dist = max(float(x) - effective_source(scene), 0.0)
    tp = float(theory.period)
    start = float(theory.ramp) + DEFAULT_START_EXTRA_PERIODS * tp
    if dist > 0:
        w = scene.get("wave", {})
        f_hi = energy_frequency(hs=float(theory.height), tp=tp, gamma=float(w.get("gamma", 3.3)))
        start += dist / group_velocity(1.0 / f_hi, depth_at(x))
    end = float(t[-1]) if t.size else 0.0
    if end - start < MIN_PERIODS * tp:
        raise ValueError(f"record ends at {end:g} s but the sea arrives at x = {x:g} m only at {start:.1f} s: "
                         f"need {MIN_PERIODS} peak periods ({MIN_PERIODS * tp:g} s) after that")
    return start, end


def _stats(t, eta, win) -> dict | None:
    m = (t >= win[0]) & (t <= win[1]) & np.isfinite(eta)
    if m.sum() < 16:
        return None
    return sea_state(t[m], eta[m], segment_s=min(30.0, 0.5 * (win[1] - win[0])))


def sea_state_rows(series: list[tuple[str, float, np.ndarray, np.ndarray]], *, scene: dict, theory,
                   depth_at, reference: dict[float, tuple[np.ndarray, np.ndarray]] | None = None) -> list[dict]:
    """One row per (label, x, t, eta) record: the model's statistics, the target's over the same
    times, and the far-field-alone run's at the same x where ``reference`` (x → (t, eta)) has it.
    ``theory.at(x)`` gives the target wave at x; ``depth_at(x)`` the still-water depth (m)."""
    rows = []
    for label, x, t, eta in series:
        row: dict = dict(series=label, x=float(x))
        try:
            win = _window(scene, t, x, theory, depth_at)
        except ValueError as e:
            rows.append(dict(row, note=str(e)))
            continue
        row["window"] = win
        model = _stats(t, eta, win)
        if model is None:
            rows.append(dict(row, note="fewer than 16 samples with a surface in the window"))
            continue
        row["model"] = model
        wv = theory.at(float(x))
        if wv is not None:
            m = (t >= win[0]) & (t <= win[1])
            row["target"] = _stats(t[m], np.asarray(wv.eta(float(x), t[m]), float), win)
        if reference:
            near = min(reference, key=lambda xr: abs(xr - x))
            if abs(near - x) < 1e-6 + 1e-3 * max(1.0, abs(x)):
                tr, er = reference[near]
                row["alone"] = _stats(tr, er, win)
        rows.append(row)
    return rows


def _pct(a, b) -> str:
    if a is None or b is None or not np.isfinite(a) or not np.isfinite(b) or b == 0:
        return "–"
    return f"{100.0 * a / b:.1f}"


def sea_state_table(rows: list[dict]) -> list[str]:
    """The markdown table of :func:`sea_state_rows` (m, s; % of the target)."""
    out = ["| series | x (m) | window (s) | waves | Hm0 (m) | target (m) | % | far field alone % "
           "| Tp (s) | target (s) | H1/3 (m) | crest mean / max (m) | trough mean / min (m) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "model" not in r:
            continue
        m, tg, al = r["model"], r.get("target"), r.get("alone")
        w = r["window"]
        out.append(" | ".join([
            f"| {r['series']}", f"{r['x']:.3f}", f"{w[0]:.1f}–{w[1]:.1f}", str(m["waves"]),
            f"{m['Hm0']:.4f}", f"{tg['Hm0']:.4f}" if tg else "–", _pct(m["Hm0"], tg and tg["Hm0"]),
            _pct(al and al["Hm0"], tg and tg["Hm0"]) if al else "–",
            f"{m['Tp']:.3f}", f"{tg['Tp']:.3f}" if tg else "–", f"{m['H13']:.4f}",
            f"{m['crest_mean']:.4f} / {m['crest_max']:.4f}", f"{m['trough_mean']:.4f} / {m['trough_min']:.4f}"])
            + " |")
    notes = [f"- {r['series']}: {r['note']}" for r in rows if r.get("note")]
    return out + ([""] + notes if notes else [])


def plot_spectra(rows: list[dict], path: Path, *, hs: float, tp: float, gamma: float) -> Path | None:
    """S(f) of each row's model record against its target record, the far-field-alone run's and
    the JONSWAP spectrum of the scene (wavecouple.services.waves.jonswap_spectrum), one panel per row."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from wavecouple.services.waves import jonswap_spectrum

    rows = [r for r in rows if "model" in r]
    if not rows:
        return None
    fig = Figure(figsize=(9.0, 2.3 * len(rows) + 0.8))
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(rows), 1, squeeze=False, sharex=True)[:, 0]
    fmax = 3.0 / tp
    ff = np.linspace(0.2 / tp, fmax, 400)
    for ax, r in zip(axes, rows):
        m = r["model"]
        ax.plot(m["f"], m["S"], color="C0", lw=1.3, label=f"model, Hm0 {m['Hm0']:.4f} m")
        if r.get("target"):
            tg = r["target"]
            ax.plot(tg["f"], tg["S"], "k--", lw=1.0, label=f"target record, Hm0 {tg['Hm0']:.4f} m")
        if r.get("alone"):
            al = r["alone"]
            ax.plot(al["f"], al["S"], color="C1", lw=1.0, alpha=0.8, label=f"far field alone, Hm0 {al['Hm0']:.4f} m")
        ax.plot(ff, jonswap_spectrum(ff, hs=hs, tp=tp, gamma=gamma), color="0.5", lw=0.9, ls=":",
                label=f"JONSWAP Hs {hs:g} m, Tp {tp:g} s, γ {gamma:g}")
        ax.set_xlim(0.0, fmax)
        ax.set_ylabel("S (m²/Hz)")
        ax.set_title(f"{r['series']} (x = {r['x']:g} m, t = {r['window'][0]:.0f}–{r['window'][1]:.0f} s)",
                     fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("f (Hz)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path
