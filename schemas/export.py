"""Write the JSON Schema of every message and of the scene to ``schemas/json/*.json``.

``python -m wavecouple.schemas.export`` regenerates them; ``python -m wavecouple.schemas.export --check`` exits 1 when
any file is stale (tests/test_messages.py runs the same check).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

JSON_DIR = Path(__file__).resolve().parent / "json"


def schemas() -> dict[str, dict]:
    """file name → JSON Schema document."""
    from wavecouple.schemas.messages import MESSAGES, SCHEMA_VERSION
    from wavecouple.schemas.scene import Scene

    out = {"scene.json": Scene.model_json_schema()}
    for kind, cls in MESSAGES.items():
        doc = cls.model_json_schema()
        doc["$comment"] = (f"wavecouple wire message '{kind}', schema_version {SCHEMA_VERSION}; msgpack on the wire, "
                           "numpy arrays as msgpack ext type 1 [dtype, shape, bytes]")
        out[f"message.{kind}.json"] = doc
    return out


def render(doc: dict) -> str:
    return json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def stale(json_dir: Path = JSON_DIR) -> list[str]:
    """Names of the files that are missing, differ, or should not be there."""
    want = {name: render(doc) for name, doc in schemas().items()}
    bad = [n for n, text in want.items() if not (json_dir / n).exists() or (json_dir / n).read_text() != text]
    bad += [p.name for p in json_dir.glob("*.json") if p.name not in want]
    return sorted(bad)


def write(json_dir: Path = JSON_DIR) -> list[Path]:
    json_dir.mkdir(parents=True, exist_ok=True)
    want = schemas()
    for p in json_dir.glob("*.json"):
        if p.name not in want:
            p.unlink()
    paths = []
    for name, doc in want.items():
        p = json_dir / name
        p.write_text(render(doc))
        paths.append(p)
    return paths


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--check" in argv:
        bad = stale()
        if bad:
            print("stale JSON Schema files (run `python -m wavecouple.schemas.export`): " + ", ".join(bad), file=sys.stderr)
            return 1
        print("schemas/json is up to date")
        return 0
    for p in write():
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
