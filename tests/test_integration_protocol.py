"""Broker, far field and near field(s) as separate OS processes over loopback Zenoh, with the
fake solvers of wavecouple.services.broker.fakes (the protocol, not the physics: seconds per test).

The broker runs as ``python -m wavecouple.services.broker.run`` (embedded default: it opens the router on
127.0.0.1 at a free port and starts one process per service)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from wavecouple.services.broker.fakes import tiny_scene
from wavecouple.services.transport import free_port

pytestmark = pytest.mark.integration
FAKE = "--fake"


def write_scene(tmp: Path, d: dict) -> Path:
    p = tmp / "scene.json"
    p.write_text(json.dumps(d))
    return p


def broker(tmp: Path, scene: dict, *extra: str, env: dict | None = None, timeout: float = 90, fake: bool = True):
    out = tmp / "out"
    argv = [sys.executable, "-m", "wavecouple.services.broker.run", str(write_scene(tmp, scene)), "--out", str(out),
            "--no-report", *( [FAKE] if fake else []), *extra]
    e = dict(os.environ, **(env or {}))
    t0 = time.monotonic()
    p = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, env=e)
    return p, out, time.monotonic() - t0


def check_layout(path: Path, scene: dict, nt: int) -> None:
    """results.h5 follows docs/architecture.md exactly (and every array carries units)."""
    with h5py.File(path, "r") as f:
        assert f.attrs["status"] == "complete"
        assert json.loads(f.attrs["scene"])["name"] == scene["name"]
        assert f.attrs["version"] and float(f.attrs["wall_time_s"]) > 0
        ng = len(scene["run"]["gauges"])
        assert f["gauges/time"].shape == (nt,) and f["gauges/x"].shape == (ng,) and f["gauges/eta"].shape == (nt, ng)
        np.testing.assert_allclose(f["gauges/time"][:], scene["farfield"]["dt"] * np.arange(1, nt + 1))
        assert np.isfinite(f["gauges/eta"][:]).all()
        zones = [z["name"] for z in scene["zones"]] if scene["coupling"]["mode"] != "none" else []
        assert sorted(f["zones"].keys()) == sorted(zones)
        for z in zones:
            g = f[f"zones/{z}"]
            nq = g["x"].shape[0]
            assert nq >= 2 and g["time"].shape == (nt,)
            assert g["eta_sph"].shape == (nt, nq) and g["eta"].shape == (nt, nq)
            for a in ("particles", "substeps", "compute_s"):
                assert a in g.attrs
            assert g.attrs["particles"] > 0 and g.attrs["substeps"] > 0
            zdef = next(zz for zz in scene["zones"] if zz["name"] == z)
            assert len(g["bodies"]) == len(zdef.get("bodies", []))
            for i in g["bodies"]:
                for k in ("position", "velocity", "force"):
                    assert g[f"bodies/{i}/{k}"].shape == (nt, 3)
        for k in ("wall_s", "farfield_s", "broker_s", "messaging_s", "step"):
            assert f[f"timing/{k}"].shape == (nt,)
        assert f["timing/nearfield_s"].shape == (nt, len(zones))

        def units(name, obj):
            if isinstance(obj, h5py.Dataset):
                assert "units" in obj.attrs, f"{name} has no units attribute"
        f.visititems(units)


@pytest.mark.parametrize("mode, zones", [("two-way", 1), ("two-way", 2), ("one-way", 1), ("none", 1)])
def test_modes_complete_with_documented_layout(tmp_path, mode, zones):
    scene = tiny_scene(mode, zones, duration=0.5, bodies=True)
    p, out, _ = broker(tmp_path, scene, "--checkpoint-at", "4")
    assert p.returncode == 0, p.stderr
    check_layout(out / "results.h5", scene, nt=10)
    logs = sorted(x.name for x in (out / "logs").iterdir())
    expect = ["farfield.log"] + ([f"nearfield-z{i + 1}.log" for i in range(zones)] if mode != "none" else [])
    assert logs == expect
    # the fake far field counts the overwrites it received: Feedback only in two-way mode
    with h5py.File(out / "checkpoint-4" / "farfield.h5", "r") as f:
        st = json.loads(f["farfield"].attrs["fake"])
    assert st["step_index"] == 4
    assert st["overwrites"] == (4 * zones if mode == "two-way" else 0)  # one per zone per step
    if mode != "none":
        with h5py.File(out / "results.h5", "r") as f:
            # the layers moved with the (Airy) far-field velocity, and the eta sent back
            # equals the far field at the zone edges (relaxation, eq. 5)
            assert np.abs(f["zones/z1/layer_left"][-1]).max() > 0
            np.testing.assert_allclose(f["zones/z1/eta"][:, 0], f["zones/z1/eta_ff"][:, 0], atol=1e-12)


def test_checkpoint_command(tmp_path):
    from wavecouple.services.broker.state import BrokerState

    scene = tiny_scene("two-way", 2, duration=0.3)
    p, out, _ = broker(tmp_path, scene, "--checkpoint-at", "2", "--checkpoint-at", "5")
    assert p.returncode == 0, p.stderr
    for n in (2, 5):
        d = out / f"checkpoint-{n}"
        assert sorted(x.name for x in d.iterdir()) == ["broker.json", "farfield.h5", "nearfield-z1.h5",
                                                      "nearfield-z2.h5"]
        st = BrokerState.load(d / "broker.json")
        assert st.step == n and abs(st.t - 0.05 * n) < 1e-12 and set(st.displacement) == {"z1", "z2"}
        with h5py.File(d / "nearfield-z2.h5", "r") as f:
            assert f.attrs["step"] == n and json.loads(f["nearfield"].attrs["fake"])["t"] == pytest.approx(0.05 * n)


def test_killed_service_fails_the_run_fast_naming_it(tmp_path):
    scene = tiny_scene("two-way", 2, duration=5.0, timeout_s=60)
    p, out, wall = broker(tmp_path, scene, env={"WAVECOUPLE_FAKE_DIE_AT": "3"})
    assert p.returncode == 1
    assert "died" in p.stderr and "nearfield/z" in p.stderr
    assert wall < 30, "the broker must not wait for the 60 s timeout"
    with h5py.File(out / "results.h5", "r") as f:
        status = f.attrs["status"]
        assert status.startswith("failed: nearfield/z") and "died" in status
        assert f["gauges/time"].shape[0] == 3  # the finished steps are all there


def test_a_child_exit_names_the_service_in_the_same_words(tmp_path):
    """The embedded broker can see a killed service first as its process's exit (Children.check, polled every
    0.2 s) rather than as its vanished liveliness token: the message names it as 'died' either way."""
    from wavecouple.services.protocol import RunFailed
    from wavecouple.services.broker.run import Children

    kids = Children(tmp_path / "logs")
    kids.start("nearfield/z1", ["this_module_does_not_exist_here"])
    kids.procs["nearfield/z1"].wait(30)
    with pytest.raises(RunFailed) as e:
        kids.check()
    kids.stop()
    msg = str(e.value)
    assert msg.startswith("nearfield/z1 died: its process exited with code 1"), msg
    assert "No module named" in msg  # the tail of its log


def test_wrong_version_is_refused_and_the_right_one_joins(tmp_path):
    """Broker alone (`serve broker`), then services started by hand without a run id (they find it by
    its announce); one poses as another version and is refused with an Error naming the versions."""
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    scene = tiny_scene("none", 0, duration=0.2, timeout_s=40)
    out = tmp_path / "out"
    b = subprocess.Popen([sys.executable, "-m", "wavecouple.services.broker.run", str(write_scene(tmp_path, scene)), "--serve",
                          "--listen", ep, "--out", str(out), "--no-report", "--no-progress"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    svc = [sys.executable, "-m", "wavecouple.services.farfield.service", "--connect", ep, "--factory",
           "wavecouple.services.broker.fakes:farfield", "--wait", "30"]
    try:
        bad = subprocess.run(svc + ["--announce-version", "0.0.1"], capture_output=True, text=True, timeout=60)
        assert bad.returncode == 2, bad.stderr
        assert "refused" in bad.stderr and "version 0.0.1" in bad.stderr
        good = subprocess.run(svc, capture_output=True, text=True, timeout=60)
        assert good.returncode == 0, good.stderr
        _, err = b.communicate(timeout=60)
        assert b.returncode == 0, err
        assert "refused (registration): farfield runs version 0.0.1" in err
    finally:
        if b.poll() is None:
            b.kill()
            b.wait()
    with h5py.File(out / "results.h5", "r") as f:
        assert f.attrs["status"] == "complete" and f["gauges/eta"].shape == (4, 3)


def test_missing_service_times_out_naming_it(tmp_path):
    """A service that never comes: the registration wait names it."""
    scene = tiny_scene("two-way", 1, duration=0.2, timeout_s=3)
    port = free_port()
    p = subprocess.run([sys.executable, "-m", "wavecouple.services.broker.run", str(write_scene(tmp_path, scene)), "--serve",
                        "--listen", f"tcp/127.0.0.1:{port}", "--out", str(tmp_path / "o"), "--no-report"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 1
    assert "timeout after 3 s waiting for the registration of farfield, nearfield/z1" in p.stderr


def test_first_step_gets_the_startup_allowance_and_names_the_field(tmp_path):
    """A near field whose first step is slow (a cold numba cache compiling its kernels) is waited for
    under coupling.startup_timeout_s, not timeout_s; past that allowance, the message names the late
    service and the field to raise."""
    scene = tiny_scene("two-way", 1, duration=0.2, timeout_s=8)  # registration (imports) stays within timeout_s
    scene["coupling"]["startup_timeout_s"] = 60
    p, out, _ = broker(tmp_path, scene, env={"WAVECOUPLE_FAKE_FIRST_SLEEP": "12"})
    assert p.returncode == 0, p.stderr
    with h5py.File(out / "results.h5", "r") as f:
        assert f.attrs["status"] == "complete"
    scene["coupling"]["startup_timeout_s"] = 1  # below timeout_s: timeout_s (8 s) holds
    (tmp_path / "b").mkdir()
    p, out, _ = broker(tmp_path / "b", scene, env={"WAVECOUPLE_FAKE_FIRST_SLEEP": "12"})
    assert p.returncode == 1
    assert "timeout after 8 s waiting for NearfieldState" in p.stderr and "startup_timeout_s" in p.stderr
    assert "(step 0) from nearfield/z1" in p.stderr
