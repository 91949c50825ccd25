"""results.h5: the three writers (in the broker, on a thread, in a child process) write the same
layout; a broker killed with SIGKILL mid-run leaves every finished step readable; the broker state
is serialisable."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from wavecouple.services.broker.fakes import tiny_scene
from wavecouple.services.broker.results import VANISHED, ResultsProcess, ResultsWriter
from wavecouple.services.broker.state import BrokerState


WRITERS = {
    "sync": lambda path, **kw: ResultsWriter(path, **kw),
    "thread": lambda path, **kw: ResultsWriter(path, background=True, **kw),
    "process": lambda path, **kw: ResultsProcess(path, **kw),
}
HEAD = dict(scene_json={"name": "x"}, version="0", run_id="r", mode="two-way")


def _step(n, nq=4):
    return dict(step=n, t=0.1 * (n + 1), gauges_eta=[n, -n],
                zones={"z": dict(eta_sph=np.zeros(nq), eta=np.ones(nq), eta_ff=np.ones(nq), phi=np.zeros(nq),
                                 layer_left=np.zeros(3), layer_right=np.zeros(3),
                                 diagnostics=dict(particles=10, substeps=5 * n, compute_s=0.1, lost_particles=0,
                                                  fluid_volume=2.5 - 0.001 * n),
                                 bodies=[dict(position=[1, 2, 3], velocity=[0, 0, 0], force=[0, 9, 0])])},
                timing=dict(wall_s=0.01, farfield_s=0.001, nearfield_s={"z": 0.005}, broker_s=0.001,
                            messaging_s=0.003), wall_time_s=0.03 * (n + 1))


@pytest.mark.parametrize("writer", WRITERS)
def test_writer_layout_and_units(tmp_path, writer):
    w = WRITERS[writer](tmp_path / "r.h5", gauges_x=[1.0, 2.0],
                        zones={"z": dict(x=np.arange(4.0), nbodies=1, nlayers=(3, 3))}, **HEAD)
    for n in range(3):
        w.append(**_step(n))
    w.finish("complete", 1.0, extra={"services": "x"})
    with h5py.File(tmp_path / "r.h5", "r") as f:
        assert f.attrs["status"] == "complete" and f.attrs["steps"] == 3 and f.attrs["services"] == "x"
        assert f["gauges/eta"][:].tolist() == [[0, 0], [1, -1], [2, -2]]
        assert f["zones/z/bodies/0/position"].shape == (3, 3)
        assert f["zones/z"].attrs["substeps"] == 10
        assert f["timing/nearfield_s"].shape == (3, 1)
        assert f["gauges/eta"].attrs["units"] == "m" and f["zones/z/phi"].attrs["units"] == "m2/s"
        assert f["zones/z/fluid_volume"][:].tolist() == [2.5, 2.499, 2.498]
        assert f["zones/z/fluid_volume"].attrs["units"] == "m2"


def test_writer_process_raises_opening_errors_as_the_writer_does(tmp_path):
    with pytest.raises(OSError):
        ResultsProcess(tmp_path / "no" / "such" / "dir" / "r.h5", gauges_x=[1.0], zones={}, **HEAD)
    w = ResultsProcess(tmp_path / "r.h5", gauges_x=[1.0, 2.0], zones={}, **HEAD)
    w.finish("complete", 1.0)
    with pytest.raises(ValueError, match="cannot resume: /gauges/x"):  # another run's file
        ResultsProcess(tmp_path / "r.h5", gauges_x=[1.0, 2.0, 3.0], zones={}, resume_step=0, **HEAD)
    with h5py.File(tmp_path / "r.h5", "r") as f:  # a refused resume changes nothing that matters
        assert f["gauges/x"][:].tolist() == [1.0, 2.0]


def test_writer_process_failure_reaches_the_broker_and_the_file(tmp_path):
    """A step the writer cannot store (wrong zone width) stops the child; the broker's next append
    raises naming the file, and the file keeps the steps before it with a failed status."""
    w = ResultsProcess(tmp_path / "r.h5", gauges_x=[1.0, 2.0],
                       zones={"z": dict(x=np.arange(4.0), nbodies=1, nlayers=(3, 3))}, **HEAD)
    w.append(**_step(0))
    w.append(**_step(1, nq=5))
    deadline = time.monotonic() + 30
    with pytest.raises(RuntimeError, match="r.h5 failed"):
        while time.monotonic() < deadline:
            w.append(**_step(2))
            time.sleep(0.05)
    w.finish("complete", 1.0)
    with h5py.File(tmp_path / "r.h5", "r") as f:
        assert f.attrs["steps"] == 1
        assert f.attrs["status"].startswith("failed: results writing failed")


def test_broker_state_round_trip(tmp_path):
    s = BrokerState(run_id="r", scene_hash="h", step=3, t=0.15)
    s.set_layers("z1", {"left": np.arange(3.0), "right": np.zeros(3)}, {"left": np.ones(3), "right": np.ones(3)})
    back = BrokerState.load(s.save(tmp_path / "b.json"))
    assert back == s and back.disp("z1", "left").tolist() == [0, 1, 2] and back.uprev("z1", "right").tolist() == [1, 1, 1]


@pytest.mark.integration
def test_sigkill_broker_mid_run_leaves_finished_steps_readable(tmp_path):
    scene = tiny_scene("two-way", 1, duration=20.0, timeout_s=30, bodies=True)
    (tmp_path / "s.json").write_text(json.dumps(scene))
    out = tmp_path / "out"
    env = dict(os.environ, WAVECOUPLE_FAKE_SLEEP="0.02")
    p = subprocess.Popen([sys.executable, "-m", "wavecouple.services.broker.run", str(tmp_path / "s.json"), "--out", str(out),
                          "--fake", "--no-report"], stderr=subprocess.PIPE, text=True, env=env)
    try:
        buf = ""
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # the progress bar says how far it got
            ch = p.stderr.read(1)
            if not ch:
                break
            buf += ch
            steps = re.findall(r"step (\d+)/", buf[-200:])
            if steps and int(steps[-1]) >= 8:
                break
        time.sleep(0.3)
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
    # the results writer (a child process) sees its pipe close, stores what was sent and says why
    deadline = time.monotonic() + 30
    while True:
        try:
            with h5py.File(out / "results.h5", "r") as f:
                if f.attrs["status"] != "running" or time.monotonic() > deadline:
                    break
        except OSError:  # still open for writing
            if time.monotonic() > deadline:
                raise
        time.sleep(0.1)
    with h5py.File(out / "results.h5", "r") as f:
        assert f.attrs["status"] == VANISHED
        n = int(f.attrs["steps"])
        assert 8 <= n < 400
        series = []
        # the per-step series (they grow along time); not x, nor the index scales of layers and bodies
        f.visititems(lambda name, o: series.append(o) if isinstance(o, h5py.Dataset) and o.maxshape[0] is None
                     else None)
        assert len(series) >= 24  # gauges 2, a zone with a body 15, timing 7
        for ds in series:
            assert ds.shape[0] >= n, ds.name
            assert np.isfinite(ds[:n]).all(), ds.name
        np.testing.assert_allclose(f["gauges/time"][:n], 0.05 * np.arange(1, n + 1))
    # the orphaned services noticed the broker's death (liveliness) and exited by themselves
    time.sleep(3.0)
    logs = {x.name: x.read_text() for x in (out / "logs").iterdir()}
    for name, text in logs.items():
        assert "the broker is gone" in text, (name, text[-500:])
