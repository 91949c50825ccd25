"""Every shipped scene is also an example: each runs end to end for two coupling steps, on the embedded
default, as a user would run it (``wavecouple run SCENE --set ...``).

What is changed, and why: ``run.duration`` (two far-field steps instead of the scene's seconds); the SPH
``dp`` of a zone finer than 0.04 m is coarsened to 0.04 m (the paper scenes' Table II dp, down to
0.002 m, means up to 1.3 M particles: minutes to build and hours per step on 2 cores); one SPH thread
(the far field shares the 2 cores).  Everything else — flume, wave, far field, zones, bodies, coupling,
gauges — is the scene's own, so a scene that no longer validates, builds or steps fails here.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from wavecouple.schemas.scene import read_scene_dict

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "scenes").glob("*.toml"))
COARSEST_DP = 0.04  # m


def smoke_overrides(data: dict) -> tuple[list[str], int]:
    """--set options for a two-step run of a scene, and the number of steps it will take."""
    dt = float(data["farfield"]["dt"])
    sets = [f"run.duration={2 * dt!r}"]
    if data.get("coupling", {}).get("mode", "two-way") != "none":
        from wavecouple.schemas.scene import Flume
        flume = Flume.model_validate(data["flume"])
        for i, z in enumerate(data.get("zones", [])):
            coarsest = min(COARSEST_DP, 0.25 * flume.depth_range(*z["x"])[0])   # 4 particles over the shallowest depth
            sets.append(f"zones.{i}.dp={max(float(z['dp']), coarsest)!r}")
            sets.append(f"zones.{i}.sph.threads=1")
    return sets, 2


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_shipped_scene_runs_two_steps(path, tmp_path):
    data = read_scene_dict(path)
    sets, steps = smoke_overrides(data)
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "wavecouple.services.cli", "run", str(path), "--out", str(out), "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, f"{path.name}: {r.stderr[-3000:]}"
    with h5py.File(out / "results.h5", "r") as f:
        assert str(f.attrs["status"]).startswith("complete"), f.attrs["status"]
        assert int(f.attrs["steps"]) == steps
        assert f.attrs["farfield_path"] in ("linear", "nonlinear") and "%" in f.attrs["farfield_path_reason"]
        zones = [z["name"] for z in data.get("zones", [])] if data.get("coupling", {}).get("mode") != "none" else []
        for name in zones:
            assert f[f"zones/{name}/eta_sph"].shape[0] == steps
    assert "| far-field path | " in (out / "report.md").read_text()
