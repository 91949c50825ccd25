"""The package's layering, read from the source (ast), not from what happens to be imported at run time.

* The broker (``services/broker/``) talks to the solvers only through messages: it imports neither
  ``wavecouple.services.farfield`` nor ``wavecouple.services.nearfield``, at module level or inside
  a function (docs/architecture.md).
* No module in ``services/broker/`` is over ``MAX_LINES`` lines.
* Nothing imports a top-level ``services`` or ``schemas`` package: the only import name is
  ``wavecouple`` (the folders are mapped onto it by pyproject's package-dir), and a module named
  as a string (``python -m ...``, ``importlib.import_module``, ``module:function`` factories) is
  spelled the same way.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BROKER = ROOT / "services" / "broker"
SOLVERS = ("wavecouple.services.farfield", "wavecouple.services.nearfield")
MAX_LINES = 600
SKIP_DIRS = {".git", ".hypothesis", "build", "dist", "__pycache__", ".venv", "venv", ".pytest_cache"}
# a dotted module path in a string, optionally with ':attr' (factories): "services.farfield.service"
TOP_LEVEL_MODULE_STRING = re.compile(r"^(services|schemas)(\.[A-Za-z_]\w*)+(:[A-Za-z_]\w*)?$")


def python_files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*.py")
                  if not any(part in SKIP_DIRS or part.endswith(".egg-info") for part in p.relative_to(ROOT).parts))


def package_of(path: Path) -> str:
    """The dotted package a file lives in, under the installed names (services/ → wavecouple.services)."""
    rel = path.relative_to(ROOT).with_suffix("").parts[:-1]
    if rel and rel[0] in ("services", "schemas", "scenes"):
        rel = ("wavecouple",) + rel
    return ".".join(rel)


def imported_modules(path: Path, text: str | None = None) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the file (or in ``text`` as though it were that
    file), wherever it stands (functions too), relative imports resolved, ``from pkg import mod``
    counted as ``pkg.mod`` as well as ``pkg``, and ``import_module('name')`` calls."""
    text = path.read_text(encoding="utf-8") if text is None else text
    tree = ast.parse(text, filename=str(path))
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package_of(path).split(".")
                base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
            out += [(node.lineno, f"{mod}.{a.name}") for a in node.names if a.name != "*"]
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and (getattr(node.func, "attr", None) == "import_module"
                   or getattr(node.func, "id", None) in ("import_module", "__import__"))):
            out.append((node.lineno, node.args[0].value))
    return out


def is_under(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def test_the_files_are_found():
    assert (BROKER / "run.py").exists() and len(python_files(BROKER)) >= 5
    assert package_of(BROKER / "run.py") == "wavecouple.services.broker"


def test_resolving_imports():
    """The checker itself: relative imports, `from pkg import mod`, imports in functions, import_module."""
    src = ("from ..farfield import build\n"
           "def f():\n    from wavecouple.services import nearfield\n"
           "    import importlib; importlib.import_module('wavecouple.services.farfield.solver')\n")
    mods = [m for _, m in imported_modules(BROKER / "probe.py", src)]
    assert "wavecouple.services.farfield.build" in mods
    assert "wavecouple.services.nearfield" in mods
    assert "wavecouple.services.farfield.solver" in mods
    top = "services"  # joined at run time, so that this file does not trip its own check
    assert TOP_LEVEL_MODULE_STRING.match(top + ".farfield.service")
    assert TOP_LEVEL_MODULE_STRING.match(top + ".broker.fakes:farfield")
    assert not TOP_LEVEL_MODULE_STRING.match("wavecouple.services.farfield.service")
    assert not TOP_LEVEL_MODULE_STRING.match("services (far field, near field) and the broker.")


@pytest.mark.parametrize("path", python_files(BROKER), ids=lambda p: p.name)
def test_the_broker_does_not_import_the_solvers(path):
    bad = [f"{path.relative_to(ROOT)}:{line}: {mod}" for line, mod in imported_modules(path)
           if any(is_under(mod, s) for s in SOLVERS)]
    assert not bad, "the broker imports a solver package (it must only message it):\n" + "\n".join(bad)


@pytest.mark.parametrize("path", python_files(BROKER), ids=lambda p: p.name)
def test_broker_modules_are_small(path):
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(ROOT)} has {n} lines (at most {MAX_LINES}): split it"


def test_nothing_imports_a_top_level_services_or_schemas():
    bad = []
    for path in python_files(ROOT):
        rel = path.relative_to(ROOT)
        for line, mod in imported_modules(path):
            if mod.split(".")[0] in ("services", "schemas"):
                bad.append(f"{rel}:{line}: import {mod}")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                    and TOP_LEVEL_MODULE_STRING.match(node.value)):
                bad.append(f"{rel}:{node.lineno}: module string {node.value!r}")
    assert not bad, "use the package name wavecouple (wavecouple.services..., wavecouple.schemas...):\n" + "\n".join(bad)
