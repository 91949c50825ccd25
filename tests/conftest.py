"""Suite-wide settings, applied before any test module imports numpy."""
import os

from wavecouple.services import BLAS_THREADS

# the services' own setting (services.BLAS_THREADS): the in-process far fields of the tests share the
# cores with the service processes they start; the user's setting wins
for _k in BLAS_THREADS:
    os.environ.setdefault(_k, "1")


import json as _json
import subprocess as _subprocess
import sys as _sys

import pytest as _pytest


@_pytest.fixture
def cached_kernels(tmp_path_factory):
    """``cached_kernels(scene)``: run ``scene`` for two coupling steps in child processes first, so that every
    SPH kernel it needs is in numba's cache.  Runs compared bit for bit must both load the kernels from the
    cache: a process that compiled them itself differs at rounding level (1e-7 relative after 0.1 s) from
    one that loaded them, measured on the same machine and sources."""
    def warm(scene) -> None:
        data = scene if isinstance(scene, dict) else scene.model_dump(mode="json")
        data = _json.loads(_json.dumps(data))
        data["run"]["duration"] = 2 * data["farfield"]["dt"]
        d = tmp_path_factory.mktemp("warm")
        (d / "scene.json").write_text(_json.dumps(data))
        r = _subprocess.run([_sys.executable, "-m", "wavecouple.services.broker.run", str(d / "scene.json"),
                             "--out", str(d / "out"), "--no-report", "--no-progress"],
                            capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, r.stderr[-3000:]
    return warm
