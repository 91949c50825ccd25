"""The real solvers (services.farfield.build, services.nearfield.build) behind the services, as
separate OS processes over loopback Zenoh: tiny scenes, a few coupling steps each."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from services.broker.fakes import tiny_scene

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def run(tmp: Path, scene: dict, timeout=400):
    p = tmp / "scene.json"
    p.write_text(json.dumps(scene))
    out = tmp / "out"
    r = subprocess.run([sys.executable, "-m", "services.broker.run", str(p), "--out", str(out), "--no-report",
                        "--no-progress"], capture_output=True, text=True, timeout=timeout)
    return r, out


@pytest.mark.parametrize("mode, zones", [("two-way", 1), ("two-way", 2), ("one-way", 1), ("none", 1)])
def test_real_solvers_complete(tmp_path, mode, zones):
    scene = tiny_scene(mode, zones, duration=0.15, timeout_s=300)
    r, out = run(tmp_path, scene)
    assert r.returncode == 0, r.stderr[-3000:]
    with h5py.File(out / "results.h5", "r") as f:
        assert f.attrs["status"] == "complete"
        assert f["gauges/eta"].shape == (3, 3) and np.isfinite(f["gauges/eta"][:]).all()
        if mode == "none":
            assert len(f["zones"]) == 0
            return
        for i in range(zones):
            g = f[f"zones/z{i + 1}"]
            x = g["x"][:]
            assert x[0] >= scene["zones"][i]["x"][0] - 1e-9 and x[-1] <= scene["zones"][i]["x"][1] + 1e-9
            eta, eta_ff = g["eta"][:], g["eta_ff"][:]
            assert np.isfinite(eta).all()
            # still water at the start of a ramped wave: every surface stays within a few mm of zero
            assert np.abs(eta).max() < 0.01 and np.abs(g["eta_sph"][:][:, 2:-2]).max() < 0.02
            np.testing.assert_allclose(eta[:, 0], eta_ff[:, 0], atol=1e-12)   # relaxation: far field at the edges
            assert g.attrs["particles"] > 100 and g.attrs["substeps"] > 3
