"""An irregular sea end to end: the shipped JONSWAP scene (second-order generation) two-way coupled, its
report's sea-state section, and Hm0 at the zone centre against the far field alone and the target sea."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "jonswap_quick.toml"


@pytest.mark.slow
@pytest.mark.integration
def test_jonswap_two_way_hm0_at_the_zone_centre(tmp_path):
    """jonswap_quick (Hs 6 cm, Tp 2 s, order 2, an SPH zone at 20–25 m, dp 0.04 m) over 30 s: at the zone
    centre the SPH surface's Hm0 over the window the report uses (from the sea's arrival, 16.6 s, to the
    end) is within 3 % of the far field alone at the same x and of the target sea (the scene's sea at that x
    over the same times); the report has the sea-state section and the spectra."""
    from wavecouple.schemas.scene import load_scene
    from wavecouple.services.broker.report import _Theory, _depth_at
    from wavecouple.services.broker.sea_report import sea_state_rows
    from wavecouple.services.validation.campaign import run_farfield_inprocess

    out = tmp_path / "run"
    sets = ["run.duration=30"]
    alone, _ = load_scene(SCENE, sets + ["coupling.mode=none", "run.gauges=[22.5]"])
    rc, _, why = run_farfield_inprocess(alone, out / "reference", lambda *a: None)
    assert rc == 0, why
    cmd = [sys.executable, "-m", "wavecouple.services.cli", "run", str(SCENE), "--out", str(out), "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1500, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    with h5py.File(out / "results.h5", "r") as f:
        import json
        scene = json.loads(f.attrs["scene"])
        assert f.attrs["farfield_path"] == "nonlinear"
        z = f["zones/z1"]
        zt, zx, es = z["time"][()], z["x"][()], z["eta_sph"][()]
    with h5py.File(out / "reference" / "results.h5", "r") as f:
        rt, rx, re_ = f["gauges/time"][()], f["gauges/x"][()], f["gauges/eta"][()]
    ic = int(np.argmin(np.abs(zx - 22.5)))
    assert abs(rx[0] - zx[ic]) < 1e-9
    theory = _Theory(scene, [])
    rows = sea_state_rows([("zone centre", float(zx[ic]), zt, es[:, ic])], scene=scene, theory=theory,
                          depth_at=lambda x: _depth_at(scene, x), reference={float(rx[0]): (rt, re_[:, 0])})
    row = rows[0]
    assert row["window"][0] == pytest.approx(16.6, abs=0.1)
    m, tg, al = row["model"]["Hm0"], row["target"]["Hm0"], row["alone"]["Hm0"]
    print(f"Hm0 zone centre {m:.4f} m, far field alone {al:.4f} m, target {tg:.4f} m")
    assert abs(m / al - 1) < 0.03 and abs(m / tg - 1) < 0.03
    assert abs(al / tg - 1) < 0.01        # the far field alone carries the target sea
    md = (out / "report.md").read_text()
    assert "## Sea state (irregular)" in md and (out / "spectra.png").stat().st_size > 10_000
