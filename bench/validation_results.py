"""bench/RESULTS_validation.md: one section per validation bench script, each
replaced in place between HTML comment markers when its script runs again."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

RESULTS = Path(__file__).resolve().parent / "RESULTS_validation.md"
HEAD = ("# Validation benches\n\nWritten by bench/validation_*.py; the campaign itself is "
        "`wavecouple validate` (services/validation/campaign.py), its paper-preset result is VALIDATION.md.\n")


def write_section(name: str, body: str) -> Path:
    """Replace this script's section (``## name`` and ``body``) of bench/RESULTS_validation.md."""
    from wavecouple.services.bench import replace_section
    return replace_section(RESULTS, name, f"## {name}\n\n{body}", head=HEAD)


def publish(name: str, lines: list[str]) -> int:
    """Write ``lines`` as this script's section, print where and what; the script's exit code (0)."""
    print(write_section(name, "\n".join(lines)))
    print("\n".join(lines))
    return 0


def cached(path: Path, key: str, make: Callable[[], Any]) -> Any:
    """``make()``'s result, kept in ``path`` (JSON ``{key, result}``) and reused while ``key`` is the same:
    the bench runs that take minutes are not made again when only the analysis changes."""
    path = Path(path)
    if path.exists():
        old = json.loads(path.read_text())
        if old.get("key") == key:
            return old["result"]
    from wavecouple.services.validation.render import json_clean
    res = make()
    path.write_text(json.dumps(json_clean(dict(key=key, result=res))))
    return res
