"""bench/RESULTS_validation.md: one section per validation bench script, each
replaced in place between HTML comment markers when its script runs again."""
from __future__ import annotations

import re
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "RESULTS_validation.md"
HEAD = ("# Validation benches (issue 6)\n\nWritten by bench/validation_*.py; the campaign itself is "
        "`wavecouple validate` (services/broker/validate.py), its paper-preset result is VALIDATION.md.\n")


def write_section(name: str, body: str) -> Path:
    text = RESULTS.read_text() if RESULTS.exists() else HEAD
    start, end = f"<!-- {name} -->", f"<!-- /{name} -->"
    block = f"{start}\n## {name}\n\n{body.rstrip()}\n{end}"
    pat = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
    text = pat.sub(lambda _: block, text) if pat.search(text) else text.rstrip() + "\n\n" + block + "\n"
    RESULTS.write_text(text)
    return RESULTS
