"""``wavecouple bench``: run the speed campaign in ``bench/`` and gather its results into BENCHMARKS.md.

The speed campaign is the scripts of :data:`SPEED`, run one after another with their defaults (or, with
``--quick``, the small sizes named there: a smoke run that checks they work, not figures to keep); they print
their tables, and ``nearfield_speed.py`` (full runs only) replaces the speed section of ``bench/RESULTS_nearfield.md``.
Every other ``bench/*.py`` (validation, stability, the piston, PySPH) takes its own arguments and is run
alone, as its docstring says.  Last, the ``bench/RESULTS_<part>.md`` files are concatenated, in a fixed order,
under a header, into ``BENCHMARKS.md`` (or ``--out FILE``).
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import wavecouple.bench as _scripts

BENCH = Path(_scripts.__file__).resolve().parent  # the scripts and the shipped bench/RESULTS_*.md
ORDER = ("farfield", "nearfield", "coupling", "validation")
# script -> its arguments under --quick (a smoke run; the full run uses each script's defaults)
SPEED = {
    "farfield_speed.py": ["--nx", "101", "201", "--steps", "10"],
    "nearfield_speed.py": ["--sizes", "10000", "--threads", "1", "--steps", "3", "--reps", "1", "--no-write"],
    "coupling_overhead.py": ["--steps", "100", "--zones", "1", "--modes", "two-way"],
    "zenoh_roundtrip.py": ["--n", "100", "--gaps-ms", "0", "5"],
}


def replace_section(path: Path, name: str, body: str, *, heading: str = "", head: str = "") -> Path:
    """Put ``body`` between the markers ``<!-- name -->`` and ``<!-- /name -->`` of the results file ``path``,
    in place of what was there (a results file holds current figures only), or at its end, after
    ``heading``, when it has no such block; a new file starts with ``head``."""
    text = path.read_text() if path.exists() else head
    start, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    block = f"{start}\n{body.rstrip()}\n{end}"
    if start in text and end in text:
        text = text[:text.index(start)] + block + text[text.index(end) + len(end):]
    else:
        text = text.rstrip() + "\n\n" + (heading + "\n\n" if heading else "") + block + "\n"
    path.write_text(text)
    return path


def write_table(path: Path, name: str, command: str, lines: list[str]) -> Path:
    """A bench script's table into its results file (:func:`replace_section`): under the command that
    regenerates it, over the machine it ran on (a shared VM: wall times are a loaded machine's)."""
    from wavecouple.services.validation.render import machine_description

    machine = "; ".join(" ".join(x.split()) for x in machine_description().splitlines())
    return replace_section(path, name, "\n".join(
        [f"Command: `{command}`", ""] + list(lines) + ["", f"Machine: {machine} (shared: wall times are a loaded machine's)."]))


def markdown_table(columns: list[str], rows: list[list]) -> str:
    """A markdown table: a header, its rule and one line per row (cells already formatted)."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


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


def run_variants(values, base_kwargs: dict, run, *, base: bool = True):
    """(tag, ``run(**base_kwargs | the variant's keywords)``) for each run of :func:`parse_variants`, in order."""
    for tag, kw in parse_variants(values, base=base):
        yield tag, run(**{**base_kwargs, **kw})


def _checkout() -> Path | None:
    """The source checkout's root when the scripts are a checkout's bench/ (an editable install), else None."""
    root = BENCH.parent
    return root if (root / "pyproject.toml").is_file() else None


def results_files(fresh: Path | None = None) -> list[Path]:
    """One RESULTS_<part>.md per part: the one in ``fresh`` (this run's) where it has one, else the shipped one."""
    files = {p.name: p for p in BENCH.glob("RESULTS_*.md")}
    if fresh is not None:
        files.update({p.name: p for p in fresh.glob("RESULTS_*.md")})
    rank = {name: i for i, name in enumerate(ORDER)}
    return sorted(files.values(), key=lambda p: (rank.get(p.stem.removeprefix("RESULTS_"), len(ORDER)), p.name))


def merge(out: Path, fresh: Path | None = None) -> Path:
    parts = ["# Benchmarks\n",
             "Figures, the command that gave them and the machine, per part. Regenerate with "
             "`wavecouple bench` (runs the speed scripts, then merges `bench/RESULTS_*.md` here), "
             "or run one script alone and then `wavecouple bench --merge-only`.\n"]
    for f in results_files(fresh):
        parts.append(f.read_text().rstrip() + "\n")
    out.write_text("\n".join(parts))
    return out


def run_benchmarks(*, out: Path | None = None, quick: bool = False, merge_only: bool = False) -> int:
    """Run the speed scripts and merge.  In a checkout the results land in bench/ and BENCHMARKS.md at its root;
    from an install, a full run's RESULTS_nearfield.md and BENCHMARKS.md land in the current folder."""
    if not BENCH.is_dir():
        print(f"wavecouple bench: the benchmark scripts are missing at {BENCH}; reinstall wavecouple", file=sys.stderr)
        return 3
    root = _checkout()
    work = root if root is not None else Path.cwd()
    fresh = None if root is not None else work
    rc = 0
    if not merge_only:
        for name, quick_args in SPEED.items():
            extra = quick_args if quick else []
            if not quick and name == "nearfield_speed.py" and fresh is not None:
                extra = ["--out", str(fresh / "RESULTS_nearfield.md")]
            cmd = [sys.executable, str(BENCH / name)] + extra
            print(f"== {' '.join(cmd)}", flush=True)
            t0 = time.perf_counter()
            r = subprocess.run(cmd, cwd=work)
            print(f"== {name}: exit {r.returncode} in {time.perf_counter() - t0:.1f} s", flush=True)
            rc = rc or r.returncode
    path = merge(out or work / "BENCHMARKS.md", fresh)
    print(f"wrote {path}")
    return 1 if rc else 0
