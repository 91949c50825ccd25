"""--restarts: a coupled run whose services are killed (kill -9) at random steps stops, starts again from
its newest checkpoint and finishes with the results of an uninterrupted run, bit for bit; the report
lists each fault."""
from __future__ import annotations

import random
import threading
import time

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


class _Host(threading.Thread):
    """A service as its own host keeps it: started again whenever it exits non-zero (a container's
    `restart: on-failure`); ``wrap`` puts it in its own mount namespace (its own disk)."""

    def __init__(self, argv: list[str], log_path, wrap: list[str] | None = None):
        super().__init__(daemon=True)
        self.argv, self.log_path, self.wrap = argv, log_path, wrap or []
        self.exits: list[int] = []
        self.proc = None
        self.stop = threading.Event()

    def run(self) -> None:
        import subprocess
        with open(self.log_path, "ab") as log:
            while not self.stop.is_set():
                self.proc = subprocess.Popen(self.wrap + self.argv, stdout=log, stderr=subprocess.STDOUT)
                self.exits.append(self.proc.wait())
                if self.exits[-1] == 0:
                    return


def test_separate_hosts_recover_the_survivors_join_the_next_try(tmp_path, cached_kernels):
    """`serve broker --restarts 1` with the services started apart, each kept by its host: kill -9 of the far
    field; the broker resumes from its newest checkpoint as a new run named in its Shutdown, the near field
    (still running) joins it, the far field joins once its host starts it again, and the run ends equal bit
    for bit to an uninterrupted embedded run.  As root the far field also gets a disk of its own (a mount
    namespace over the run folder): its checkpoint files are never seen by the broker, which keeps their
    checksums in the manifest, and the far field checks its file against them before it restores."""
    import json
    import os
    import shutil
    import signal
    import subprocess
    import sys

    from wavecouple.bench.soak import steps_written
    from wavecouple.services.transport import free_port

    scene, _ = validate_scene(tiny_scene("two-way", 1, duration=3.0, timeout_s=60))
    cached_kernels(scene)
    assert run_scene(scene, tmp_path / "clean", progress=False, report=False) == 0
    (tmp_path / "scene.json").write_text(json.dumps(scene.model_dump(mode="json")))
    out, own_disk = tmp_path / "hosts", tmp_path / "farfield-disk"
    out.mkdir()
    own_disk.mkdir()
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    cli = [sys.executable, "-m", "wavecouple.services.cli", "serve"]
    private = os.geteuid() == 0 and shutil.which("unshare") is not None
    wrap = (["unshare", "-m", "--propagation", "private", "sh", "-c",
             f'mount --bind "{own_disk}" "{out}" && exec "$0" "$@"'] if private else None)
    broker = subprocess.Popen(cli + ["broker", "--scene", str(tmp_path / "scene.json"), "--listen", ep, "--out", str(out),
                                     "--checkpoint-every", "5", "--restarts", "1"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ff = _Host(cli + ["farfield", "--connect", ep], tmp_path / "farfield.log", wrap=wrap)
    nf = _Host(cli + ["nearfield", "--zone", "z1", "--connect", ep], tmp_path / "nearfield.log")
    ff.start()
    nf.start()
    try:
        t0 = time.monotonic()
        while steps_written(out / "results.h5") < 13 and time.monotonic() - t0 < 300 and broker.poll() is None:
            time.sleep(0.01)
        os.kill(ff.proc.pid, signal.SIGKILL)
        log, _ = broker.communicate(timeout=300)
    finally:
        for h in (ff, nf):
            h.stop.set()
            if h.proc is not None and h.proc.poll() is None:
                h.proc.kill()
        if broker.poll() is None:
            broker.kill()
    assert broker.returncode == 0, log[-3000:]
    assert ff.exits == [-signal.SIGKILL, 0], (ff.exits, (tmp_path / "farfield.log").read_text()[-2000:])
    assert nf.exits == [0], nf.exits                 # one process: it survived the fault and joined the next try
    assert "restart 1 of 1" in log and "the broker tries again as run" in (tmp_path / "nearfield.log").read_text()
    with h5py.File(tmp_path / "clean" / "results.h5", "r") as a, h5py.File(out / "results.h5", "r") as b:
        assert b.attrs["status"] == "complete" and int(b.attrs["steps"]) == int(a.attrs["steps"]) == 60
        assert "farfield died" in str(b.attrs["resumed"]), b.attrs["resumed"]
        for k in SERIES:
            assert np.array_equal(a[k][()], b[k][()], equal_nan=True), k
    if private:
        kept = sorted(p.name for p in out.glob("checkpoint-*"))
        assert kept and not list(out.glob("checkpoint-*/farfield.h5"))        # never on the broker's disk
        assert all((own_disk / k / "farfield.h5").is_file() for k in kept)  # on the far field's own
        man = json.loads((out / kept[-1] / "broker.json").read_text())["manifest"]
        entry = next(e for e in man["files"] if e["service"] == "farfield")
        assert entry["local"] is False and len(entry["sha256"]) == 64
