"""--restarts: a coupled run whose services are killed (kill -9) at random steps stops, starts again from
its newest checkpoint and finishes with the results of an uninterrupted run, bit for bit; the report
lists each fault."""
from __future__ import annotations

import random
import threading

import h5py
import numpy as np
import pytest

from wavecouple.bench.soak import inject
from wavecouple.schemas.scene import validate_scene
from wavecouple.services.broker.fakes import tiny_scene
from wavecouple.services.broker.run import run_scene

pytestmark = pytest.mark.integration
SERIES = ["gauges/time", "gauges/eta", "zones/z1/eta_sph", "zones/z1/eta", "zones/z1/phi", "zones/z1/layer_left",
          "zones/z1/layer_right", "zones/z1/substeps", "zones/z1/particles"]


def test_kill_9_at_random_steps_recovers_bit_for_bit(tmp_path, cached_kernels):
    scene, _ = validate_scene(tiny_scene("two-way", 1, duration=3.0, timeout_s=60))
    cached_kernels(scene)
    assert run_scene(scene, tmp_path / "clean", progress=False, report=False) == 0
    rng = random.Random(7)
    plan = [(rng.randint(6, 20), "kill -9 farfield"), (rng.randint(30, 45), "kill -9 nearfield")]
    out, done, stop = tmp_path / "faulty", [], threading.Event()
    t = threading.Thread(target=inject, args=(out, plan, done, stop), daemon=True)
    t.start()
    try:
        rc = run_scene(scene, out, progress=False, report=True, checkpoint_every=5, restarts=2)
    finally:
        stop.set()
        t.join(5)
    assert [w for _, w in done] == ["kill -9 farfield", "kill -9 nearfield"], done   # both faults happened
    assert rc == 0
    with h5py.File(tmp_path / "clean" / "results.h5", "r") as a, h5py.File(out / "results.h5", "r") as b:
        assert b.attrs["status"] == "complete" and int(b.attrs["steps"]) == int(a.attrs["steps"]) == 60
        for k in SERIES:
            assert np.array_equal(a[k][()], b[k][()], equal_nan=True), k
    report = (out / "report.md").read_text()
    assert "Faults and restarts" in report and report.count("died") + report.count("failed") >= 2


def test_a_hung_service_is_told_from_a_dead_one(tmp_path):
    """SIGSTOP of the near field with a per-step deadline longer than the liveliness lease: the run fails
    within the lease (~10 s), saying the service hung (its process runs), not that it died."""
    import time

    scene, _ = validate_scene(tiny_scene("two-way", 1, duration=60.0, timeout_s=120))
    out, done, stop = tmp_path / "hung", [], threading.Event()
    t = threading.Thread(target=inject, args=(out, [(5, "SIGSTOP nearfield")], done, stop), daemon=True)
    t.start()
    t0 = time.perf_counter()
    try:
        rc = run_scene(scene, out, progress=False, report=False,
                       factories={"farfield": "wavecouple.services.broker.fakes:farfield",
                                  "nearfield": "wavecouple.services.broker.fakes:nearfield"})
    finally:
        stop.set()
        t.join(5)
    assert done and rc == 1 and time.perf_counter() - t0 < 60
    with h5py.File(out / "results.h5", "r") as f:
        status = str(f.attrs["status"])
    assert "nearfield/z1 hung: its process runs" in status, status
