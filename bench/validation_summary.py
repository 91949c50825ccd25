"""Compose the top-level VALIDATION.md from a campaign folder's validation.md and the
sections of bench/RESULTS_validation.md (paper cost, stability, convergence).

    python bench/validation_summary.py CAMPAIGN_DIR [--preset-note TEXT]
"""
from __future__ import annotations

import argparse
import re
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("campaign")
    p.add_argument("--preset-note", default="")
    a = p.parse_args(argv)
    camp = Path(a.campaign)
    md = (camp / "validation.md").read_text()
    # figures next to VALIDATION.md
    for png in ("fig8.png", "wec.png"):
        if (camp / png).exists():
            shutil.copy(camp / png, HERE / f"validation_{png}")
            md = md.replace(f"]({png})", f"](bench/validation_{png})")
    md = re.sub(r"^# .*\n", "", md, count=1)
    res = (HERE / "RESULTS_validation.md").read_text() if (HERE / "RESULTS_validation.md").exists() else ""
    res = re.sub(r"<!-- /?[A-Za-z ]+ -->\n?", "", res)
    res = re.sub(r"^# .*\n", "", res, count=1)
    res = res.replace("\n## ", "\n### ")
    out = ["# VALIDATION", "", a.preset_note.strip(), "", "## The campaign run", "", md.strip(), "",
           "## Benches (bench/RESULTS_validation.md)", "", res.strip(), ""]
    (ROOT / "VALIDATION.md").write_text("\n".join(out))
    print(ROOT / "VALIDATION.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
