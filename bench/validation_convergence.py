"""Convergence of the coupled model with dp: wave II at three dp,
halving, in the quick preset's scene (scenes/wave2_stokes2_quick.toml + the
validation gauges, coefsound 10, 18 s).  For each dp: crest and trough acc % and
acc_h of η_SPH at the zone centre and their absolute errors (m), from
``wavecouple validate``'s machinery (wavecouple.services.validation.campaign.run_validation).

    python bench/validation_convergence.py [--dps 0.1,0.05,0.025] [--out runs/validation_convergence]
        [--reuse DIR]   # a quick campaign folder whose II run is the dp it was run at
        [--duration S]  # a longer record than the preset's 18 s: more steady waves in the window

Result: bench/RESULTS_validation.md, section "convergence".
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path



def main(argv=None) -> int:
    from wavecouple.services.validation.campaign import run_validation
    from wavecouple.services.validation.presets import preset_scene
    from wavecouple.services.validation.render import fmt, json_clean

    p = argparse.ArgumentParser()
    p.add_argument("--dps", default="0.1,0.05,0.025")
    p.add_argument("--out", default="runs/validation_convergence")
    p.add_argument("--reuse", help="a quick campaign folder: its II run is used for the quick dp")
    p.add_argument("--duration", type=float, default=None, help="run.duration (s); default: the preset's (18 s)")
    a = p.parse_args(argv)
    more = [] if a.duration is None else [f"run.duration={a.duration:g}"]
    dps = [float(v) for v in a.dps.split(",")]
    _, base = preset_scene("II", "quick")
    dp_quick = float(base["zones"][0]["dp"])
    log = lambda m: print(time.strftime("%H:%M:%S"), m, flush=True)  # noqa: E731
    rows = []
    for dp in dps:
        if a.reuse and abs(dp - dp_quick) < 1e-12 and not more:
            out = Path(a.reuse)
            run_validation("quick", ["II"], out, reuse=True, log=log)
        else:
            out = Path(a.out) / f"dp{dp:g}"
            run_validation("quick", ["II"], out, extra={"II": [f"zones.0.dp={dp}"] + more}, reuse=True, log=log)
        r = json.loads((out / "validation.json").read_text())["results"]["II"]
        s = (r.get("rows") or {}).get("sph") or {}
        rows.append(dict(dp=dp, H_over_dp=0.08 / dp, crest_acc=s.get("crest_acc"), trough_acc=s.get("trough_acc"),
                         crest_acc_h=s.get("crest_acc_h"), trough_acc_h=s.get("trough_acc_h"),
                         crest_err=None if s.get("crest") is None else abs(s["crest"] - s["crest_theory"]),
                         trough_err=None if s.get("trough") is None else abs(s["trough"] - s["trough_theory"]),
                         n_waves=s.get("n_waves"), wall_s=r.get("wall_coupled_s"),
                         Kr_zone=(r.get("upstream") or {}).get("Kr_zone"), status=r.get("status_coupled")))
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / "convergence.json").write_text(json.dumps(json_clean(rows), indent=1))
    f = fmt
    dur = "18 s" if a.duration is None else f"{a.duration:g} s instead of 18"
    lines = [f"Command: `python bench/validation_convergence.py --dps {a.dps}"
             + ("" if a.duration is None else f" --duration {a.duration:g}") + "`; wave II (stokes2 H 0.08 T 2 d 1), "
             f"two-way, scenes/wave2_stokes2_quick.toml with the quick preset's overrides (coefsound 10, {dur}, 1 thread) and zones.0.dp set; η_SPH at the "
             "zone centre over the steady window against Stokes 2nd order.", "",
             "| dp (m) | H/dp | waves | crest acc % | crest abs err (mm) | crest acc_h | trough acc % | "
             "trough abs err (mm) | trough acc_h | Kr zone | coupled wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['dp']:g} | {r['H_over_dp']:.1f} | {r['n_waves']} | {f(r['crest_acc'])} | "
                     f"{f(None if r['crest_err'] is None else 1000 * r['crest_err'], '.2f')} | {f(r['crest_acc_h'], '.3f')} | "
                     f"{f(r['trough_acc'])} | {f(None if r['trough_err'] is None else 1000 * r['trough_err'], '.2f')} | "
                     f"{f(r['trough_acc_h'], '.3f')} | {f(r['Kr_zone'], '.3f')} | {f(r['wall_s'], '.0f')} |")
    write_section = __import__("validation_results").write_section
    write_section("convergence", "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
