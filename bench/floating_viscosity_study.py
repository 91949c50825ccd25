"""The FLOAT case (the floating section against the laboratory) under other SPH settings of its zone: what the
artificial viscosity, in the fluid and against the walls, does to the heave and roll the tank measured.

Each variant is ``TAG:JSON``, the JSON a table of the zone's ``sph`` options (``alpha``, ``visco_bound_factor``,
...; ``periods``: this variant's own, s) set on top of the preset's scene (scenes/floating_section*.toml), run through
services/validation/floating_section.py as ``wavecouple validate --cases FLOAT --set zones.0.sph.KEY=VALUE``
would: one coupled run and one far-field-alone run per period.

    python bench/floating_viscosity_study.py [--preset fine] [--periods 1.072 1.158 1.210]
        [--variant 'TAG:{"alpha": 0}' ...] [--out DIR] [--write]

The scene as shipped ("base") comes first.  Runs are kept under ``--out`` (default a folder in the system's
temporary directory) and reused when their scene is the same; ``--write`` rewrites the table in
bench/RESULTS_floating.md (then ``wavecouple bench --merge-only`` for BENCHMARKS.md).
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from wavecouple.services.bench import parse_variants, write_table  # noqa: E402
from wavecouple.services.validation import floating_section as F  # noqa: E402

RESULTS = ROOT / "bench" / "RESULTS_floating.md"


def row(tag: str, v: dict) -> str:
    sph, tk = v.get("sph") or {}, v.get("tank") or {}
    mp, tp = v.get("probes") or {}, tk.get("probes") or {}
    inc = v.get("incident_sph")
    return (f"| {tag} | {sph.get('alpha', 0.01):g} | {sph.get('visco_bound_factor', 1.0):g} | {v['period']:.3f} | "
            f"**{v['heave']:.3f}** | {tk.get('heave', float('nan')):.3f} | **{100 * v['heave_err']:+.1f} %** | "
            f"**{v['roll']:.2f}** | {tk.get('roll', float('nan')):.2f} | **{100 * v['roll_err']:+.1f} %** | "
            f"{F._f(inc, '.3f')} | {F._pct(None if inc is None else v['heave'] / inc / tk['heave'] - 1)} / "
            f"{F._pct(None if inc is None else v['roll'] / inc / tk['roll'] - 1)} | "
            f"{F._f(mp.get('up'), '.2f')} / {F._f(mp.get('down'), '.2f')} | {F._f(tp.get('up'), '.2f')} / "
            f"{F._f(tp.get('down'), '.2f')} | {v.get('wall_coupled_s', 0):.0f} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="fine", choices=("quick", "fine"))
    ap.add_argument("--periods", type=float, nargs="+", default=None, help="s (default the preset's)")
    ap.add_argument("--variant", action="append", default=[], help="TAG:JSON of the zone's sph options")
    ap.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "wavecouple-float-viscosity")
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    variants = parse_variants(a.variant)
    periods = tuple(a.periods) if a.periods else F.PERIODS[a.preset]
    L = ["| variant | alpha | visco_bound_factor | T (s) | heave/a: model | tank | model − tank | roll/a (rad/m): "
         "model | tank | model − tank | the body's incident wave in the SPH / a_I | heave / roll − tank, per that "
         "wave | the wave 1.5 m up / downstream / a_I: model | tank | wall (s) |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for tag, opts in variants:
        opts = dict(opts)
        these = tuple(float(T) for T in opts.pop("periods", periods))
        extra = [f"zones.0.sph.{k}={json.dumps(v)}" for k, v in opts.items()]
        r = F.run_case(a.preset, a.out / a.preset / tag, extra=extra, reuse=True, periods=these)
        for key, v in sorted(r["periods"].items()):
            if "error" in v:
                L.append(f"| {tag} | failed at {key} s: {v['error'][:120]} |" + " |" * 13)
                continue
            L.append(row(tag, v))
            print(L[-1], flush=True)
    print("\n".join(L))
    if a.write:
        cmd = "python bench/floating_viscosity_study.py " + shlex.join(argv if argv is not None else sys.argv[1:])
        write_table(RESULTS, f"float-viscosity-{a.preset}", cmd, L)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
