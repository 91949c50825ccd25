"""Validation against laboratory experiments: one module per experiment, each a case of
``wavecouple validate --cases``.

Every case module exposes

* ``run_case(preset, out_dir, extra=None, log=..., reuse=False) -> dict``: run the case's
  scenes at the preset's resolution into ``out_dir/<case>/`` and compare with the measured
  records; the dict holds ``ok`` (bool), the comparison and the run walls (``wall_s``);
  ``log`` takes each progress line (default: the ``wavecouple.validation`` logger's info);
* ``render(result) -> list[str]``: its section of validation.md (markdown lines).

The measured records travel with the package in ``data/`` (each file's provenance in
``data/README.md``).
"""
from __future__ import annotations

import importlib
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data"

# case name → module (under wavecouple.services.validation)
EXPERIMENT_CASES = {"BAR": "submerged_bar", "FLOAT": "floating_section"}


def case_module(name: str):
    """The module of experiment case ``name`` (a key of :data:`EXPERIMENT_CASES`)."""
    return importlib.import_module(f"{__name__}.{EXPERIMENT_CASES[name]}")
