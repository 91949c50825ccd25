"""wavecouple: a coupled numerical wave flume (fully nonlinear potential flow far field + SPH near field).

The short API::

    import wavecouple as wc
    scene = wc.load_scene("wave2_stokes2_quick", overrides=["run.duration=4"])   # a shipped scene or a path
    res = wc.run(scene, "runs/quick")        # the embedded coupled run; returns its results
    res = wc.open_results("runs/quick/results.h5")
    res.gauge_time, res.gauge_x, res.gauge_eta  # s, m, m (nt, n_gauges)

The parts (``docs/architecture.md``): ``wavecouple.schemas`` (scene and message formats),
``wavecouple.services.farfield`` / ``.nearfield`` (the two solvers), ``.broker`` (the coupled run),
``.validation`` (the accuracy campaign), ``wavecouple.scenes`` (the shipped scenes).
"""
from __future__ import annotations

from pathlib import Path

__version__ = "0.1.0"
__all__ = ["load_scene", "run", "open_results", "shipped_scenes", "RunFailed", "__version__"]


class RunFailed(RuntimeError):
    """A coupled run that did not complete; ``out`` holds its (readable) results and logs."""

    def __init__(self, message: str, out: Path):
        super().__init__(message)
        self.out = Path(out)


def shipped_scenes() -> list[str]:
    """Names of the scenes installed with the package (``wavecouple scenes``)."""
    from wavecouple import scenes

    return scenes.names()


def _scene_file(path_or_name) -> Path:
    p = Path(path_or_name)
    if p.exists():
        return p
    from wavecouple import scenes

    try:
        return scenes.path(str(path_or_name))
    except KeyError:
        raise FileNotFoundError(f"scene {str(path_or_name)!r}: no such file, and no shipped scene of that name "
                                f"(shipped: {', '.join(scenes.names())})") from None


def load_scene(path, overrides=()):
    """Read and validate a scene: ``path`` a TOML file or a shipped scene's name; ``overrides`` ``"key=value"``
    strings as ``--set`` takes them.  Returns the validated :class:`wavecouple.schemas.scene.Scene`; raises
    :class:`wavecouple.schemas.scene.SceneError` listing every problem."""
    from wavecouple.schemas.scene import load_scene as _load

    return _load(_scene_file(path), list(overrides))[0]


def run(scene, out, *, progress: bool = False, report: bool = True, checkpoint_every: int | None = None,
        resume=None):
    """The embedded coupled run of ``scene`` (a Scene, a path or a shipped scene's name) into the folder ``out``:
    a local router on 127.0.0.1 and one process per service, as ``wavecouple run``.  Returns
    :func:`open_results` of ``out/results.h5``; raises :class:`RunFailed` (results so far stay readable)."""
    from wavecouple.services.broker.run import run_scene

    if not hasattr(scene, "model_dump"):
        scene = load_scene(scene)
    out = Path(out)
    rc = run_scene(scene, out, progress=progress, report=report, checkpoint_every=checkpoint_every,
                   resume=Path(resume) if resume else None)
    if rc != 0:
        raise RunFailed(f"run of {scene.name} failed (exit {rc}); logs in {out / 'logs'}", out)
    return open_results(out / "results.h5")


def open_results(path):
    """A results.h5 (or its run folder) read as far as it goes: status, scene, gauges (``gauge_time`` s,
    ``gauge_x`` m, ``gauge_eta`` m), zones (time, x, eta_sph, eta, bodies) — :class:`RunData`; problems in
    ``.notes``."""
    from wavecouple.services.broker.reading import open_results as _open

    return _open(path)
