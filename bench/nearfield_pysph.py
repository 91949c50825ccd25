"""Near-field speed against PySPH, the fastest SPH a Python user can install instead
(issue 4, Show): the same dam break, the same dp, the same machine.

The case is PySPH's own example ``dam_break_2d`` (a 1 m x 2 m water column in a
4 m x 4 m tank, Gomez-Gesteira et al. 2010; WCSPH: cubic spline, h = 1.3 dx,
c0 = 10 sqrt(2 g 2 m), alpha 0.1, Tait, fixed dt = 0.125 h / c0, PEC integrator:
one force evaluation per step) run with ``pysph run dam_break_2d --dx DP --tf TF
--disable-output [--openmp]``; ours is ``wavecouple case dam-break`` with the same
geometry (``column_width 1, column_height 2, tank_length 4, tank_height 4``), the
same dp, alpha 0.1 and its defaults (Wendland C2, h = 1.2 sqrt(2) dp, c0 = 20
sqrt(g 2 m), DBC, variable dt at CFL 0.2, Symplectic: two force evaluations per
step).  The formulations differ by design (each code's dam break as its users
run it), so three figures are reported: particle-steps per second, particle force
evaluations per second, and the wall time per simulated second, which is what a
user waits for.

PySPH is not a dependency: it is run from the Python given by ``--pysph-python``
(a virtual environment where ``pip install pysph`` was made to build; on this
machine it needed Cython < 3, NumPy < 2 and a one-line fix in
gpu_nnps_base.pyx, see BENCHMARKS.md).  PySPH's setup (code generation and
compilation, ~16 s) is excluded: its "Run took" line is the solver time.  Ours
excludes numba's cached-compilation load by a short warm-up run.

    python bench/nearfield_pysph.py --pysph-python /path/to/venv/bin/python \
        [--dx 0.03 0.015] [--tf 0.3] [--threads 1 2] [--no-write]

Result: bench/RESULTS_nearfield.md, section "pysph".
"""
from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

G = 9.81
H_COL = 2.0


def run_pysph(py: str, dx: float, tf: float, threads: int, work: Path) -> dict:
    """One PySPH run; particles and solver wall time parsed from its output."""
    out = work / f"pysph_{dx:g}_{threads}"
    cmd = [py, "-c", "import sys; from pysph.tools.cli import main; sys.exit(main())", "run", "dam_break_2d", "--dx", str(dx), "--tf", str(tf),
           "-d", str(out), "--disable-output"]
    if threads > 1:
        cmd.append("--openmp")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600)
    text = p.stdout + p.stderr
    if p.returncode != 0 or "Run took" not in text:
        m = re.search(r"Total:\s*(\d+)", text)
        return dict(code="PySPH 1.0b2 dam_break_2d (WCSPH, PEC)", dx=dx, threads=threads,
                    particles=int(m.group(1)) if m else 0, failed=f"crashed (rc {p.returncode})", tf=tf)
    total = int(re.search(r"Total:\s*(\d+)", text).group(1))
    fluid = int(re.search(r"fluid:\s*(\d+)", text).group(1))
    wall = float(re.search(r"Run took:\s*([0-9.]+)", text).group(1))
    h = 1.3 * dx
    c0 = 10.0 * math.sqrt(2 * G * H_COL)
    dt = 0.125 * h / c0                     # the example's wcsph time step
    steps = int(math.ceil(tf / dt - 1e-9))
    return dict(code="PySPH 1.0b2 dam_break_2d (WCSPH, PEC)", dx=dx, threads=threads, particles=total,
                fluid=fluid, steps=steps, evals_per_step=1, wall=wall, tf=tf)


def run_ours(dx: float, tf: float, threads: int, work: Path) -> dict:
    import h5py

    from wavecouple.services.nearfield.cases import run_case
    geo = dict(column_width=1.0, column_height=H_COL, tank_length=4.0, tank_height=4.0, dp=dx, alpha=0.1,
               threads=threads)
    run_case("dam-break", dict(geo, duration=min(tf, 0.01), output_dt=0.005), work / "warm")  # numba cache load
    t0 = time.perf_counter()
    path = run_case("dam-break", dict(geo, duration=tf, output_dt=tf / 10), work / f"ours_{dx:g}_{threads}")
    wall_total = time.perf_counter() - t0
    with h5py.File(path, "r") as f:
        n, steps, comp = int(f.attrs["particles"]), int(f.attrs["substeps"]), float(f.attrs["compute_s"])
        nfl = int(f.attrs.get("fluid_particles", 0)) if "fluid_particles" in f.attrs else None
    return dict(code="wavecouple NearField (DualSPHysics-style, Symplectic)", dx=dx, threads=threads, particles=n,
                fluid=nfl, steps=steps, evals_per_step=2, wall=comp, wall_total=wall_total, tf=tf)


def _row(r: dict) -> str:
    if r.get("failed"):
        return f"| {r['code']} | {r['dx']:g} | {r['threads']} | {r['particles']} | – | {r['failed']} | – | – | – |"
    ps = r["particles"] * r["steps"] / r["wall"]
    return (f"| {r['code']} | {r['dx']:g} | {r['threads']} | {r['particles']} | {r['steps']} | {r['wall']:.2f} | "
            f"{ps / 1e6:.2f} | {ps * r['evals_per_step'] / 1e6:.2f} | {r['wall'] / r['tf']:.1f} |")


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--pysph-python", required=True, help="a Python where `import pysph` works")
    p.add_argument("--dx", type=float, nargs="+", default=[0.03, 0.02, 0.0125])
    p.add_argument("--tf", type=float, default=0.3, help="simulated seconds (the column has fallen about 0.4 m)")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--no-write", action="store_true")
    a = p.parse_args(argv)
    import numba
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for dx in a.dx:
            for th in a.threads:
                for fn in (lambda: run_pysph(a.pysph_python, dx, a.tf, th, work),
                           lambda: run_ours(dx, a.tf, th, work)):
                    r = fn()
                    rows.append(r)
                    print(_row(r), flush=True)
    ver = subprocess.run([a.pysph_python, "-c", "import pysph, numpy, Cython; print(pysph.__version__, "
                          "numpy.__version__, Cython.__version__)"], capture_output=True, text=True).stdout.split()
    try:
        load = " ".join(open("/proc/loadavg").read().split()[:3])
    except OSError:
        load = "?"
    cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    model = next((ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if ln.startswith("Model name")), "?")
    lines = [f"Command: `python bench/nearfield_pysph.py --pysph-python VENV/bin/python --dx {' '.join(f'{d:g}' for d in a.dx)} "
             f"--tf {a.tf:g} --threads {' '.join(map(str, a.threads))}` ({time.strftime('%Y-%m-%d %H:%M')}, "
             f"{os.cpu_count()} cores {model}, load average {load} at the end; PySPH {ver[0]}, NumPy {ver[1]}, Cython {ver[2]}; "
             f"numba {numba.__version__}).", "",
             "The same dam break (PySPH's dam_break_2d: 1 x 2 m column, 4 x 4 m tank), the same dp, "
             f"{a.tf:g} s simulated. Wall: the solver's own time (PySPH's \"Run took\"; ours: time inside "
             "`advance`). Each code with its own defaults (see the script's docstring): PySPH takes one force "
             "evaluation per step at a fixed dt = 0.125 h/c0; ours two (Symplectic) at a variable dt, CFL 0.2.", "",
             "| code | dp (m) | threads | particles (fluid + boundary) | steps | wall (s) | M particle-steps/s | "
             "M particle-evaluations/s | wall / simulated s |", "|---|---|---|---|---|---|---|---|---|"]
    lines += [_row(r) for r in rows]
    text = "\n".join(lines)
    print(text)
    if not a.no_write:
        from wavecouple.services.bench import replace_section
        replace_section(HERE / "RESULTS_nearfield.md", "pysph", text,
                        heading="### Against PySPH (same dam break, same dp, same machine)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
