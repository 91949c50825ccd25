"""``wavecouple bench``: run the speed campaign in ``bench/`` and gather its results into BENCHMARKS.md.

Each ``bench/<name>.py`` script is runnable on its own (``python bench/<name>.py [--quick]``)
and writes its figures, the command and the machine into ``bench/RESULTS_<part>.md``;
this command runs them one after another and concatenates those files, in a fixed
order, under a header, into ``BENCHMARKS.md`` (or ``--out FILE``).
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
ORDER = ("farfield", "nearfield", "coupling", "validation")


def results_files() -> list[Path]:
    files = sorted(BENCH.glob("RESULTS_*.md"))
    rank = {name: i for i, name in enumerate(ORDER)}
    return sorted(files, key=lambda p: (rank.get(p.stem.removeprefix("RESULTS_"), len(ORDER)), p.name))


def merge(out: Path) -> Path:
    parts = ["# Benchmarks\n",
             "Figures, the command that gave them and the machine, per part. Regenerate with "
             "`wavecouple bench` (runs every `bench/*.py`, then merges `bench/RESULTS_*.md` here) "
             "or run one script alone and then `wavecouple bench --merge-only`.\n"]
    for f in results_files():
        parts.append(f.read_text().rstrip() + "\n")
    out.write_text("\n".join(parts))
    return out


def run_benchmarks(*, out: Path | None = None, quick: bool = False, merge_only: bool = False) -> int:
    if not BENCH.is_dir():
        print(f"wavecouple bench: no bench/ folder at {BENCH} (benchmarks run from a source checkout)", file=sys.stderr)
        return 3
    rc = 0
    if not merge_only:
        for script in sorted(BENCH.glob("*.py")):
            if script.name.startswith("_"):
                continue
            cmd = [sys.executable, str(script)] + (["--quick"] if quick else [])
            print(f"== {' '.join(cmd)}", flush=True)
            t0 = time.perf_counter()
            r = subprocess.run(cmd, cwd=ROOT)
            print(f"== {script.name}: exit {r.returncode} in {time.perf_counter() - t0:.1f} s", flush=True)
            rc = rc or r.returncode
    path = merge(out or ROOT / "BENCHMARKS.md")
    print(f"wrote {path}")
    return 1 if rc else 0
