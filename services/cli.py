"""The ``wavecouple`` command line (docs/architecture.md).

    wavecouple run SCENE [--out DIR] [--set key=value ...]     (SCENE: a TOML file or a shipped scene's name)
    wavecouple scenes
    wavecouple serve {broker,farfield,nearfield} [--zone NAME] --connect/--listen ENDPOINT [--zenoh-config FILE]
    wavecouple check SCENE [--set key=value ...]
    wavecouple case {still-water,dam-break,piston,decay} [--set key=value ...] --out DIR
    wavecouple validate [--preset quick|fine|paper] [--cases I,II,III,IV,WEC,BAR,FLOAT] [--reuse] --out DIR
    wavecouple bench [--out FILE]

Exit codes: 0 success, 1 the run or check failed, 2 bad input (scene, options),
3 the command needs a part of wavecouple that is not available in this build.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from wavecouple.schemas.scene import SceneError, apply_overrides, load_scene, parse_set

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_UNAVAILABLE = 0, 1, 2, 3


def _err(msg: str) -> None:
    print(f"wavecouple: {msg}", file=sys.stderr)


def _need(module: str, attr: str, what: str):
    """Import ``module.attr`` or explain which part is missing (exit code 3)."""
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        _err(f"{what} is not available in this build ({module}.{attr}: {e})")
        raise SystemExit(EXIT_UNAVAILABLE)


def _scene_path(name: str) -> str:
    """A scene argument: an existing file, else a shipped scene's name (exit 2 naming the choices).
    A name with a folder in it is a file path, left to the loader to report when unreadable."""
    if Path(name).exists() or Path(name).parent != Path("."):
        return name
    from wavecouple import scenes
    try:
        return str(scenes.path(name))
    except KeyError as e:
        _err(f"scene {name!r}: no such file, and {e.args[0]}")
        raise SystemExit(EXIT_BAD_INPUT)


def _load(path: str, sets: list[str]):
    try:
        scene, warnings = load_scene(_scene_path(path), sets)
    except SceneError as e:
        _err(str(e))
        raise SystemExit(EXIT_BAD_INPUT)
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)
    return scene, warnings


def cmd_scenes(a) -> int:
    from wavecouple import scenes
    from wavecouple.schemas.scene import read_scene_dict
    for name in scenes.names():
        d = read_scene_dict(scenes.path(name))
        mode = d.get("coupling", {}).get("mode", "two-way")
        print(f"{name:28s} {mode:8s} {len(d.get('zones', [])) if mode != 'none' else 0} zone(s), "
              f"{d.get('run', {}).get('duration', '?')} s")
    return EXIT_OK


def cmd_check(a) -> int:
    try:
        scene, warnings = load_scene(_scene_path(a.scene), a.set)
    except SceneError as e:
        for p in e.problems:
            print(f"error: {p}")
        print(f"{a.scene}: {len(e.problems)} error(s)")
        return EXIT_FAILED
    for w in warnings:
        print(f"warning: {w}")
    from wavecouple.services.farfield.build import scene_path
    path = scene_path(scene)
    print(f"far field: {path.path} path ({path.reason})")
    print(f"{a.scene}: ok ({scene.name}: {len(scene.zones)} zone(s), mode {scene.coupling.mode}, "
          f"{len(warnings)} warning(s))")
    return EXIT_OK


def cmd_run(a) -> int:
    scene, _ = _load(a.scene, a.set)
    out = Path(a.out) if a.out else Path("runs") / scene.name
    run_scene = _need("wavecouple.services.broker.run", "run_scene", "the coupled run")
    if a.checkpoint_every is not None and a.checkpoint_every < 1:
        print(f"error: --checkpoint-every = {a.checkpoint_every}: give a number of coupling steps >= 1",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    return int(run_scene(scene, out, progress=not a.quiet, report=not a.no_report,
                         checkpoint_every=a.checkpoint_every, resume=Path(a.resume) if a.resume else None))


def cmd_serve(a) -> int:
    if a.role == "broker" and not a.scene:
        _err("serve broker: --scene SCENE.toml is required (the broker sends the scene to the services)")
        return EXIT_BAD_INPUT
    if a.role == "nearfield" and not a.zone:
        _err("serve nearfield: --zone NAME is required (which zone of the scene this service runs)")
        return EXIT_BAD_INPUT
    if not (a.connect or a.listen or a.zenoh_config):
        _err(f"serve {a.role}: give --connect ENDPOINT, --listen ENDPOINT or --zenoh-config FILE "
             "(e.g. --connect tcp/10.0.0.5:7447); multicast discovery is disabled by design")
        return EXIT_BAD_INPUT
    serve = _need("wavecouple.services.serve", "serve", "serving a single service")
    kw = dict(zone=a.zone, connect=a.connect or [], listen=a.listen or [], zenoh_config=a.zenoh_config,
              run_id=a.run_id)
    if a.role == "broker":
        scene, _ = _load(a.scene, a.set)
        kw.update(scene=scene, out_dir=Path(a.out) if a.out else Path("runs") / scene.name)
    return int(serve(a.role, **kw))


def cmd_case(a) -> int:
    run_case = _need("wavecouple.services.nearfield.cases", "run_case", "stand-alone near-field cases")
    try:
        settings = apply_overrides({}, parse_set(a.set))
    except SceneError as e:
        _err(str(e))
        return EXIT_BAD_INPUT
    out = Path(a.out)
    try:
        path = run_case(a.name, settings, out)
    except (ValueError, KeyError) as e:
        _err(f"case {a.name}: {e}")
        return EXIT_BAD_INPUT
    print(f"wrote {path}")
    return EXIT_OK


def cmd_validate(a) -> int:
    validate = _need("wavecouple.services.validation.campaign", "run_validation", "the validation campaign")
    cases = [c.strip() for c in a.cases.split(",")] if a.cases else None
    return int(validate(preset=a.preset, cases=cases, out_dir=Path(a.out), reuse=a.reuse))


def cmd_bench(a) -> int:
    bench = _need("wavecouple.services.bench", "run_benchmarks", "the benchmark campaign")
    return int(bench(out=Path(a.out) if a.out else None, quick=a.quick, merge_only=a.merge_only))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="wavecouple", description="Coupled FNPF + SPH numerical wave flume over Zenoh")
    p.add_argument("--version", action="version", version=f"wavecouple {importlib.import_module('wavecouple').__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    def sets(sp):
        sp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene key (dotted path, TOML value), e.g. --set coupling.mode=none")

    sp = sub.add_parser("run", help="run a whole coupled simulation on the embedded default")
    sp.add_argument("scene")
    sp.add_argument("--out", help="output folder (default runs/<scene name>)")
    sets(sp)
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    sp.add_argument("--no-report", action="store_true", help="skip report.md and plots")
    sp.add_argument("--checkpoint-every", type=int, metavar="N",
                    help="every N coupling steps, every service saves its state into OUT/checkpoint-<step>")
    sp.add_argument("--resume", metavar="DIR",
                    help="continue an interrupted run (same scene, same --out) from its OUT/checkpoint-<step>")
    sp.set_defaults(func=cmd_run)

    sp = sub.add_parser("serve", help="run one service (on any host)")
    sp.add_argument("role", choices=["broker", "farfield", "nearfield"])
    sp.add_argument("--zone", help="zone name (nearfield)")
    sp.add_argument("--connect", action="append", metavar="ENDPOINT", help="Zenoh endpoint to connect to, e.g. tcp/10.0.0.5:7447")
    sp.add_argument("--listen", action="append", metavar="ENDPOINT", help="Zenoh endpoint to listen on (the broker's router)")
    sp.add_argument("--zenoh-config", help="a Zenoh JSON5 configuration file (see deploy/)")
    sp.add_argument("--scene", help="scene file (broker only)")
    sp.add_argument("--out", help="output folder (broker only)")
    sp.add_argument("--run-id", help="run id (default: derived from the scene; services take the broker's)")
    sets(sp)
    sp.set_defaults(func=cmd_serve)

    sp = sub.add_parser("scenes", help="list the shipped scenes (run one by name: wavecouple run NAME)")
    sp.set_defaults(func=cmd_scenes)

    sp = sub.add_parser("check", help="validate a scene and print every problem")
    sp.add_argument("scene")
    sets(sp)
    sp.set_defaults(func=cmd_check)

    sp = sub.add_parser("case", help="run a stand-alone near-field (SPH) case")
    sp.add_argument("name", choices=["still-water", "dam-break", "piston", "decay", "standing-wave"])
    sp.add_argument("--out", required=True)
    sets(sp)
    sp.set_defaults(func=cmd_case)

    sp = sub.add_parser("validate", help="the accuracy campaign (paper's Table III, WEC, reflection)")
    sp.add_argument("--preset", choices=["quick", "fine", "paper"], default="quick",
                    help="quick: CI-sized; fine: the finest SPH dp that fits 2 cores; paper: Table II's dp")
    sp.add_argument("--cases", help="comma-separated subset of I,II,III,IV,WEC (theory and the paper) and BAR,FLOAT "
                    "(laboratory experiments); default all")
    sp.add_argument("--out", required=True)
    sp.add_argument("--reuse", action="store_true",
                    help="keep the finished runs of exactly the same scenes already in --out (re-analyse only)")
    sp.set_defaults(func=cmd_validate)

    sp = sub.add_parser("bench", help="the speed campaign")
    sp.add_argument("--out")
    sp.add_argument("--quick", action="store_true", help="small sizes: a smoke run of the speed scripts, not figures to keep")
    sp.add_argument("--merge-only", action="store_true", help="only merge bench/RESULTS_*.md into BENCHMARKS.md")
    sp.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    import os

    from wavecouple.services import BLAS_THREADS
    for k in BLAS_THREADS:   # before numpy loads its BLAS (services.BLAS_THREADS); the user's setting wins
        os.environ.setdefault(k, "1")
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except SystemExit as e:
        return int(e.code or 0)
    except KeyboardInterrupt:
        _err("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
