"""Far-field speed (issue 3): wall time per RK4 step per grid point against
nx, for the linear path (constant factorised operator), and the nonlinear
path solved directly (SuperLU per stage) or by GMRES preconditioned with the
factorised 2nd-order still-water operator (warm start).  Wave II (Stokes 2,
H 0.08 m, T 2 s, d 1 m), dx 0.1 m, 10 σ levels, dt 0.05 s, hot start, zones
over the first 40 % and last 40 % of the flume; the flume length sets nx.
Timed over ``--steps`` steps after 10 warm-up steps, gauge output included.

    python bench/farfield_speed.py [--nx 101 201 501 1001 2001] [--steps 40]
"""

import argparse
import platform
import time

import numpy as np

from wavecouple.services.farfield.solver import FarField
from wavecouple.services.waves import make_wave


def time_case(nx, solver, steps, theory="stokes2"):
    L = (nx - 1) * 0.1
    w = make_wave(theory=theory, height=0.08, period=2.0, depth=1.0)
    ff = FarField(length=L, dx=0.1, depth=1.0, levels=10, dt=0.05, wave=w,
                  generation=(0.0, 0.4 * L), absorption=(0.6 * L, L), initial="wave", solver=solver)
    g = np.array([0.5 * L])
    for _ in range(10):
        ff.step()
    s0 = dict(ff.stats)
    t0 = time.perf_counter()
    for _ in range(steps):
        ff.step()
        ff.surface(g)
    el = time.perf_counter() - t0
    it = (ff.stats["gmres_iterations"] - s0["gmres_iterations"]) / max(ff.stats["solves"] - s0["solves"], 1)
    return el / steps / ff.op.n * 1e6, el / steps * 1e3, it, ff.op.n


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--nx", type=int, nargs="+", default=[101, 201, 501, 1001, 2001])
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--solvers", nargs="+", default=["linear", "gmres", "direct"])
    a = p.parse_args()
    print(f"# {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print("| nx × levels | path | µs / point / step | ms / step | GMRES it / solve |")
    print("|---|---|---|---|---|")
    for nx in a.nx:
        for s in a.solvers:
            us, ms, it, n = time_case(nx, s, a.steps)
            print(f"| {nx} × 10 | {s} | {us:.2f} | {ms:.1f} | {it:.1f} |", flush=True)


if __name__ == "__main__":
    main()
