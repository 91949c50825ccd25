"""Near-field speed: particle-steps per second (one full Symplectic step, two
interaction passes, per particle) for ~10k, 50k, 200k particles, 1 and 2
threads.  Still-water flume, depth 0.5 m, dp 0.01 m (50 particles deep),
length set by the particle count.  Appends a section to
bench/RESULTS_nearfield.md with the command, `lscpu | head -20` and the load.

Each configuration runs ``--reps`` short advances of ``--steps`` sub-steps;
reported: the best wall time per step, and the best CPU time (process time,
all threads) per step, which on a shared machine is the better measure of
the code: M particle-steps/s per core = N / cpu_per_step.

    python bench/nearfield_speed.py [--sizes 10000 50000 200000] [--threads 1 2] [--steps 10] [--reps 5]
                                    [--boundary dbc|mdbc]
"""
from __future__ import annotations

import argparse
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

import numba

from wavecouple.services.nearfield import NearField


def measure(n_target, threads, steps, reps=5, dp=0.01, depth=0.5, boundary="dbc"):
    length = n_target / (depth / dp) * dp
    nf = NearField(x0=0.0, x1=length, dp=dp, depth=depth, z_top=0.1,
                   bed_extension=5 * dp, boundary=boundary)
    numba.set_num_threads(threads)
    # warm up (compilation is cached; a few steps settle the caches)
    nf.advance(3 * nf._dt_next)
    best_w = best_c = math.inf
    total = 0
    for _ in range(reps):
        s0 = nf.diagnostics()["substeps"]
        t0 = time.perf_counter()
        c0 = time.process_time()
        # one advance = one compiled call of ~steps sub-steps (dt is nearly constant here)
        nf.advance(nf.t + (steps - 0.5) * nf._dt_next)
        wall = time.perf_counter() - t0
        cpu = time.process_time() - c0
        ns = nf.diagnostics()["substeps"] - s0
        total += ns
        best_w = min(best_w, wall / ns)
        best_c = min(best_c, cpu / ns)
    d = nf.diagnostics()
    return dict(particles=d["particles"], fluid=d["fluid_particles"], threads=threads,
                steps=total, wall=best_w, cpu=best_c, psps=d["particles"] / best_w,
                fpsps=d["fluid_particles"] / best_w, cpsps=d["particles"] / best_c)


def _load():
    try:
        return " ".join(open("/proc/loadavg").read().split()[:3])
    except OSError:
        return "?"


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[10000, 50000, 200000])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--out", default=str(Path(__file__).with_name("RESULTS_nearfield.md")))
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--boundary", default="dbc", choices=["dbc", "mdbc"],
                    help="boundary method (NearField(boundary=...)); default DualSPHysics' DBC")
    a = ap.parse_args(argv)
    load0 = _load()
    rows = []
    for n in a.sizes:
        for th in a.threads:
            r = measure(n, th, a.steps, a.reps, boundary=a.boundary)
            rows.append(r)
            print(f"{r['particles']:>8d} particles ({r['fluid']} fluid)  threads {th}  "
                  f"{r['steps']} steps  best {r['wall'] * 1e3:.1f} ms/step wall "
                  f"({r['psps'] / 1e6:.2f} M particle-steps/s), {r['cpu'] * 1e3:.1f} ms/step cpu "
                  f"({r['cpsps'] / 1e6:.2f} M per core)  load {_load()}", flush=True)
    try:
        lscpu = subprocess.run("lscpu | head -20", shell=True, capture_output=True,
                               text=True).stdout
    except Exception:
        lscpu = platform.processor()
    txt = ["", f"### Speed ({time.strftime('%Y-%m-%d %H:%M')})", "",
           f"Command: `python {' '.join(['bench/nearfield_speed.py'] + sys.argv[1:])}`  ",
           f"numba {numba.__version__}, threading layer {numba.threading_layer()}, float32 pair "
           f"terms, float64 sums and state; load average before: {load0}; after: {_load()}",
           "", "```", lscpu.strip(), "```", "",
           "| particles (fluid) | threads | steps | best wall ms/step | M particle-steps/s (wall) "
           "| best cpu ms/step | M particle-steps/s per core (cpu) |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        txt.append(f"| {r['particles']} ({r['fluid']}) | {r['threads']} | {r['steps']} | "
                   f"{r['wall'] * 1e3:.1f} | {r['psps'] / 1e6:.2f} | {r['cpu'] * 1e3:.1f} | "
                   f"{r['cpsps'] / 1e6:.2f} |")
    if not a.no_write:
        from wavecouple.services.bench import replace_section
        replace_section(Path(a.out), "speed", "\n".join(txt).strip())
    print("\n".join(txt))
    return rows


if __name__ == "__main__":
    main()
