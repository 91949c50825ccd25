"""Messaging + broker overhead per coupling step, with fake solvers that do (almost) nothing.

    python bench/coupling_overhead.py [--steps 2000] [--zones 1 2] [--out /tmp/wc-bench]

Runs the embedded default (router inside the broker on 127.0.0.1, far field and near field(s)
as child processes, wavecouple.services.broker.fakes solvers) and reads /timing of results.h5:

* overhead = wall_s − farfield_s − max(nearfield_s): everything a coupling step costs beyond
  the solvers' own compute: encoding/decoding, Zenoh round trips (Step→FarfieldState,
  Drive→NearfieldState, Feedback), the broker's interface maths and the recording of the previous
  step (``wall_s`` runs from one step's end to the next's, so the walls sum to the loop's time);
* broker_s: the broker's interface maths alone; write_s: the results append + flush (inside the
  broker with ``WAVECOUPLE_RESULTS_WRITER=sync``, else in the writer process (default) or thread
  (``WAVECOUPLE_RESULTS_WRITER=thread``); either way done while the far field computes the next step).

Prints a Markdown table (median, 99th percentile, worst) to paste into bench/RESULTS_coupling.md.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import h5py
import numpy as np

from wavecouple.schemas.scene import validate_scene
from wavecouple.services.broker.fakes import tiny_scene
from wavecouple.services.broker.results import writer_kind
from wavecouple.services.broker.run import run_scene

FAKES = {"farfield": "wavecouple.services.broker.fakes:farfield", "nearfield": "wavecouple.services.broker.fakes:nearfield"}


def one(steps: int, zones: int, mode: str, out: Path) -> dict:
    d = tiny_scene(mode, zones, duration=steps * 0.05, timeout_s=60)
    scene, _ = validate_scene(d)
    t0 = time.perf_counter()
    rc = run_scene(scene, out, progress=False, report=False, factories=FAKES)
    total = time.perf_counter() - t0
    assert rc == 0, f"bench run failed (logs in {out / 'logs'})"
    with h5py.File(out / "results.h5", "r") as f:
        wall = f["timing/wall_s"][:]
        ff = f["timing/farfield_s"][:]
        nf = f["timing/nearfield_s"][:]
        br = f["timing/broker_s"][:]
        wr = f["timing/write_s"][:]
    nfmax = nf.max(axis=1) if nf.shape[1] else np.zeros_like(wall)
    how = writer_kind()
    # wall_s runs from the previous step's end to this one's: the previous step's recording (the
    # results hand-over, or the append itself with the sync writer) is inside it
    over = wall - ff - nfmax
    skip = min(20, len(over) // 10)  # warm-up (first publishes declare the keys, caches fill)
    o, b = over[skip:], br[skip:]
    ms = lambda a, q: 1e3 * float(np.percentile(a, q))  # noqa: E731
    return dict(writer=how, write_median=ms(wr[skip:], 50), mode=mode, zones=zones, steps=len(wall), median=ms(o, 50), p99=ms(o, 99), worst=1e3 * float(o.max()),
                broker_median=ms(b, 50), solver_median=1e3 * float(np.median((ff + nfmax)[skip:])),
                share=float(o.sum() / wall.sum()), total_s=total)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--zones", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--modes", nargs="+", default=["two-way", "none"])
    ap.add_argument("--out", default="/tmp/wc-bench")
    a = ap.parse_args(argv)
    rows = []
    for mode in a.modes:
        for z in (a.zones if mode != "none" else [0]):
            r = one(a.steps, z, mode, Path(a.out) / f"{mode}-{z}")
            rows.append(r)
            print(r, file=sys.stderr)
    print(f"\nmachine: {platform.node()} {platform.machine()} {os.cpu_count()} CPUs, {platform.platform()}, "
          f"Python {platform.python_version()}; load average {os.getloadavg()[0]:.1f}")
    print(f"command: python bench/coupling_overhead.py --steps {a.steps} --zones {' '.join(map(str, a.zones))} "
          f"--modes {' '.join(a.modes)}\n")
    from wavecouple.services.bench import markdown_table
    print(markdown_table(
        ["results writer", "mode", "zones", "steps", "overhead median (ms)", "p99 (ms)", "worst (ms)",
         "broker maths median (ms)", "results append median (ms)"],
        [[r["writer"], r["mode"], r["zones"], r["steps"], f"{r['median']:.2f}", f"{r['p99']:.2f}", f"{r['worst']:.1f}",
          f"{r['broker_median']:.2f}", f"{r['write_median']:.2f}"] for r in rows]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
