"""The shipped scenes (TOML), installed with the package: ``wavecouple scenes`` lists them and
``wavecouple run NAME`` runs one by name from any directory."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["names", "path"]


def names() -> list[str]:
    """The shipped scenes' names (file names without ``.toml``), sorted."""
    return sorted(p.name[:-5] for p in resources.files(__name__).iterdir() if p.name.endswith(".toml"))


def path(name: str) -> Path:
    """The file of the shipped scene ``name`` (with or without ``.toml``); KeyError naming the choices."""
    stem = name[:-5] if name.endswith(".toml") else name
    p = resources.files(__name__) / f"{stem}.toml"
    if not p.is_file():
        raise KeyError(f"no shipped scene {name!r}: choose one of {', '.join(names())} (wavecouple scenes)")
    return Path(str(p))
