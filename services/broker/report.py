"""The run report: ``report.md`` and PNG plots next to ``results.h5`` (docs/architecture.md).

:func:`write_report` reads a run folder's ``results.h5`` and writes

* ``report.md`` – status, wall time, scene; the crest/trough accuracy table in the
  form of the paper's Table III (acc %, eq. 12; acc_h, eq. 13) for the zone-centre
  SPH surface and the far-field gauge nearest each zone centre; every gauge
  against the theory and against the far-field-alone run; zone diagnostics;
* ``report.json`` – the same accuracy rows, machine readable;
* ``gauges.png`` – η at each gauge against the wave theory and the far-field-alone
  run (the paper's Fig. 8);
* ``zone_<name>_centre.png`` – η_SPH and the returned η at the zone centre against theory;
* ``zone_<name>_surface.png`` – the zone surface at the last step: η_SPH, the relaxed
  and filtered η, the far-field η when stored (``/zones/<name>/eta_ff``), the
  theory, particles when a snapshot is stored (the paper's Fig. 3);
* ``zone_<name>_bodies.png`` – body motion, when the zone has bodies.

It never raises on a run that failed part-way: whatever steps were written are
used, and what is missing is listed under "Notes".  The far-field-alone run is
``reference`` or, if not given, ``out_dir/reference/results.h5`` when it exists.
Plots are drawn with matplotlib's Agg canvas (no pyplot, no global backend).
"""

from __future__ import annotations

import json
import math
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from .accuracy import acc_h, acc_percent, crest_trough, steady_window
from .figures import figure, plot_zone_particles, save, surface_mask
from .reading import RunData, ZoneData, open_results
from wavecouple.services.coupling.interface import relax_weights, smoothing_length

__all__ = ["write_report"]


# --------------------------------------------------------------------------- scene helpers


def _depth_at(scene: dict, x: float) -> float | None:
    fl = scene.get("flume", {})
    if fl.get("depth") is not None:
        return float(fl["depth"])
    pts = fl.get("bathymetry")
    if pts:
        xs = [float(p[0]) for p in pts]
        ds = [float(p[1]) for p in pts]
        return float(np.interp(x, xs, ds))
    return None


def _zone_scene(scene: dict, name: str) -> dict:
    for z in scene.get("zones", []) or []:
        if z.get("name") == name:
            return z
    return {}


def _make_wave(**kw):
    """The wave theory (wavecouple.services.waves.make_wave); a seam for tests."""
    from wavecouple.services.waves import make_wave
    return make_wave(**kw)


class _Theory:
    """Wave theory per depth, created lazily; None (with a note) when unavailable."""

    def __init__(self, scene: dict, notes: list[str]):
        self.scene = scene
        self.notes = notes
        self.cache: dict[float, Any] = {}
        self.failed = False
        w = scene.get("wave", {})
        self.theory = w.get("theory")
        self.height = w.get("height")
        self.period = w.get("period")
        self.ramp = float(w.get("ramp", 0.0) or 0.0)

    def at(self, x: float):
        if self.failed or self.theory is None or self.height is None or self.period is None:
            return None
        d = _depth_at(self.scene, x)
        if d is None:
            return None
        if d not in self.cache:
            w = self.scene.get("wave", {})
            sea = {k: w[k] for k in ("seed", "gamma", "order") if k in w} if self.theory == "jonswap" else {}
            try:
                self.cache[d] = _make_wave(theory=self.theory, height=float(self.height),
                                           period=float(self.period), depth=d, **sea)
            except Exception as e:  # noqa: BLE001 - wavecouple.services.waves may be missing or fail
                self.notes.append(f"wave theory {self.theory!r} unavailable ({type(e).__name__}: {e}); "
                                  "no theory curves or theory columns")
                self.failed = True
                return None
        return self.cache[d]

    def extremes(self, x: float) -> tuple[float, float] | None:
        """The theory's crest and trough (m from SWL) at x, None when it has none."""
        wv = self.at(x)
        if wv is None:
            return None
        c, t = getattr(wv, "crest", None), getattr(wv, "trough", None)
        if c is None or t is None:
            return None
        return float(c), float(t)


def _window(scene: dict, theory: _Theory, t: np.ndarray, x: float) -> tuple[tuple[float, float] | None, str]:
    if theory.period is None or t.size < 2:
        return None, "no period or too few steps"
    gen = (scene.get("farfield", {}) or {}).get("generation")
    edge = float(gen[1]) if gen else 0.0
    dist = max(float(x) - edge, 0.0)
    try:
        return steady_window(t, float(theory.period), theory.ramp, distance=dist,
                             depth=_depth_at(scene, x) if dist > 0 else None), ""
    except ValueError as e:
        return None, str(e)


def _theory_curve(scene: dict, theory: _Theory, x_ref: float):
    """The theory's η(x, t) at the depth of ``x_ref``, NaN before its full-height wave has arrived
    (the start-up ramp, then the travel from the generation zone at the linear group velocity)."""
    wv = theory.at(x_ref)
    if wv is None:
        return None
    from .accuracy import group_velocity

    gen = (scene.get("farfield", {}) or {}).get("generation")
    edge = float(gen[1]) if gen else 0.0
    depth = _depth_at(scene, x_ref)
    cg = group_velocity(float(theory.period), depth) if depth else np.inf

    def eta(x, t):
        x, t = np.broadcast_arrays(np.asarray(x, float), np.asarray(t, float))
        out = np.array(wv.eta(x, t), dtype=float, copy=True)
        out[t < theory.ramp + np.maximum(x - edge, 0.0) / cg] = np.nan
        return out

    return eta


# --------------------------------------------------------------------------- accuracy rows


def _row(label: str, x: float, t: np.ndarray, eta: np.ndarray, scene: dict, theory: _Theory,
         dp: float | None) -> dict[str, Any]:
    row: dict[str, Any] = {"series": label, "x": float(x)}
    win, why = _window(scene, theory, t, x)
    row["window"] = win
    if win is None:
        row["note"] = why
        return row
    c, tr, n = crest_trough(t, eta, float(theory.period), window=win)
    row.update(crest=c, trough=tr, n_waves=n)
    ct = theory.extremes(x)
    if ct is not None and n > 0:
        row.update(crest_theory=ct[0], trough_theory=ct[1],
                   crest_acc=float(acc_percent(c, ct[0])), trough_acc=float(acc_percent(tr, ct[1])))
        if dp:
            row.update(crest_acc_h=float(acc_h(c, ct[0], dp)), trough_acc_h=float(acc_h(tr, ct[1], dp)))
    return row


def _fmt(v, spec: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return format(v, spec)


def _table(rows: list[dict]) -> list[str]:
    out = ["| series | x (m) | window (s) | waves | crest (m) | theory (m) | acc % | acc_h "
           "| trough (m) | theory (m) | acc % | acc_h |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        w = r.get("window")
        ws = f"{w[0]:.2f}–{w[1]:.2f}" if w else "n/a"
        out.append(" | ".join([
            f"| {r['series']}", f"{r['x']:.3f}", ws, str(r.get("n_waves", 0)),
            _fmt(r.get("crest"), ".5f"), _fmt(r.get("crest_theory"), ".5f"), _fmt(r.get("crest_acc"), ".1f"),
            _fmt(r.get("crest_acc_h"), ".3f"),
            _fmt(r.get("trough"), ".5f"), _fmt(r.get("trough_theory"), ".5f"), _fmt(r.get("trough_acc"), ".1f"),
            _fmt(r.get("trough_acc_h"), ".3f")]) + " |")
    notes = [f"- {r['series']}: {r['note']}" for r in rows if r.get("note")]
    return out + ([""] + notes if notes else [])


# --------------------------------------------------------------------------- plots


def _plot_gauges(run: RunData, ref: RunData | None, theory: _Theory, path: Path) -> Path | None:
    """Left: the whole record; right: the steady window (the paper's Fig. 8 view)."""
    if run.gauge_x.size == 0 or run.gauge_time.size == 0:
        return None
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    ng = run.gauge_x.size
    fig = Figure(figsize=(12.0, max(2.8, 2.2 * ng + 0.6)))
    FigureCanvasAgg(fig)
    axes = fig.subplots(ng, 2, squeeze=False, sharex="col", gridspec_kw={"width_ratios": [1.6, 1.0]})
    t = run.gauge_time
    for j, xg in enumerate(run.gauge_x):
        wv = _theory_curve(run.scene, theory, float(xg))
        win, _ = _window(run.scene, theory, t, float(xg))
        for col, ax in enumerate(axes[j]):
            ax.plot(t, run.gauge_eta[:, j], color="C0", lw=1.2, label="coupled model")
            if ref is not None and ref.gauge_x.size and ref.gauge_time.size:
                jr = int(np.argmin(np.abs(ref.gauge_x - xg)))
                ax.plot(ref.gauge_time, ref.gauge_eta[:, jr], color="C1", lw=1.0, label="far field alone")
            if wv is not None:
                tt = np.linspace(t[0], t[-1], max(2000, 20 * t.size))
                try:
                    ax.plot(tt, wv(float(xg), tt), "k--", lw=0.9, label=f"theory ({theory.theory})")
                except Exception:  # noqa: BLE001
                    pass
            if win and col == 0:
                ax.axvspan(*win, color="C2", alpha=0.12, zorder=0, label="steady window")
            if win and col == 1:
                ax.set_xlim(*win)
            ax.grid(alpha=0.3)
        axes[j, 0].set_ylabel(f"η (m)\nx = {xg:g} m")
    axes[0, 0].legend(loc="upper left", fontsize=8, ncol=3)
    axes[0, 0].set_title("Surface elevation at the gauges (shaded: steady window)")
    axes[0, 1].set_title("Steady window")
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    return save(fig, path)


def _plot_zone_centre(z: ZoneData, ic: int, run: RunData, theory: _Theory, path: Path) -> Path | None:
    if z.time.size == 0 or (z.eta_sph is None and z.eta is None):
        return None
    fig, axes = figure(1, height=3.0)
    ax = axes[0]
    xc = float(z.x[ic])
    if z.eta_sph is not None:
        dp = _zone_scene(run.scene, z.name).get("dp")
        ax.plot(z.time, surface_mask(z.eta_sph[:, ic], _depth_at(run.scene, xc), dp), color="C0", lw=1.2,
                label="η_SPH (raw)")
    if z.eta is not None:
        ax.plot(z.time, z.eta[:, ic], color="C2", lw=0.9, label="η returned (relaxed, filtered)")
    wv = _theory_curve(run.scene, theory, xc)
    if wv is not None:
        tt = np.linspace(z.time[0], z.time[-1], max(2000, 20 * z.time.size))
        try:
            ax.plot(tt, wv(xc, tt), "k--", lw=0.9, label=f"theory ({theory.theory})")
        except Exception:  # noqa: BLE001
            pass
    win, _ = _window(run.scene, theory, z.time, xc)
    if win:
        ax.axvspan(*win, color="C2", alpha=0.12, zorder=0, label="steady window")
    ax.set_title(f"Zone {z.name}: surface at the zone centre x = {xc:g} m")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("η (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8, ncol=3)
    return save(fig, path)


def _plot_zone_surface(z: ZoneData, zs: dict, scene: dict, theory: _Theory, path: Path) -> Path | None:
    """The paper's Fig. 3 from the zone's last particle snapshot; None without one."""
    x0x1, L = zs.get("x"), zs.get("relaxation")
    relax = [(x0x1[0], x0x1[0] + L), (x0x1[1] - L, x0x1[1])] if (x0x1 and L) else []
    xm = float(z.x[z.x.size // 2]) if z.x.size else 0.0
    return plot_zone_particles(z, extent=x0x1, relaxation=relax, depth=_depth_at(scene, xm), dp=zs.get("dp"),
                               theory=_theory_curve(scene, theory, xm), theory_label=f"theory ({theory.theory})",
                               path=path)


def _plot_bodies(z: ZoneData, path: Path) -> Path | None:
    if not z.bodies:
        return None
    fig, axes = figure(3)
    labels = ("surge x − x₀ (m)", "heave z − z₀ (m)", "rotation (rad)")
    for bi, p in sorted(z.bodies.items()):
        t = z.time[:p.shape[0]] if z.time.size >= p.shape[0] else np.arange(p.shape[0], dtype=float)
        for c in range(min(3, p.shape[1])):
            axes[c].plot(t, p[:, c] - p[0, c], lw=1.1, label=f"body {bi}")
    for ax, lab in zip(axes, labels):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"Zone {z.name}: body motion")
    axes[-1].set_xlabel("t (s)")
    return save(fig, path)


# --------------------------------------------------------------------------- the irregular sea


def _sea_section(run: RunData, ref: RunData | None, theory: _Theory, scene: dict, out_dir: Path,
                 figures: list) -> list[str]:
    """The sea-state section (wavecouple.services.broker.sea_report) for a jonswap scene."""
    from .sea_report import plot_spectra, sea_state_rows, sea_state_table

    series = [("far-field gauge", float(x), run.gauge_time, run.gauge_eta[:, j]) for j, x in enumerate(run.gauge_x)]
    for name, z in run.zones.items():
        zs = _zone_scene(scene, name)
        if z.eta_sph is None or z.x.size == 0 or not zs.get("x"):
            continue
        ic = int(np.argmin(np.abs(z.x - 0.5 * (zs["x"][0] + zs["x"][1]))))
        series.append((f"{name}: SPH surface, zone centre", float(z.x[ic]), z.time, z.eta_sph[:, ic]))
    refs = None
    if ref is not None:
        refs = {float(x): (ref.gauge_time, ref.gauge_eta[:, j]) for j, x in enumerate(ref.gauge_x)}
    rows = sea_state_rows(series, scene=scene, theory=theory, depth_at=lambda x: _depth_at(scene, x), reference=refs)
    out = ["## Sea state (irregular)", "",
           "Each record from the sea's arrival (ramp + 2 Tp + the travel from the generation zone's effective source "
           "at the group velocity of the frequency below which 95 % of the variance lies) to its end; the target is "
           "the scene's sea (same seed, γ, order) at the same x and times, so model and target share one "
           "realisation. Hm0 = 4·std(η); Tp from the Welch spectrum; wave heights, crests and troughs by zero "
           "down-crossing about the record's mean.", ""] + sea_state_table(rows) + [""]
    w = scene.get("wave", {})
    p = plot_spectra(rows, out_dir / "spectra.png", hs=float(w.get("height")), tp=float(w.get("period")),
                     gamma=float(w.get("gamma", 3.3)))
    if p:
        figures.append(("Spectra at the gauges and zone centres", p))
        out += ["![spectra](spectra.png)", ""]
    return out


# --------------------------------------------------------------------------- the report


def write_report(out_dir: Path, *, reference: Path | None = None) -> Path:
    """Write ``out_dir/report.md`` (+ ``report.json`` and PNGs) from ``out_dir/results.h5``.

    ``reference``: the results.h5 of a far-field-alone run (coupling mode ``none``)
    of the same scene; default ``out_dir/reference/results.h5`` if it exists.
    Returns the path of report.md.  Never raises on missing or partial data.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    run = open_results(out_dir / "results.h5")
    notes = run.notes
    if reference is None and (out_dir / "reference" / "results.h5").exists():
        reference = out_dir / "reference" / "results.h5"
    ref = None
    if reference is not None:
        ref = open_results(Path(reference))
        notes.extend(f"reference: {n}" for n in ref.notes)
        if ref.gauge_x.size == 0:
            ref = None
    scene = run.scene
    theory = _Theory(scene, notes)
    if theory.theory == "jonswap":
        notes.append("irregular sea (jonswap): the Table III crest/trough rows show model values; the sea-state "
                     "section compares Hm0, Tp and the spectra with the target sea")

    figures: list[tuple[str, Path]] = []
    rows: list[dict] = []
    zone_sections: list[str] = []
    gauge_rows: list[str] = []
    gauge_notes: list[str] = []

    def guard(what: str, fn, *a):
        try:
            return fn(*a)
        except Exception as e:  # noqa: BLE001 - a plot or table must never stop the report
            notes.append(f"{what}: failed ({type(e).__name__}: {e})")
            notes.append("```\n" + traceback.format_exc(limit=3).strip() + "\n```")
            return None

    p = guard("gauge plot", _plot_gauges, run, ref, theory, out_dir / "gauges.png")
    if p:
        figures.append(("Surface elevation at the gauges (Fig. 8)", p))

    for name, z in run.zones.items():
        zs = _zone_scene(scene, name)
        dp = zs.get("dp")
        x0x1 = zs.get("x") or ([float(z.x[0]), float(z.x[-1])] if z.x.size else None)
        sec = [f"### Zone `{name}`", ""]
        if x0x1:
            sec.append(f"- extent {x0x1[0]:g}–{x0x1[1]:g} m, dp = {_fmt(dp, 'g')} m "
                       f"(h = {_fmt(smoothing_length(dp) if dp else None, '.4f')} m), "
                       f"relaxation L = {_fmt(zs.get('relaxation'), 'g')} m")
        for k in ("particles", "substeps", "compute_s"):
            if k in z.attrs:
                sec.append(f"- {k}: {z.attrs[k]}")
        sec.append(f"- steps written: {z.time.size}" + (f" (t = {z.time[0]:g}–{z.time[-1]:g} s)" if z.time.size else ""))
        xc = 0.5 * (x0x1[0] + x0x1[1]) if x0x1 else 0.0
        if z.time.size == 0 or z.x.size == 0:
            notes.append(f"zone {name}: no finished steps in results.h5")
        else:
            ic = int(np.argmin(np.abs(z.x - xc)))
            if z.eta_sph is not None:
                r = guard(f"zone {name} η_SPH accuracy", _row, f"{name}: SPH surface η_SPH, zone centre",
                          float(z.x[ic]), z.time, z.eta_sph[:, ic], scene, theory, dp)
                if r:
                    rows.append(dict(r, kind="zone", zone=name))
            if z.eta is not None:
                r = guard(f"zone {name} η accuracy", _row, f"{name}: returned η (relaxed, filtered), zone centre",
                          float(z.x[ic]), z.time, z.eta[:, ic], scene, theory, dp)
                if r:
                    rows.append(dict(r, kind="zone", zone=name))
            if run.gauge_x.size and run.gauge_time.size:
                jg = int(np.argmin(np.abs(run.gauge_x - xc)))
                r = guard(f"zone {name} gauge accuracy", _row,
                          f"{name}: far-field gauge nearest the zone centre", float(run.gauge_x[jg]),
                          run.gauge_time, run.gauge_eta[:, jg], scene, theory, dp)
                if r:
                    rows.append(dict(r, kind="zone", zone=name))
                if ref is not None:
                    jr = int(np.argmin(np.abs(ref.gauge_x - run.gauge_x[jg])))
                    r = guard(f"zone {name} reference accuracy", _row,
                              f"{name}: far field alone, same gauge", float(ref.gauge_x[jr]),
                              ref.gauge_time, ref.gauge_eta[:, jr], scene, theory, dp)
                    if r:
                        rows.append(dict(r, kind="zone", zone=name))
            p = guard(f"zone {name} centre plot", _plot_zone_centre, z, ic, run, theory,
                      out_dir / f"zone_{name}_centre.png")
            if p:
                figures.append((f"Zone {name}: surface at the zone centre", p))
                sec.append(f"\n![zone {name} centre]({p.name})")
            p = guard(f"zone {name} particle plot", _plot_zone_surface, z, zs, scene, theory,
                      out_dir / f"zone_{name}_surface.png")
            if p:
                figures.append((f"Zone {name}: particles and surface (Fig. 3)", p))
                sec.append(f"\n![zone {name} particles]({p.name})")
            if z.snapshot is None:
                notes.append(f"zone {name}: no particle snapshot (set run.snapshot_every to draw the particles)")
            if z.eta_sph is not None and z.eta is not None and x0x1 and zs.get("relaxation") is not None:
                w = relax_weights(z.x, x0x1[0], x0x1[1], float(zs["relaxation"]))
                inner = w >= 1.0
                if np.any(inner):
                    d = float(np.max(np.abs(z.eta[-1, inner] - z.eta_sph[-1, inner])))
                    sec.append(f"- last step, outside the relaxation zones: max |η − η_SPH| = {d:.2e} m "
                               "(filtering, and any other difference between the raw and the returned surface)")
        p = guard(f"zone {name} body plot", _plot_bodies, z, out_dir / f"zone_{name}_bodies.png")
        if p:
            figures.append((f"Zone {name}: body motion", p))
            sec.append(f"\n![zone {name} bodies]({p.name})")
            for bi, pos in sorted(z.bodies.items()):
                win, _ = _window(scene, theory, z.time[:pos.shape[0]], xc)
                tb = z.time[:pos.shape[0]]
                if win and tb.size == pos.shape[0]:
                    m = (tb >= win[0]) & (tb <= win[1])
                    if np.any(m):
                        amp = 0.5 * (pos[m, 1].max() - pos[m, 1].min())
                        sec.append(f"- body {bi}: heave amplitude over the steady window {amp:.5f} m, "
                                   f"mean z {pos[m, 1].mean():.5f} m")
        zone_sections.extend(sec + [""])

    # every gauge against theory and the far-field-alone run
    H = theory.height

    def gauge_row(j: int, xg: float):
        r = _row(f"gauge x = {xg:g} m", float(xg), run.gauge_time, run.gauge_eta[:, j], scene, theory, None)
        cells = [f"{xg:g}", str(r.get("n_waves", 0)), _fmt(r.get("crest"), ".5f"), _fmt(r.get("crest_acc"), ".1f"),
                 _fmt(r.get("trough"), ".5f"), _fmt(r.get("trough_acc"), ".1f")]
        if ref is not None:
            jr = int(np.argmin(np.abs(ref.gauge_x - xg)))
            rr = _row("ref", float(ref.gauge_x[jr]), ref.gauge_time, ref.gauge_eta[:, jr], scene, theory, None)
            both = bool(r.get("n_waves")) and bool(rr.get("n_waves"))
            ratio_c = 100 * r["crest"] / rr["crest"] if both else None
            ratio_t = 100 * r["trough"] / rr["trough"] if both else None
            dmax = None
            win = r.get("window")
            if win and H:
                m = (run.gauge_time >= win[0]) & (run.gauge_time <= win[1])
                m &= (run.gauge_time >= ref.gauge_time[0]) & (run.gauge_time <= ref.gauge_time[-1])
                if np.any(m):
                    er = np.interp(run.gauge_time[m], ref.gauge_time, ref.gauge_eta[:, jr])
                    dmax = 100 * float(np.max(np.abs(run.gauge_eta[m, j] - er))) / float(H)
            cells += [_fmt(ratio_c, ".1f"), _fmt(ratio_t, ".1f"), _fmt(dmax, ".2f")]
            r["vs_reference"] = {"crest_percent": ratio_c, "trough_percent": ratio_t, "max_diff_percent_H": dmax}
        if r.get("note"):
            gauge_notes.append(f"- gauge x = {xg:g} m: {r['note']}")
        gauge_rows.append("| " + " | ".join(cells) + " |")
        rows.append(dict(r, kind="gauge"))

    for j, xg in enumerate(run.gauge_x):
        guard(f"gauge x = {xg:g} m accuracy", gauge_row, j, float(xg))

    # ------------------------------------------------------------------ write
    st = run.status
    failed = not st.startswith("complete")
    lines = [f"# Run report: {scene.get('name', out_dir.name)}", ""]
    if st.startswith("failed"):
        lines += [f"> **The run failed**: `{st}`. The tables and figures use the steps that were written.", ""]
    elif failed:
        lines += [f"> **The run did not finish** (status `{st}`: interrupted, or still writing) — treated as "
                  "failed; the tables and figures use the steps that were written.", ""]
    cpl = scene.get("coupling", {}) or {}
    nt = run.gauge_time.size
    lines += ["| | |", "|---|---|",
              f"| status | `{st}` |",
              f"| wall time | {_fmt(run.wall_time_s, '.1f')} s |",
              f"| version | {run.version} |",
              f"| coupling mode | {cpl.get('mode', '?')} |",
              f"| far-field path | {run.farfield_path or '?'}"
              + (f" ({run.farfield_path_reason})" if run.farfield_path_reason else "") + " |",
              f"| wave | {theory.theory} H = {_fmt(theory.height, 'g')} m, T = {_fmt(theory.period, 'g')} s, "
              f"ramp {theory.ramp:g} s |",
              f"| gauge steps written | {nt}" + (f" (t = {run.gauge_time[0]:g}–{run.gauge_time[-1]:g} s)" if nt else "")
              + " |",
              f"| far-field-alone reference | {reference if ref is not None else 'none'} |", ""]
    if run.resumed:  # the faults this run came back from (--restarts, or --resume by hand)
        lines += ["Faults and restarts: the run was continued from a checkpoint after each earlier try below.", "",
                  "| try | run id | steps written | how it ended |", "|---|---|---|---|"]
        lines += [f"| {i + 1} | {r.get('run_id')} | {r.get('steps')} | {r.get('status')} |"
                  for i, r in enumerate(run.resumed)] + [""]
    lines += ["## Accuracy (the paper's Table III form)", "",
              "Crest and trough are averaged over the steady window (wavecouple.services.broker.accuracy.steady_window: "
              "after the ramp, the travel from the generation zone at the group velocity and two periods of "
              "start-up; the last five periods when the record allows). acc % = 100·a_model/a_theory (eq. 12), "
              "acc_h = |a_model − a_theory| / h, h = 1.2·√2·dp of the zone (eq. 13; the paper's smoothing "
              "length, whatever the zone's own kernel).", ""]
    zone_rows = [r for r in rows if r.get("kind") != "gauge"]
    lines += _table(zone_rows) if zone_rows else ["(no zone data)"]
    lines += [""]
    if run.gauge_x.size:
        lines += ["## Far-field gauges", ""]
        hdr = "| x (m) | waves | crest (m) | acc % | trough (m) | acc % |"
        sep = "|---|---|---|---|---|---|"
        if ref is not None:
            hdr += " crest vs alone % | trough vs alone % | max abs(η − η_alone) (% of H) |"
            sep += "---|---|---|"
        lines += [hdr, sep] + gauge_rows + [""]
        if gauge_notes:
            lines += gauge_notes + [""]
        if any(f[1].name == "gauges.png" for f in figures):
            lines += ["![gauges](gauges.png)", ""]
    if theory.theory == "jonswap":
        lines += guard("sea-state section", _sea_section, run, ref, theory, scene, out_dir, figures) or []
    if zone_sections:
        lines += ["## Zones", ""] + zone_sections
    if notes:
        lines += ["## Notes", ""] + [n if n.startswith("```") else f"- {n}" for n in notes] + [""]
    lines += ["## Scene", "", "```json", json.dumps(scene, indent=2, sort_keys=True), "```", ""]
    md = out_dir / "report.md"
    md.write_text("\n".join(lines))

    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, (tuple, list)):
            return [clean(u) for u in v]
        if isinstance(v, dict):
            return {k: clean(u) for k, u in v.items()}
        return v

    (out_dir / "report.json").write_text(json.dumps(clean({
        "status": st, "failed": failed, "wall_time_s": run.wall_time_s, "rows": rows,
        "figures": [p.name for _, p in figures], "notes": notes}), indent=2))
    return md
