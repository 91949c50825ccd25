"""Print the pins of deploy/constraints.txt: every run-time dependency of the installed wavecouple (and of
its export extra), at the versions installed here. Run it in an environment whose test suite passed:
    python deploy/constraints.py > deploy/constraints.txt
"""
import importlib.metadata as md
import re
import sys

EXTRAS = ("export",)


def closure(name, seen, extras=()):
    key = name.lower().replace("_", "-")
    if key in seen:
        return
    try:
        dist = md.distribution(name)
    except md.PackageNotFoundError:
        return
    seen[key] = dist.version
    for req in dist.requires or []:
        extra = re.search(r'extra\s*==\s*["\']([^"\']+)', req)
        if extra and extra.group(1) not in extras:
            continue
        closure(re.split(r"[ ;<>=!\[~(]", req)[0], seen)


seen = {}
closure("wavecouple", seen, EXTRAS)
seen.pop("wavecouple", None)
print(f"# The tested environment of the image (Python {sys.version_info.major}.{sys.version_info.minor}, linux): every "
      "run-time dependency\n# of wavecouple and its export extra, pinned. Regenerate: python deploy/constraints.py > "
      "deploy/constraints.txt")
print("\n".join(f"{k}=={v}" for k, v in sorted(seen.items())))
