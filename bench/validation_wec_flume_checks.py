"""Is the stand-alone WEC flume a steady reference? (the WEC case)

The campaign's stand-alone SPH piston flume (wavecouple.services.validation.wec_flume.wec_piston_flume) holds the body 10 m from
the piston, with the damping zone 1.5 m behind it (two wavelengths long, one in its first form; a
check keeps the campaign flume's length); its record ends before the paddle's re-reflection of the
body's first radiated wave comes back (3 x_b / c_g - T/2). The flume is rerun here, at the campaign's dp and
calibrated stroke, with one thing changed each time:

* ``gap<m>`` (``gap3``, ``gap4.5``, ...): the damping zone that many metres behind the body instead of 1.5 m
  (its reflection at the body changes). With three gap checks or more (four flumes with the campaign's: one
  degree of freedom more than the fit has parameters), the heave is fitted as h0 + B cos 2kg + C sin 2kg (:func:`gap_fit`): h0 is the heave with the damping zone's
  reflection taken out, the reference the coupled heave is then set against;
* ``late``: the same flume with its record run 4 s past its end, so that the re-reflection arrives; the
  heave of each period, before and after it, is listed (what an end reckoned from the full-height front,
  ramp + 3 x_b / c_g, let into the window of the flume's first form, body at 6 m).

    python bench/validation_wec_flume_checks.py --campaign DIR [--checks gap2.36,gap3,gap3.86,gap4.5,late]
        [--out runs/wec_flume]

DIR is a ``wavecouple validate`` folder with a WEC run. This takes ~10 min (each check) on one core at
dp 0.03 m. Result: bench/RESULTS_validation.md, section "WEC flume checks".
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np



def gap_fit(rows, H, T, depth, coupled):
    """The heave without the damping zone's reflection, from flumes that differ only in the gap g between the
    body and the damping zone: that zone's reflected wave comes back to the body with the phase 2 k g, so (to
    first order in its reflection coefficient) heave(g) = h0 + B cos 2kg + C sin 2kg. A least-squares fit
    over the gaps gives h0 (the reflection-free heave) and the modulation's relative amplitude |B + iC| / h0."""
    from wavecouple.services.nearfield.wavemaker import wavenumber

    k = wavenumber(T, depth)
    g = np.array([r[3] for r in rows], float)
    h = np.array([r[1]["heave_amp"] for r in rows], float)
    A = np.c_[np.ones_like(g), np.cos(2 * k * g), np.sin(2 * k * g)]
    sol, *_ = np.linalg.lstsq(A, h, rcond=None)
    res = h - A @ sol
    dof = len(g) - 3
    rms = float(np.sqrt(np.sum(res ** 2) / dof)) if dof > 0 else float("nan")
    # standard error of h0 from the residual scatter (only with more gaps than parameters)
    se = float(rms * np.sqrt(np.linalg.inv(A.T @ A)[0, 0])) if dof > 0 else float("nan")
    h0, mod = float(sol[0]), float(np.hypot(sol[1], sol[2]) / sol[0])
    return [f"Fit over the {len(g)} gaps ({', '.join(f'{v:g}' for v in g)} m; 2k = {2 * k:.3f} rad/m, the damping "
            f"zone's reflected wave back at the body with phase 2 k g): heave(g) = h0 + B cos 2kg + C sin 2kg, "
            f"**h0 = {h0:.5f} m** (± {se:.5f}, from the residuals' rms {rms:.5f} m with {dof} degree(s) of "
            f"freedom); the gap moves the heave by ± {100 * mod:.1f} % about it. The coupled heave "
            f"{coupled:.5f} m is **{100 * (coupled / h0 - 1):+.1f} %** against h0; H/2 = {H / 2:.3f} m."]


def _dw_key(dw):
    """The damping zone's length in a check's cache key; left out at one wavelength, so that the
    older checks' caches (made with it) keep their keys."""
    return {} if dw == 1.0 else dict(damping_wavelengths=dw)


def main(argv=None) -> int:
    from wavecouple.services.validation.analysis import heave_amplitude
    from wavecouple.services.validation.presets import preset_scene
    from wavecouple.services.validation.wec_flume import COUPLING_ONLY_ZONE_KEYS, WEC_FLUME_BODY_X, flume_record_end, wec_piston_flume
    from validation_results import cached as _cached

    p = argparse.ArgumentParser()
    p.add_argument("--campaign", required=True)
    p.add_argument("--checks", default="gap3,late")
    p.add_argument("--out", default="runs/wec_flume")
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    log = lambda m: print(time.strftime("%H:%M:%S"), m, flush=True)  # noqa: E731
    camp = json.loads((Path(a.campaign) / "validation.json").read_text())
    w, preset = (camp.get("results") or camp)["WEC"], camp.get("preset", "fine")
    _, data = preset_scene("WEC", preset)
    data.pop("_source")
    sa = w["standalone"]
    mass, scale0 = float(sa["mass_per_width"]), float((sa.get("calibration") or {}).get("stroke_scale", 1.0))
    H, T = float(data["wave"]["height"]), float(data["wave"]["period"])
    zone = {k: v for k, v in data["zones"][0].items() if k not in COUPLING_ONLY_ZONE_KEYS}  # the flume reads none
    key = lambda **k: json.dumps(dict(zone=zone, wave=data["wave"], mass=mass, **k), sort_keys=True)  # noqa: E731
    p0 = sa["piston"]
    xb = float(p0.get("x_body", WEC_FLUME_BODY_X))
    gap0 = float(p0.get("damping_from", xb + 1.5)) - xb
    # the campaign flume's damping zone length (wavelengths; a record without it: one, the first form)
    dw = float(p0.get("damping_wavelengths", 1.0))
    rows = [(f"campaign: body at {xb:g} m, damping {gap0:g} m behind", p0, scale0, gap0)]
    checks = [c.strip() for c in a.checks.split(",") if c.strip()]
    unknown = [c for c in checks if not (c.startswith("gap") or c == "late")]
    if unknown:
        raise SystemExit(f"--checks: unknown {unknown}; use gap<metres> (e.g. gap3, gap4.5) or late")
    gaps = []
    for c in checks:
        if c.startswith("gap"):
            try:
                gaps.append((c, float(c[3:])))
            except ValueError:
                raise SystemExit(f"--checks: {c!r} is not gap<metres> (e.g. gap3, gap4.5)") from None
    late = None
    for c, gap in gaps:
        name = "gap3" if gap == 3.0 else c  # the first gap check's cache file name
        r = _cached(out / f"{name}.json", key(check=name, scale=scale0, x_body=xb, **_dw_key(dw)),
                    lambda g=gap: wec_piston_flume(data, mass=mass, log=log, stroke_scale=scale0, body_x=xb, damping_gap=g,
                                                 damping_wavelengths=dw))
        rows.append((f"damping {gap:g} m behind the body", r, scale0, gap))
    if "late" in checks:
        t_late = float(p0["t_end"]) + 4.0
        late = _cached(out / "late.json", key(check="late", scale=scale0, x_body=xb, t_end=t_late, **_dw_key(dw)),
                       lambda: wec_piston_flume(data, mass=mass, log=log, stroke_scale=scale0, body_x=xb, t_end=t_late,
                                              damping_wavelengths=dw))
    ref = sa["piston"]["heave_amp"]
    lines = [f"Command: `python bench/validation_wec_flume_checks.py --campaign {a.campaign} --checks {a.checks}`; "
             f"dp {data['zones'][0]['dp']} m, mass {mass:.2f} kg/m, coupled heave {w['coupled']['heave_amp']:.5f} m; "
             f"every flume's damping zone {dw:g} wavelength{'s' if dw != 1 else ''} long.", "",
             "| stand-alone flume | stroke × | window (s) | heave cycles | heave amplitude (m) | vs the campaign's flume | coupled vs it | wall (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r, k, _ in rows:
        hv = r["heave_amp"]
        lines.append(f"| {name} | {k:.3f} | {r['window'][0]:.1f}–{r['window'][1]:.1f} | {r.get('n_cycles')} | {hv:.5f} | "
                     f"{100 * (hv / ref - 1):+.1f} % | {100 * (w['coupled']['heave_amp'] / hv - 1):+.1f} % | {r['wall_s']:.0f} |")
    if len(rows) >= 4:
        lines += ["", *gap_fit(rows, H, T, float(data["flume"]["depth"]), float(w["coupled"]["heave_amp"]))]
    if late is not None:
        t_back = flume_record_end(xb, T, float(data["flume"]["depth"])) + 0.5 * T  # 3 x_b / c_g
        tl, zl = np.asarray(late["t"], float), np.asarray(late["z"], float)
        lines += ["", f"`late`: the campaign's flume run to {late['t_end']:.1f} s instead of {p0['t_end']:.1f} s. "
                  f"The body's first radiated wave is back from the paddle at 3 x_b / c_g = {t_back:.1f} s. "
                  "Heave of each period (half its crest-to-trough, m):", "",
                  "| period (s) | heave (m) | vs the campaign's heave | re-reflection in it |", "|---|---|---|---|"]
        k0 = int(np.ceil((p0["window"][0] - 2 * T) / T))
        for k in range(k0, int(tl[-1] // T)):
            m = (tl >= k * T) & (tl < (k + 1) * T)
            hk = 0.5 * float(zl[m].max() - zl[m].min())
            lines.append(f"| {k * T:.1f}–{(k + 1) * T:.1f} | {hk:.5f} | {100 * (hk / ref - 1):+.1f} % | "
                         f"{'yes' if (k + 1) * T > t_back else 'no'} |")
        hl, _, _ = heave_amplitude(tl, zl, T, (tl[-1] - 3 * T, tl[-1]))
        lines += ["", f"Over the last 3 periods ({tl[-1] - 3 * T:.1f}–{tl[-1]:.1f} s): {hl:.5f} m, "
                  f"{100 * (hl / ref - 1):+.1f} % against the campaign's window; wall {late['wall_s']:.0f} s."]
    from validation_results import publish
    return publish("WEC flume checks", lines)


if __name__ == "__main__":
    raise SystemExit(main())
