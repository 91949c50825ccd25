"""The validation campaign's output: ``validation.md`` (:func:`render_markdown`), the paper's Fig. 8
(``fig8.png``), the WEC figure (``wec.png``), and the JSON-safe form of the results
(:func:`json_clean`, :func:`strip_series`).  Figures are drawn on matplotlib's Agg canvas (no pyplot).
"""
from __future__ import annotations

import math
import platform
import subprocess
from pathlib import Path

import numpy as np

from .presets import EXPERIMENT_CASES, NOTES, PAPER_TABLE_III, WAVE_CASES

__all__ = ["render_markdown", "fig8", "wec_figure", "json_clean", "strip_series", "fmt", "machine_description"]


def json_clean(v):
    """``v`` with numpy scalars and arrays as Python numbers and lists, paths as strings, non-finite floats as None."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (np.floating,)):
        return json_clean(float(v))
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.ndarray):
        return json_clean(v.tolist())
    if isinstance(v, (list, tuple)):
        return [json_clean(u) for u in v]
    if isinstance(v, dict):
        return {str(k): json_clean(u) for k, u in v.items()}
    if isinstance(v, Path):
        return str(v)
    return v


def fmt(v, spec=".1f") -> str:
    """``v`` formatted with ``spec``; "–" for a missing or non-finite figure."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return format(v, spec)


def machine_description() -> str:
    """The CPU, from lscpu (the platform string where there is none), for the report's cost figures."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        lines = [ln for ln in out.splitlines() if ln.split(":")[0].strip() in
                 ("Architecture", "CPU(s)", "Model name", "Thread(s) per core", "Core(s) per socket",
                  "Socket(s)", "Hypervisor vendor")]
        if lines:
            return "\n".join(lines)
    except Exception:  # noqa: BLE001
        pass
    return f"{platform.machine()} {platform.processor()} ({platform.platform()})"



def fig8(results: dict, path: Path) -> Path | None:
    """The paper's Fig. 8 at ``path``: each wave's zone-centre surface, far field alone, coupled SPH and theory;
    None without a wave case."""
    cases = [c for c in WAVE_CASES if c in results and results[c].get("rows")]
    if not cases:
        return None
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from wavecouple.services.waves import make_wave

    fig = Figure(figsize=(10, 2.4 * len(cases) + 0.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(cases), 1, squeeze=False)[:, 0]
    for ax, c in zip(axes, cases):
        r = results[c]
        win = (r["rows"].get("sph") or r["rows"].get("ff_alone") or {}).get("window")
        # the coupled line under the far field alone's dashes: where they agree both stay visible
        for key, lab, sty in (("sph_series", "2-way coupled (SPH, zone centre)", dict(color="C0", lw=2.2, alpha=0.8)),
                              ("ff_alone_series", "far field alone", dict(color="C1", lw=1.2, ls=(0, (5, 3))))):
            s = r.get(key)
            if s is not None:
                ax.plot(s["t"], s["eta"], label=lab, **sty)
        s = r.get("sph_series") or r.get("ff_alone_series")
        if s is not None:
            wv = make_wave(theory=r["theory_reference"], height=r["H"], period=r["T"], depth=r["d"])
            tt = np.linspace(s["t"][0], s["t"][-1], 3000)
            ax.plot(tt, np.asarray(wv.eta(s["x"], tt)), "k:", lw=1.2, label=f"theory ({r['theory_reference']})")
        if win:
            ax.set_xlim(win[0] - r["T"], win[1])
            ax.axvspan(*win, color="0.92", zorder=0)
        ax.set_ylabel(f"{c}: η (m)")
        ax.set_title(f"wave {c}: H {r['H']:g} m, T {r['T']:g} s, d {r['d']:g} m; theory {r['theory_reference']}",
                     fontsize=9, loc="left")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=3, loc="upper right")  # each panel names its own theory
    fig.suptitle("Fig. 8: surface elevation at the zone centre (shaded: steady window)")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _aligned(t, z, window):
    """(t − t_up, z − mean) over the steady window, t_up its first up-crossing of the mean."""
    t, z = np.asarray(t, float), np.asarray(z, float)
    m = (t >= window[0]) & (t <= window[1])
    t, y = t[m], z[m] - z[m].mean()
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if up.size == 0:
        return None
    k = up[0]
    t_up = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    return t - t_up, y


def wec_figure(r: dict, path: Path) -> Path | None:
    """The WEC figure at ``path``.  Top: heave in the regular wave over each run's steady window, coupled and
    stand-alone, each aligned on its heave's first up-crossing there (the stand-alone flume records no
    incident phase at the body), with linear potential flow's response to the coupled run's incident
    amplitude, undamped and with the SPH free decay's damping.  Bottom: the SPH free decay and its fit."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    sa = r.get("standalone") or {}
    lin = r.get("linear") or {}
    T = float(r.get("T") or lin.get("period") or 1.6)
    fig = Figure(figsize=(10, 7))
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 1)
    span = 0.0
    for rec, lab, col in ((r.get("coupled"), "2-way coupled", "C0"), (sa.get("piston"), "stand-alone SPH piston flume", "C1")):
        if rec and rec.get("window") is not None and len(rec.get("t", ())) > 1:
            a = _aligned(rec["t"], rec["z"], rec["window"])
            if a is not None:
                ax[0].plot(*a, label=lab, color=col, lw=1.4)
                span = max(span, float(a[0][-1]))
    a_inc = (r.get("coupled") or {}).get("incident_amp")
    if a_inc and span > 0:
        tt = np.linspace(0.0, span, 600)
        for key, lab, sty in (("rao", "linear potential flow", "k--"),
                              ("rao_damped", "linear, with the SPH decay's damping", "k:")):
            if lin.get(key):
                ax[0].plot(tt, lin[key] * a_inc * np.sin(2 * math.pi * tt / T), sty, lw=1.0,
                           label=f"{lab} (|RAO| {lin[key]:.3f})")
    ax[0].set_ylabel("heave − mean (m)")
    ax[0].set_xlabel("t − first up-crossing in the steady window (s)")
    ax[0].legend(fontsize=8, ncol=2)
    ax[0].grid(alpha=0.3)
    ax[0].set_title(f"WEC heave in the regular wave H {r.get('H', 0.04):g} m, T {T:g} s"
                    + (f" (incident amplitude {a_inc * 1e3:.2f} mm)" if a_inc else ""))
    dcy = sa.get("decay")
    if dcy:
        tt = np.asarray(dcy["t"], float)
        ax[1].plot(tt, dcy["z"], color="C2", lw=1.4, label="free decay (SPH)")
        if "phi" in dcy:
            wn = 2 * math.pi / dcy["T_n"]
            wd = 2 * math.pi / dcy["T_d"]
            s = tt - dcy.get("t0", tt[0])
            ax[1].plot(tt, dcy["z_eq"] + dcy["A"] * np.exp(-dcy["zeta"] * wn * s) * np.cos(wd * s + dcy["phi"]),
                       "k--", lw=1.0, label="damped-oscillator fit")
        ax[1].axhline(dcy["z_eq"], color="0.5", lw=0.8)
        ax[1].set_title(f"free decay: T_n = {dcy['T_n']:.3f} s, ζ = {dcy['zeta']:.3f} (fit rms {dcy['rms']:.1e} m)"
                        + (f"; linear potential flow T_n {lin['T_n']:.3f} s, ζ_rad {lin['zeta_rad']:.3f}"
                           if lin.get("T_n") and lin.get("zeta_rad") is not None else ""))
        ax[1].legend(fontsize=8)
    ax[1].set_xlabel("t (s)")
    ax[1].set_ylabel("z (m)")
    ax[1].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def strip_series(v):
    """``v`` without its ``*_series`` entries (the records behind the figures), at any depth."""
    if isinstance(v, dict):
        return {k: strip_series(u) for k, u in v.items() if not k.endswith("_series")}
    if isinstance(v, list):
        return [strip_series(u) for u in v]
    return v



def _table(title: str, columns: str) -> list[str]:
    """A markdown section heading and a table's header rows; ``columns`` separated by ' | '."""
    n = len(columns.split(" | "))
    return [f"## {title}", "", f"| {columns} |", "|" + "---|" * n]

def render_markdown(preset: str, results: dict, meta: dict) -> str:
    """``validation.md``: the Table III rows, reflection, the WEC table, the laboratory cases and the runs."""
    L = [f"# Validation campaign — preset `{preset}`", ""]
    L += ["Command: `" + meta.get("command", f"wavecouple validate --preset {preset}") + "`", "",
          f"Wall time: {meta.get('runs_wall_s', meta.get('wall_s', 0)):.0f} s, the sum over every run of the campaign "
          f"(reused runs count at their original wall time; this invocation took {meta.get('wall_s', 0):.0f} s). "
          "Machine:", "", "```", meta.get("machine", "?"), "```", ""]
    if preset in NOTES:
        L += [NOTES[preset], ""]
    L += ["Method: crest and trough are the means over the steady window (wavecouple.services.broker.accuracy."
          "steady_window: ramp + travel from the generation zone's edge at c_g + 2 periods of zone start-up; "
          "the last 5 periods when the record allows) of the SPH surface η_SPH at the x_req nearest the zone "
          "centre, of the coupled run's far-field gauge there, and of the far-field-alone run's; the theory is "
          "the finite-depth reference named in each row (stream function for III and IV). acc % (eq. 12) = "
          "100·a/a_theory; acc_h (eq. 13) = |a − a_theory|/h, h = 1.2·√2·dp of the zone (the paper's "
          "smoothing length; where a zone runs a wider kernel, as the shipped wave scenes' h = 2·√2·dp, this "
          "is the stricter measure).", ""]
    waves = [c for c in WAVE_CASES if c in results]
    if waves:
        L += _table("Table III: accuracy at the zone centre",
                    "wave | series | dp (m) | waves | crest acc % | crest acc_h | trough acc % | trough acc_h | "
                    "crest / alone % | trough / alone % | paper crest | paper trough | wall (s) | wall / sim s")
        for c in waves:
            r = results[c]
            p = PAPER_TABLE_III[c]
            rows = r.get("rows", {})
            if not rows:
                why = r.get('error_coupled') or r.get('analysis_error') or next(iter(r.get('notes', [])), None) \
                    or r.get('status_coupled')
                L.append(f"| {c} | **no result**: {str(why)[:160]} (see Notes) | | | | | | | | | | | | |")
                continue
            for key, lab in (("sph", "coupled, SPH η_SPH"), ("ff_coupled", "coupled, far-field gauge"),
                             ("ff_alone", "far field alone")):
                row = rows.get(key)
                if not row:
                    continue
                wall = r.get("wall_reference_s") if key == "ff_alone" else r.get("wall_coupled_s")
                paper = (f"{p['crest'][0]:.0f} % / {p['crest'][1]:.2f}", f"{p['trough'][0]:.0f} % / {p['trough'][1]:.2f}") \
                    if key == "sph" else ("", "")
                L.append(f"| {c} ({r.get('theory_reference')}) | {lab} | {r.get('dp', 0):g} | {row.get('n_waves')} | "
                         f"{fmt(row.get('crest_acc'))} | {fmt(row.get('crest_acc_h'), '.3f')} | "
                         f"{fmt(row.get('trough_acc'))} | {fmt(row.get('trough_acc_h'), '.3f')} | "
                         f"{fmt(row.get('crest_vs_alone'))} | {fmt(row.get('trough_vs_alone'))} | {paper[0]} | {paper[1]} | "
                         f"{fmt(wall, '.0f')} | {fmt(wall / r['duration'] if wall else None, '.2f')} |")
        L += ["", "Theory crest/trough (m): " + "; ".join(
            f"{c}: {results[c].get('crest_theory', float('nan')):+.5f} / {results[c].get('trough_theory', float('nan')):+.5f}"
            for c in waves if "crest_theory" in results[c]), ""]
        L += _table("Reflection and transmission of the SPH zone (separation, 3 far-field gauges each side)",
                    "wave | upstream gauges (m) | Kr up, coupled | Kr up, far field alone | Kr of the zone | "
                    "downstream gauges (m) | Kr down, coupled | Kr down, alone | Kt")
        for c in waves:
            r = results[c]
            u, d = r.get("upstream", {}), r.get("downstream", {})
            L.append(f"| {c} | {', '.join(f'{x:g}' for x in u.get('x', []))} | {fmt(u.get('Kr'), '.3f')} | "
                     f"{fmt(u.get('Kr_ref'), '.3f')} | {fmt(u.get('Kr_zone'), '.3f')} | "
                     f"{', '.join(f'{x:g}' for x in d.get('x', []))} | {fmt(d.get('Kr'), '.3f')} | "
                     f"{fmt(d.get('Kr_ref'), '.3f')} | {fmt(r.get('Kt'), '.3f')} |")
        L += ["", "Kr of the zone = |Z_R,coupled − Z_R,alone| / |Z_I| at the peak frequency (the zone's own "
              "reflection, the absorber's removed by superposition); Kt = incident amplitude behind the zone, "
              "coupled / far field alone.", ""]
        if meta.get("fig8"):
            L += [f"![Fig. 8]({meta['fig8']})", ""]
    if "WEC" in results:
        r = results["WEC"]
        sa = r.get("standalone") or {}
        c = r.get("coupled") or {}
        p = sa.get("piston") or {}
        dcy = sa.get("decay") or {}
        # heave per unit incident amplitude (separation), each model's own
        per_wave = lambda d: d["heave_amp"] / d["incident_amp"] if d.get("heave_amp") and d.get("incident_amp") else None  # noqa: E731
        rc_, rs_ = per_wave(c), per_wave(p)
        L += ["## WEC (section III.C)", "",
              "| quantity | coupled (2-way) | stand-alone SPH | difference |", "|---|---|---|---|",
              f"| dp (m) | {sa.get('dp', '–')} | {sa.get('dp', '–')} | |",
              f"| equilibrium draft (m), nominal {sa.get('draft_nominal', 0.3232)} | | {fmt(sa.get('draft_eq'), '.4f')} "
              f"(still-water run: {fmt(sa.get('draft_eq_still'), '.4f')}) | |",
              f"| free decay natural period T_n (s) | | {fmt(dcy.get('T_n'), '.3f')} | |",
              f"| free decay damping ratio ζ | | {fmt(dcy.get('zeta'), '.3f')} | |",
              f"| incident wave amplitude (m), separation | {fmt(c.get('incident_amp'), '.5f')} | "
              f"{fmt(p.get('incident_amp'), '.5f')} | |",
              f"| heave amplitude in the regular wave (m) | {fmt(c.get('heave_amp'), '.5f')} | "
              f"{fmt(p.get('heave_amp'), '.5f')} | {fmt(r.get('heave_diff_percent'), '+.1f')} % |",
              f"| heave amplitude / incident amplitude | {fmt(rc_, '.3f')} | {fmt(rs_, '.3f')} | |",
              f"| wall time (s) / simulated (s) | {fmt(r.get('wall_coupled_s'), '.0f')} / {r.get('duration')} | "
              f"{fmt(p.get('wall_s'), '.0f')} / {fmt(p.get('t_end'), '.1f')} | cost ratio "
              f"(coupled / stand-alone, per simulated s) {fmt(r.get('cost_ratio'), '.2f')} |",
              f"| SPH work (particles × sub-steps per simulated s) | | | ratio {fmt(r.get('work_ratio'), '.2f')} (does not "
              "depend on the machine's load when each run was timed) |", ""]
        cal = sa.get("calibration") or {}
        if cal:
            L.insert(len(L) - 1, f"| stand-alone wave at the body's place, empty flume, Biesel stroke (m) | | "
                                 f"{fmt(cal.get('amp_at_body'), '.5f')} ({fmt(cal['amp_at_body'] / cal['target'] if cal.get('target') else None, '.3f')} "
                                 f"of H/2): stroke × {fmt(cal.get('stroke_scale'), '.3f')} | |")
        if p:
            L += [f"Stand-alone flume: {p.get('length', 0):.2f} m long, piston (linear Biesel"
                  + (f" × {cal['stroke_scale']:.3f}, calibrated in the empty flume ({cal.get('wall_s', 0):.0f} s wall, not in the cost)"
                     if cal.get("stroke_scale") else "")
                  + f", stroke {p.get('stroke', 0) * 1000:.1f} mm) at x = 0, body at x = {p.get('x_body')} m, damping zone from "
                  f"x = {p.get('damping_from', p.get('x_body', 0) + 1.5):g} m to the end"
                  + (f" ({p['damping_wavelengths']:g} wavelengths" + (f"; its reflection in the empty flume, by the separation "
                     f"1.5–2.4 m in front of the body's place: Kr {cal['Kr_damping']:.3f}" if cal.get("Kr_damping") is not None else "")
                     + ")" if p.get("damping_wavelengths") else "")
                  + f"; {p.get('particles')} particles; window "
                  f"{p.get('window', [0, 0])[0]:.2f}–{p.get('window', [0, 0])[1]:.2f} s (ends before the paddle's "
                  "re-reflection of the body's first radiated wave reaches the body).", ""]
        lin = r.get("linear") or {}
        if lin:
            ref = lin.get("rao_damped")
            pct = lambda v: fmt(100.0 * (v - ref) / ref if (v is not None and ref) else None, "+.1f")  # noqa: E731
            L += ["Linear potential flow, as an independent reference (services/waves/floating.py: a 2D "
                  f"radiation–diffraction panel method, {lin.get('panels')} panels; no viscosity, no separation, "
                  "linear wave): ", "",
                  "| quantity | linear potential flow | with the SPH free decay's damping | coupled | stand-alone SPH |",
                  "|---|---|---|---|---|",
                  f"| natural period T_n (s) | {fmt(lin.get('T_n'), '.3f')} | | | {fmt(dcy.get('T_n'), '.3f')} (free decay) |",
                  f"| damping ratio ζ | {fmt(lin.get('zeta_rad'), '.3f')} (radiation) | {fmt(lin.get('zeta_decay'), '.3f')} | | |",
                  f"| heave / incident amplitude at T = {fmt(lin.get('period'), 'g')} s"
                  f" | {fmt(lin.get('rao'), '.3f')} | {fmt(ref, '.3f')} | {fmt(rc_, '.3f')} ({pct(rc_)} %) | "
                  f"{fmt(rs_, '.3f')} ({pct(rs_)} %) |",
                  f"| heaving body's reflection / transmission | {fmt(lin.get('R'), '.2f')} / {fmt(lin.get('T'), '.2f')} | "
                  f"{fmt(lin.get('R_damped'), '.2f')} / {fmt(lin.get('T_damped'), '.2f')} | | |", ""]
        for k in ("notes",):
            for n in r.get(k, []):
                L.append(f"- {n}")
        if r.get("standalone_error"):
            L.append(f"- stand-alone SPH failed: {r['standalone_error']}")
        if meta.get("wec_fig"):
            L += ["", f"![WEC]({meta['wec_fig']})", ""]
    for c in EXPERIMENT_CASES:
        if c in results:
            from wavecouple.services.validation import case_module
            try:
                L += case_module(c).render(results[c]) + [""]
            except Exception as e:  # noqa: BLE001 - one case's rendering must not lose the others
                L += [f"## {c}", "", f"(rendering failed: {type(e).__name__}: {e})", ""]
    L += ["## Runs", "", "| case | scene | overrides | status (reference / coupled) | wall (s) reference / coupled |",
          "|---|---|---|---|---|"]
    for c, r in results.items():
        if c in EXPERIMENT_CASES:
            continue
        L.append(f"| {c} | {Path(r.get('scene_file', '?')).name} | {' '.join(r.get('overrides', [])) or '–'} | "
                 f"{r.get('status_reference', '–')} / {r.get('status_coupled', '–')} | "
                 f"{fmt(r.get('wall_reference_s'), '.0f')} / {fmt(r.get('wall_coupled_s'), '.0f')} |")
    notes = [(c, n) for c, r in results.items() for n in r.get("notes", [])]
    errs = [(c, r[k]) for c, r in results.items() for k in ("error_coupled", "error_reference", "analysis_error",
                                                             "report_error") if r.get(k)]
    if notes or errs:
        L += ["", "## Notes", ""] + [f"- {c}: {n}" for c, n in notes + errs]
    return "\n".join(L) + "\n"

