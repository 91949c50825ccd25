"""``wavecouple bench``: run the speed campaign in ``bench/`` and gather its results into BENCHMARKS.md.

The speed campaign is the scripts of :data:`SPEED`, run one after another with their defaults (or, with
``--quick``, the small sizes named there: a smoke run that checks they work, not figures to keep); they print
their tables, and ``nearfield_speed.py`` (full runs only) appends its figures to ``bench/RESULTS_nearfield.md``.
Every other ``bench/*.py`` (validation, stability, the piston, PySPH) takes its own arguments and is run
alone, as its docstring says.  Last, the ``bench/RESULTS_<part>.md`` files are concatenated, in a fixed order,
under a header, into ``BENCHMARKS.md`` (or ``--out FILE``).
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
ORDER = ("farfield", "nearfield", "coupling", "validation")
# script -> its arguments under --quick (a smoke run; the full run uses each script's defaults)
SPEED = {
    "farfield_speed.py": ["--nx", "101", "201", "--steps", "10"],
    "nearfield_speed.py": ["--sizes", "10000", "--threads", "1", "--steps", "3", "--reps", "1", "--no-write"],
    "coupling_overhead.py": ["--steps", "100", "--zones", "1", "--modes", "two-way"],
    "zenoh_roundtrip.py": ["--n", "100", "--gaps-ms", "0", "5"],
}


def parse_variants(values, *, base: bool = True) -> list[tuple[str, dict]]:
    """The runs a bench script's ``--variant TAG:JSON`` options ask for: ("base", {}) first unless ``base`` is
    False, then (TAG, the JSON object) per option.  Exits with a message naming the option and the fix when one
    is not TAG followed by a JSON object."""
    import json
    runs = [("base", {})] if base else []
    for v in values:
        tag, sep, js = v.partition(":")
        try:
            kw = json.loads(js) if sep else None
        except json.JSONDecodeError as e:
            raise SystemExit(f"--variant {v!r}: {js!r} is not JSON ({e}); e.g. --variant 'noav:{{\"alpha\": 0.0}}'")
        if not isinstance(kw, dict):
            raise SystemExit(f"--variant {v!r}: need TAG:{{JSON object}}, e.g. --variant 'noav:{{\"alpha\": 0.0}}'")
        runs.append((tag, kw))
    return runs


def results_files() -> list[Path]:
    files = sorted(BENCH.glob("RESULTS_*.md"))
    rank = {name: i for i, name in enumerate(ORDER)}
    return sorted(files, key=lambda p: (rank.get(p.stem.removeprefix("RESULTS_"), len(ORDER)), p.name))


def merge(out: Path) -> Path:
    parts = ["# Benchmarks\n",
             "Figures, the command that gave them and the machine, per part. Regenerate with "
             "`wavecouple bench` (runs the speed scripts, then merges `bench/RESULTS_*.md` here), "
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
        for name, quick_args in SPEED.items():
            cmd = [sys.executable, str(BENCH / name)] + (quick_args if quick else [])
            print(f"== {' '.join(cmd)}", flush=True)
            t0 = time.perf_counter()
            r = subprocess.run(cmd, cwd=ROOT)
            print(f"== {name}: exit {r.returncode} in {time.perf_counter() - t0:.1f} s", flush=True)
            rc = rc or r.returncode
    path = merge(out or ROOT / "BENCHMARKS.md")
    print(f"wrote {path}")
    return 1 if rc else 0
