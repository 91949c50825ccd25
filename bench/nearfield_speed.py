"""Near-field speed: particle-steps per second (one full Symplectic step, two
interaction passes, per particle) for ~10k, 50k, 200k particles, 1 and 2
threads.  Still-water flume, depth 0.5 m, dp 0.01 m (50 particles deep),
length set by the particle count.  Appends a section to
bench/RESULTS_nearfield.md with the command and `lscpu | head`.

    python bench/nearfield_speed.py [--sizes 10000 50000 200000] [--threads 1 2] [--steps 40]
"""
from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

from services.nearfield import NearField


def measure(n_target, threads, steps, dp=0.01, depth=0.5):
    length = n_target / (depth / dp) * dp
    nf = NearField(x0=0.0, x1=length, dp=dp, depth=depth, z_top=0.1,
                   bed_extension=5 * dp)
    numba.set_num_threads(threads)
    # warm up (compilation is cached; a few steps settle the caches)
    nf.advance(3 * nf._dt_next)
    s0 = nf.diagnostics()["substeps"]
    t0 = time.perf_counter()
    while nf.diagnostics()["substeps"] - s0 < steps:
        nf.advance(nf.t + 5 * nf._dt_next)
    wall = time.perf_counter() - t0
    ns = nf.diagnostics()["substeps"] - s0
    d = nf.diagnostics()
    return dict(particles=d["particles"], fluid=d["fluid_particles"], threads=threads,
                steps=ns, wall=wall, psps=d["particles"] * ns / wall,
                fpsps=d["fluid_particles"] * ns / wall)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[10000, 50000, 200000])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--out", default=str(Path(__file__).with_name("RESULTS_nearfield.md")))
    ap.add_argument("--no-write", action="store_true")
    a = ap.parse_args(argv)
    rows = []
    for n in a.sizes:
        for th in a.threads:
            r = measure(n, th, a.steps)
            rows.append(r)
            print(f"{r['particles']:>8d} particles ({r['fluid']} fluid)  threads {th}  "
                  f"{r['steps']} steps  {r['wall']:.2f} s  {r['psps'] / 1e6:.2f} M particle-steps/s",
                  flush=True)
    try:
        lscpu = subprocess.run("lscpu | head", shell=True, capture_output=True, text=True).stdout
    except Exception:
        lscpu = platform.processor()
    try:
        load = open("/proc/loadavg").read().strip()
    except OSError:
        load = "?"
    txt = ["", f"### Speed run {time.strftime('%Y-%m-%d %H:%M')}", "",
           f"Command: `python {' '.join(['bench/nearfield_speed.py'] + sys.argv[1:])}`  ",
           f"numba {numba.__version__}, threading layer {numba.threading_layer()}, float64; "
           f"load average before/after: {load}", "", "```", lscpu.strip(), "```", "",
           "| particles (fluid) | threads | steps | wall s | M particle-steps/s | M fluid-particle-steps/s |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        txt.append(f"| {r['particles']} ({r['fluid']}) | {r['threads']} | {r['steps']} | "
                   f"{r['wall']:.2f} | {r['psps'] / 1e6:.2f} | {r['fpsps'] / 1e6:.2f} |")
    if not a.no_write:
        with open(a.out, "a") as f:
            f.write("\n".join(txt) + "\n")
    print("\n".join(txt))
    return rows


if __name__ == "__main__":
    main()
