"""--restarts: a coupled run whose services are killed (kill -9) at random steps stops, starts again from
its newest checkpoint and finishes with the results of an uninterrupted run, bit for bit; the report
lists each fault."""
from __future__ import annotations

import os
import random
import signal
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from wavecouple.schemas.scene import validate_scene
from wavecouple.services.broker.fakes import tiny_scene
from wavecouple.services.broker.run import run_scene

pytestmark = pytest.mark.integration
SERIES = ["gauges/time", "gauges/eta", "zones/z1/eta_sph", "zones/z1/eta", "zones/z1/phi", "zones/z1/layer_left",
          "zones/z1/layer_right", "zones/z1/substeps", "zones/z1/particles"]


def _child(pattern: str) -> int | None:
    """The pid of this process's child whose command line holds ``pattern``."""
    me = str(os.getpid())
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text().rsplit(")", 1)[1].split()
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if stat[1] == me and pattern in cmd:
            return int(d.name)
    return None


def _steps(path: Path) -> int:
    try:
        with h5py.File(path, "r", locking=False) as f:
            return int(f.attrs.get("steps", 0))
    except (OSError, KeyError):
        return 0


def _killer(out: Path, plan: list[tuple[int, str]], done: list, stop: threading.Event):
    """Kill -9 the service named in ``plan`` once results.h5 holds that many steps, one after another."""
    for step, pattern in plan:
        while not stop.is_set():
            if _steps(out / "results.h5") >= step:
                pid = _child(pattern)
                if pid is not None:
                    os.kill(pid, signal.SIGKILL)
                    done.append((step, pattern, pid))
                    break
            time.sleep(0.01)


def test_kill_9_at_random_steps_recovers_bit_for_bit(tmp_path, cached_kernels):
    scene, _ = validate_scene(tiny_scene("two-way", 1, duration=3.0, timeout_s=60))
    cached_kernels(scene)
    assert run_scene(scene, tmp_path / "clean", progress=False, report=False) == 0
    rng = random.Random(7)
    plan = [(rng.randint(6, 20), "farfield.service"), (rng.randint(30, 45), "nearfield.service")]
    out, done, stop = tmp_path / "faulty", [], threading.Event()
    t = threading.Thread(target=_killer, args=(out, plan, done, stop), daemon=True)
    t.start()
    try:
        rc = run_scene(scene, out, progress=False, report=True, checkpoint_every=5, restarts=2)
    finally:
        stop.set()
        t.join(5)
    assert [p for _, p, _ in done] == ["farfield.service", "nearfield.service"], done   # both faults happened
    assert rc == 0
    with h5py.File(tmp_path / "clean" / "results.h5", "r") as a, h5py.File(out / "results.h5", "r") as b:
        assert b.attrs["status"] == "complete" and int(b.attrs["steps"]) == int(a.attrs["steps"]) == 60
        for k in SERIES:
            assert np.array_equal(a[k][()], b[k][()], equal_nan=True), k
    report = (out / "report.md").read_text()
    assert "Faults and restarts" in report and report.count("died") + report.count("failed") >= 2
