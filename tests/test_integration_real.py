"""The real solvers (wavecouple.services.farfield.build, wavecouple.services.nearfield.build) behind the services, as
separate OS processes over loopback Zenoh: tiny scenes, a few coupling steps each."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from wavecouple.services.broker.fakes import tiny_scene

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def run(tmp: Path, scene: dict, timeout=400):
    p = tmp / "scene.json"
    p.write_text(json.dumps(scene))
    out = tmp / "out"
    r = subprocess.run([sys.executable, "-m", "wavecouple.services.broker.run", str(p), "--out", str(out), "--no-report",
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


def test_resume_from_checkpoint_continues_bit_identically(tmp_path, cached_kernels):
    """A run checkpointed after step 3 and resumed from there (results.h5 cut back to 3 steps, every
    service restored from its own file) ends with the same results.h5 series as the uninterrupted run."""
    import shutil

    scene = tiny_scene("two-way", 1, duration=0.3, timeout_s=300)
    cached_kernels(scene)
    p = tmp_path / "scene.json"
    p.write_text(json.dumps(scene))
    out = tmp_path / "full"
    cmd = [sys.executable, "-m", "wavecouple.services.broker.run", str(p), "--no-report", "--no-progress"]
    r = subprocess.run(cmd + ["--out", str(out), "--checkpoint-at", "3"], capture_output=True, text=True, timeout=400)
    assert r.returncode == 0, r.stderr[-3000:]
    assert sorted(q.name for q in (out / "checkpoint-3").iterdir()) == ["broker.json", "farfield.h5",
                                                                       "nearfield-z1.h5"]
    again = tmp_path / "again"
    shutil.copytree(out, again)
    r = subprocess.run(cmd + ["--out", str(again), "--resume", str(again / "checkpoint-3")],
                       capture_output=True, text=True, timeout=400)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "resumed from" in r.stderr
    keys = ["gauges/time", "gauges/eta", "zones/z1/eta_sph", "zones/z1/eta", "zones/z1/phi",
            "zones/z1/layer_left", "zones/z1/layer_right", "zones/z1/substeps"]
    with h5py.File(out / "results.h5", "r") as a, h5py.File(again / "results.h5", "r") as b:
        assert b.attrs["status"] == "complete" and int(b.attrs["steps"]) == 6
        assert json.loads(b.attrs["resumed"])[0]["steps"] == 6
        for k in keys:
            assert a[k].shape == b[k].shape, k
            assert np.array_equal(a[k][:], b[k][:], equal_nan=True), k
    # a checkpoint of another scene is refused with the reason, and results.h5 is left alone
    other = dict(scene, run=dict(scene["run"], duration=0.35))
    p.write_text(json.dumps(other))
    r = subprocess.run(cmd + ["--out", str(again), "--resume", str(again / "checkpoint-3")],
                       capture_output=True, text=True, timeout=400)
    assert r.returncode != 0 and "checkpoint of scene" in r.stderr, r.stderr[-2000:]
    with h5py.File(again / "results.h5", "r") as b:
        assert int(b.attrs["steps"]) == 6 and b.attrs["status"] == "complete"


def test_floating_body_footprint_is_not_returned_as_a_surface(tmp_path):
    """A zone with a floating box (real solvers, two-way): under the body the near field reports no free
    surface (NaN: its gauge would read the hull, 0.1 m down, and the far field would then be sent a
    hole down to the draft, which broke wec_quick within 6 steps); the returned surface bridges the
    footprint from the SPH surface either side."""
    scene = tiny_scene("two-way", 1, duration=0.15, bodies=True, timeout_s=300)
    r, out = run(tmp_path, scene)
    assert r.returncode == 0, r.stderr[-3000:]
    body = scene["zones"][0]["bodies"][0]
    with h5py.File(out / "results.h5", "r") as f:
        g = f["zones/z1"]
        x, es, eta = g["x"][:], g["eta_sph"][:], g["eta"][:]
    under = np.abs(x - body["x"]) < 0.5 * body["width"] - 1e-9
    assert under.any() and np.isnan(es[:, under]).all()
    assert np.isfinite(es[:, np.abs(x - body["x"]) > 0.5 * body["width"] + 0.05]).all()
    assert np.abs(eta).max() < 0.01            # nothing like the draft (0.1 m) reaches the far field
    ok = np.isfinite(es[0])
    bridge = np.array([np.interp(x, x[ok], row[ok]) for row in es])
    np.testing.assert_allclose(eta[:, under], bridge[:, under], atol=2e-3)   # up to the filter's reach
