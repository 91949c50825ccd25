"""Cost of the `paper` validation preset (Table II dp) on this machine, measured.

The paper preset's SPH zones (20–25 m, Table II dp, coefsound 20 as in the shipped
paper scenes) are far too expensive to run here (hours per simulated second for
wave I), so this script measures what one simulated second costs: it builds the
zone's NearField at the paper dp, times a few Symplectic sub-steps after a warm-up
(numba compiled), reads the time step the solver chose (CFL 0.2, variable dt), and
reports

    wall per simulated second = (wall per sub-step) × (sub-steps per simulated second)

on 1 thread (the campaign's setting on shared cores).  The far field's own cost per
simulated second is measured on the same machine by a far-field-alone run of the
scene for 2 simulated seconds (in process).  Results: bench/RESULTS_validation.md
(section "paper cost") and bench/validation_paper_cost.json.

    python bench/validation_paper_cost.py [--cases I,II,III,IV,WEC] [--steps 4] [--quick]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def measure(case: str, steps: int, threads: int, ff_seconds: float) -> dict:
    import numpy as np

    from wavecouple.services.validation.presets import preset_scene
    from wavecouple.services.farfield.analysis import record_gauges
    from wavecouple.services.farfield.build import farfield_from_scene
    from wavecouple.services.nearfield.build import nearfield_kwargs_from_zone
    from wavecouple.services.nearfield import NearField

    scene, data = preset_scene(case, "paper")
    zone = scene.zones[0]
    kw = nearfield_kwargs_from_zone(scene, zone.name)
    kw["threads"] = threads
    t0 = time.perf_counter()
    nf = NearField(**kw)
    build = time.perf_counter() - t0
    dt0 = nf.cfl * nf.h / nf.c0
    nf.advance(2 * dt0)                      # compile + warm up
    t_before = nf.t
    n0 = nf.diagnostics()["substeps"]
    t0 = time.perf_counter()
    nf.advance(t_before + steps * dt0 * 0.999)
    wall = time.perf_counter() - t0
    n = nf.diagnostics()["substeps"] - n0
    dt = (nf.t - t_before) / max(n, 1)
    per_step = wall / max(n, 1)
    sph_per_sim_s = per_step / dt
    # far field alone, in process
    ff = farfield_from_scene(scene)
    t0 = time.perf_counter()
    record_gauges(ff, ff_seconds, np.array([22.5]))
    ff_per_sim_s = (time.perf_counter() - t0) / ff_seconds
    dur = float(scene.run.duration)
    return dict(case=case, dp=float(zone.dp), coefsound=float(nf.c0 / math.sqrt(9.81 * nf.d_max)),
                particles=int(nf.N), build_s=build, substeps_timed=int(n), wall_per_substep_s=per_step,
                dt_s=dt, substeps_per_sim_s=1.0 / dt, sph_wall_per_sim_s=sph_per_sim_s,
                farfield_wall_per_sim_s=ff_per_sim_s, duration_s=dur,
                coupled_wall_estimate_s=dur * (sph_per_sim_s + ff_per_sim_s), threads=threads)


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--cases", default="I,II,III,IV,WEC")
    p.add_argument("--steps", type=int, default=4)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--ff-seconds", type=float, default=2.0)
    p.add_argument("--quick", action="store_true", help="cases II,IV only, 2 sub-steps")
    a = p.parse_args(argv)
    cases = ["II", "IV"] if a.quick else a.cases.split(",")
    steps = 2 if a.quick else a.steps
    # cases not measured now keep their last figures (a re-measured case replaces its row)
    path = HERE / "validation_paper_cost.json"
    kept = {r["case"]: r for r in (json.loads(path.read_text()) if path.exists() and not a.quick else [])}
    for c in cases:
        r = measure(c, steps, a.threads, a.ff_seconds)
        print(json.dumps(r), flush=True)
        kept[c] = r
    order = ["I", "II", "III", "IV", "WEC"]
    rows = sorted(kept.values(), key=lambda r: order.index(r["case"]) if r["case"] in order else len(order))
    path.write_text(json.dumps(rows, indent=1))
    from validation_results import write_section
    import os
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [f"Measured by `python bench/validation_paper_cost.py --cases {','.join(cases)} --steps {steps} "
             f"--ff-seconds {a.ff_seconds:g}` on this machine ({os.cpu_count()} cores, {a.threads} thread; load average "
             f"{load:.1f} at the end; rows of cases not named there keep their earlier figures, see "
             "bench/validation_paper_cost.json): the SPH zone of each shipped paper scene (Table II dp, "
             "coefsound 20, the scene's zone: 20–25 m for the waves, 20.5–24.5 m for the WEC) timed over a few sub-steps after warm-up, times the sub-steps per "
             "simulated second the solver chose (CFL 0.2, still water; the wave adds little); the far field "
             f"timed over {a.ff_seconds:g} simulated s alone. Estimated coupled wall = 40 s × (SPH + far field) "
             "per simulated s (messaging adds < 1 %).", "",
             "| case | dp (m) | particles | wall / sub-step (s) | dt (s) | SPH wall / sim s | far field wall / sim s "
             "| paper run (s simulated) | estimated coupled wall |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        est = r["coupled_wall_estimate_s"]
        lines.append(f"| {r['case']} | {r['dp']:g} | {r['particles']} | {r['wall_per_substep_s']:.3f} | "
                     f"{r['dt_s']:.2e} | {r['sph_wall_per_sim_s']:.0f} s | {r['farfield_wall_per_sim_s']:.2f} s | "
                     f"{r['duration_s']:g} | {est:.0f} s = {est / 3600:.1f} h |")
    write_section("paper cost", "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
