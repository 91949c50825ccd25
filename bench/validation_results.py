"""bench/RESULTS_validation.md: one section per validation bench script, each
replaced in place between HTML comment markers when its script runs again."""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Callable

RESULTS = Path(__file__).resolve().parent / "RESULTS_validation.md"
HEAD = ("# Validation benches\n\nWritten by bench/validation_*.py; the campaign itself is "
        "`wavecouple validate` (services/validation/campaign.py), its paper-preset result is VALIDATION.md.\n")


def write_section(name: str, body: str) -> Path:
    text = RESULTS.read_text() if RESULTS.exists() else HEAD
    start, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    block = f"{start}\n## {name}\n\n{body.rstrip()}\n{end}"
    pat = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
    text = pat.sub(lambda _: block, text) if pat.search(text) else text.rstrip() + "\n\n" + block + "\n"
    RESULTS.write_text(text)
    return RESULTS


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
