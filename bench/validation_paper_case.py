"""Wave cases at Table II's dp: the ``paper`` preset, one case at a time, with a shorter record;
or the ``fine`` preset at a dp finer than its own (``--preset fine --dp``)

The paper preset's 40 s records cost 2.9–906 h per run on one core (bench/validation_paper_cost.py), more
than a working day. Of the four waves, III (dp 0.01 m) is the one whose run fits: ~1 h on 2 SPH threads for an
18 s record, which holds the 3 steady waves the fine preset's 18 s records hold (same steady window:
wavecouple.services.broker.accuracy.steady_window). This runs ``wavecouple validate --preset paper`` for the named
cases with ``run.duration``, the SPH's threads and its ``coefsound`` overridden (one run per coefsound, in
DIR/cs<coefsound>), and sets the results beside the fine preset's (the campaign folder of ``--fine``) and
the paper's Table III.

    python bench/validation_paper_case.py --cases III --duration 18 [--coefsound 20 10] [--threads 2 1]
        --out DIR [--compare LABEL=DIR ...] [--fine CAMPAIGN]
    python bench/validation_paper_case.py --preset fine --cases I,IV --dp I=0.01,IV=0.0075 --coefsound 10
        --threads 1 --out DIR --section "finer dp"      # the fine preset's scenes at a finer dp

A finished run in DIR of the same scene is reused (``run_validation(..., reuse=True)``), so only the
analysis is made again. Result: bench/RESULTS_validation.md, section "paper dp" (or --section).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path



PROFILE_X = (20.5, 21.0, 21.5, 22.0, 22.5, 23.0, 23.5, 24.0, 24.5)   # m, in the 20–25 m zone


def height_profile(h5: Path, r: dict) -> list | None:
    """Mean crest-to-trough height (% of H) of the SPH surface at PROFILE_X over the case's steady window."""
    import numpy as np

    from wavecouple.services.broker.reading import open_results
    try:
        zones = open_results(h5).zones
        zd = zones[next(iter(zones))]
        win = r["rows"]["sph"]["window"]
    except (OSError, KeyError, StopIteration):
        return None
    t, x, e, T = zd.time, zd.x, zd.eta_sph, float(r["T"])
    n = int(np.floor((win[1] - win[0]) / T + 1e-9))
    out = []
    for xp in PROFILE_X:
        j = int(np.argmin(np.abs(x - xp)))
        hs = [np.ptp(e[(t >= win[1] - (k + 1) * T) & (t < win[1] - k * T), j]) for k in range(n)]
        out.append(100.0 * float(np.mean(hs)) / float(r["H"]) if n else None)
    return out


def _pairs(text: str) -> dict[str, str]:
    """'I=0.01,IV=0.0075' -> {'I': '0.01', 'IV': '0.0075'}."""
    out = {}
    for item in filter(None, (t.strip() for t in (text or "").split(","))):
        if "=" not in item:
            raise SystemExit(f"--dp: {item!r} is not CASE=VALUE (e.g. --dp I=0.01,IV=0.0075)")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def main(argv=None) -> int:
    from wavecouple.services.validation.campaign import run_validation
    from wavecouple.services.validation.presets import PAPER_TABLE_III
    from wavecouple.services.validation.render import fmt as _fmt   # "–" for a missing or non-finite figure

    p = argparse.ArgumentParser()
    p.add_argument("--cases", default="III")
    p.add_argument("--preset", choices=["paper", "fine"], default="paper",
                   help="paper: the shipped paper scenes (Table II dp); fine: the fine preset, for --dp finer than its own")
    p.add_argument("--dp", default="", help="per-case SPH dp overrides, CASE=m[,CASE=m] (default: the preset's)")
    p.add_argument("--duration", type=float, default=18.0)
    p.add_argument("--coefsound", type=float, nargs="+", default=[20.0],
                   help="c0 / sqrt(g d), one run each (the paper scenes': 20; the quick and fine presets': 10)")
    p.add_argument("--threads", type=int, nargs="+", default=[2], help="SPH threads, one per --coefsound")
    p.add_argument("--label", default="", help="added to the run's row label (what differs from earlier rows)")
    p.add_argument("--out", required=True, help="folder; each run goes in OUT/cs<coefsound>")
    p.add_argument("--compare", action="append", default=[], metavar="LABEL=DIR",
                   help="an earlier run folder (holding validation.json) to set beside, repeatable")
    p.add_argument("--fine", default=None, help="a fine-preset campaign folder (validation.json) to compare with")
    p.add_argument("--section", default="paper dp", help="the section of bench/RESULTS_validation.md to write")
    a = p.parse_args(argv)
    threads = a.threads if len(a.threads) == len(a.coefsound) else a.threads[:1] * len(a.coefsound)
    cases = [c.strip() for c in a.cases.split(",") if c.strip()]
    dps = _pairs(a.dp)
    t0 = time.strftime("%Y-%m-%d %H:%M")
    rc, runs = 0, []
    what = "paper (Table II dp)" if a.preset == "paper" and not dps else f"{a.preset} preset, finer dp"
    for cs, th in zip(a.coefsound, threads):
        out = Path(a.out) / f"cs{cs:g}"
        extra = {c: [f"run.duration={a.duration:g}", f"zones.0.sph.threads={th}", f"zones.0.sph.coefsound={cs:g}"]
                 + ([f"zones.0.dp={dps[c]}"] if c in dps else []) for c in cases}
        rc = max(rc, run_validation(a.preset, cases, out, extra=extra, reuse=True))
        runs.append((f"{what}, coefsound {cs:g}" + (f", {a.label}" if a.label else ""), out,
                     json.loads((out / "validation.json").read_text())["results"], th))

    def threads_of(res):
        ovr = next(iter(res.values()), {}).get("overrides") or []
        return next((o.split("=", 1)[1] for o in ovr if o.startswith("zones.0.sph.threads=")), "–")

    for item in a.compare:
        label, _, folder = item.partition("=")
        res = json.loads((Path(folder) / "validation.json").read_text())["results"]
        runs.append((label, Path(folder), res, threads_of(res)))
    if a.fine:
        fine = json.loads((Path(a.fine) / "validation.json").read_text())["results"]
        runs.append(("fine preset", Path(a.fine), fine, threads_of(fine)))
    argl = " ".join(f"--compare '{c}'" for c in a.compare)
    lines = [f"Command: `python bench/validation_paper_case.py --cases {a.cases} --preset {a.preset}"
             + (f" --dp {a.dp}" if a.dp else "") + f" --duration {a.duration:g} "
             f"--coefsound {' '.join(f'{v:g}' for v in a.coefsound)} --threads {' '.join(map(str, threads))} "
             + (f"--label '{a.label}' " if a.label else "") + f"--out {a.out}" + (f" {argl}" if argl else "")
             + (f" --fine {a.fine}" if a.fine else "") + (f" --section '{a.section}'" if a.section != "paper dp" else "")
             + f"`; analysed {t0}, on {platform.machine()} with {os.cpu_count()} cores "
             "(the far field beside the SPH; the SPH's threads in the table; the rows of --compare and --fine are "
             "earlier runs, their figures as their validation.json holds them).", "",
             "| wave | run | SPH threads | dp (m) | particles | waves | crest acc % | crest acc_h | trough acc % | "
             "trough acc_h | crest / alone % | trough / alone % | Kr zone | wall (s) | wall / sim s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in cases:
        for name, _, res, th in runs:
            r = res.get(c)
            if not r:
                continue
            s = (r.get("rows") or {}).get("sph") or {}
            kr = (r.get("upstream") or {}).get("Kr_zone")
            lines.append(
                f"| {c} | {name} | {th} | {r.get('dp')} | {(r.get('zone_attrs') or {}).get('particles', '–')} | "
                f"{s.get('n_waves', '–')} | {_fmt(s.get('crest_acc'))} | {_fmt(s.get('crest_acc_h'), '.3f')} | "
                f"{_fmt(s.get('trough_acc'))} | {_fmt(s.get('trough_acc_h'), '.3f')} | "
                f"{_fmt(s.get('crest_vs_alone'))} | {_fmt(s.get('trough_vs_alone'))} | "
                f"{_fmt(None if kr is None else 100 * kr)} % | {_fmt(r.get('wall_coupled_s'), '.0f')} | "
                f"{_fmt(None if not r.get('wall_coupled_s') else r['wall_coupled_s'] / r['duration'], '.1f')} |")
        if c in PAPER_TABLE_III:
            pc, pt = PAPER_TABLE_III[c]["crest"], PAPER_TABLE_III[c]["trough"]
            lines.append(f"| {c} | the paper's Table III | | | | | {pc[0]:.0f} | {pc[1]:.2f} | {pt[0]:.0f} | {pt[1]:.2f} "
                         "| | | | | |")
    prof = ["", "The SPH wave's height along the zone (crest to trough, mean over the steady window's waves, % of H):", "",
            "| wave | run | " + " | ".join(f"x = {x:g} m" for x in PROFILE_X) + " |",
            "|---|---|" + "---|" * len(PROFILE_X)]
    for c in cases:
        for name, folder, res, _ in runs:
            r = res.get(c)
            h = height_profile(folder / c / "coupled" / "results.h5", r) if r else None
            if h:
                prof.append(f"| {c} | {name} | " + " | ".join(_fmt(v) for v in h) + " |")
    lines += prof
    lines += ["", "acc % (eq. 12) and acc_h (eq. 13, h = 1.2·√2·dp) of the SPH surface at the zone centre over the "
              "steady window; '/ alone': against the far-field-alone run over the same window; Kr zone: the zone's "
              "own reflection (the campaign's definition)."]
    from validation_results import write_section
    print(write_section(a.section, "\n".join(lines)))
    print("\n".join(lines))
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
