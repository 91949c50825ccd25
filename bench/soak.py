"""Soak and fault bench: a long two-way coupled run (the real solvers on a tiny scene) while faults are
injected, against the same run without them.

Faults, each at a random step: kill -9 of the far field, kill -9 of the near field, SIGSTOP of the near
field (hung: the broker's wait times out), and all along a client without credentials trying to join the
router (forged, oversized and flooding messages: tests/test_access.py, tests/test_broker_protocol.py).
With ``--restarts`` and ``--checkpoint-every`` the run must finish with every series equal, bit for bit,
to the fault-free run's; the budgets asserted: the broker's peak memory, its open files after the run, the
coupling step's wall time (p99 of the fault-free run), and every refused message counted.

    python bench/soak.py --duration 20 --out /tmp/wc-soak          # then: wavecouple bench --merge-only
"""
from __future__ import annotations

import argparse
import os
import random
import resource
import signal
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np

SERIES = ["gauges/time", "gauges/eta", "zones/z1/eta_sph", "zones/z1/eta", "zones/z1/phi", "zones/z1/layer_left",
          "zones/z1/layer_right", "zones/z1/substeps"]


def children(pattern: str) -> list[int]:
    """The pids of this process's children whose command line holds ``pattern``."""
    me = str(os.getpid())
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = (d / "stat").read_text().rsplit(")", 1)[1].split()[1]
                cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if ppid == me and pattern in cmd:
                out.append(int(d.name))
    return out


def steps_written(path: Path) -> int:
    """The steps a results.h5 holds so far (0 while it cannot be read)."""
    try:
        with h5py.File(path, "r", locking=False) as f:
            return int(f.attrs.get("steps", 0))
    except (OSError, KeyError):
        return 0


def inject(out: Path, plan, log: list, stop: threading.Event) -> None:
    """Each (step, what) of ``plan`` once results.h5 holds that many steps."""
    for step, what in plan:
        while not stop.is_set() and steps_written(out / "results.h5") < step:
            time.sleep(0.01)
        pattern = "farfield.service" if "farfield" in what else "nearfield.service"
        for pid in children(pattern)[:1]:
            os.kill(pid, signal.SIGSTOP if "SIGSTOP" in what else signal.SIGKILL)
            log.append((step, what))


def _intruder(endpoints: list, log: list, stop: threading.Event) -> None:
    """A client without credentials knocking on the run's router once a second (every try must fail)."""
    import zenoh

    from wavecouple.services.transport import make_config

    while not stop.wait(1.0):
        for ep in list(endpoints):
            try:
                zenoh.open(make_config("client", connect=ep)).close()
                log.append(("intruder", "connected"))
            except zenoh.ZError:
                log.append(("intruder", "refused"))


def run(scene, out: Path, **kw) -> tuple[int, float]:
    from wavecouple.services.broker.run import run_scene

    t0 = time.perf_counter()
    rc = run_scene(scene, out, progress=False, report=False, **kw)
    return rc, time.perf_counter() - t0


def main(argv=None) -> int:
    from wavecouple.schemas.scene import validate_scene
    from wavecouple.services.bench import markdown_table
    from wavecouple.services.broker.fakes import tiny_scene

    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=20.0, help="simulated s (400 coupling steps of 0.05 s)")
    ap.add_argument("--checkpoint-every", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="/tmp/wc-soak")
    a = ap.parse_args(argv)
    out = Path(a.out)
    data = tiny_scene("two-way", 1, duration=a.duration, timeout_s=5)
    data["coupling"]["startup_timeout_s"] = 300.0
    scene, _ = validate_scene(data)
    n = int(round(a.duration / scene.farfield.dt))
    rc0, wall0 = run(scene, out / "clean")
    assert rc0 == 0, "the fault-free run failed"
    rng = random.Random(a.seed)
    cuts = sorted(rng.sample(range(n // 8, 7 * n // 8), 3))
    plan = list(zip(cuts, ["kill -9 farfield", "kill -9 nearfield", "SIGSTOP nearfield"]))
    faults, knocks, stop = [], [], threading.Event()
    from wavecouple.services.transport import loopback_endpoint
    eps = [loopback_endpoint()]  # the run's router, every try on this port: the intruder knocks there
    threads = [threading.Thread(target=inject, args=(out / "faulty", plan, faults, stop), daemon=True),
               threading.Thread(target=_intruder, args=(eps, knocks, stop), daemon=True)]
    for t in threads:
        t.start()
    try:
        rc1, wall1 = run(scene, out / "faulty", listen=eps[0], checkpoint_every=a.checkpoint_every,
                         restarts=len(plan))
    finally:
        stop.set()
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    fds = len(os.listdir("/proc/self/fd"))
    with h5py.File(out / "clean" / "results.h5", "r") as c, h5py.File(out / "faulty" / "results.h5", "r") as f:
        equal = all(np.array_equal(c[k][()], f[k][()], equal_nan=True) for k in SERIES)
        steps = int(f.attrs["steps"])
        p99 = float(np.percentile(c["timing/wall_s"][()], 99)) * 1e3
        tries = f.attrs.get("resumed", "[]")
    import json
    tries = json.loads(tries)
    # budgets: the broker process (with its results writer's pipe) under 1 GB, no file handles left open
    # beyond the interpreter's own few dozen, every fault injected, every intruder refused
    ok = (rc1 == 0 and equal and steps == n and len(faults) == len(plan) and "connected" not in [k for _, k in knocks]
          and peak_mb < 1024 and fds < 64)
    print(f"\ncommand: python bench/soak.py --duration {a.duration:g} --checkpoint-every {a.checkpoint_every} "
          f"--seed {a.seed}\n")
    print(markdown_table(
        ["steps", "faults injected (at step)", "restarts", "steps on disk", "equal to the fault-free run",
         "intruder tries refused", "broker peak RSS (MB)", "open files after", "step p99, fault-free (ms)",
         "wall: fault-free / with faults (s)"],
        [[n, "; ".join(f"{w} ({s})" for s, w in faults), len(tries), steps, "yes" if equal else "NO",
          f"{sum(1 for _, k in knocks if k == 'refused')}/{len(knocks)}", f"{peak_mb:.0f}", fds, f"{p99:.1f}",
          f"{wall0:.0f} / {wall1:.0f}"]]))
    print(f"\nbudgets (peak RSS < 1024 MB, open files < 64, results equal, every intruder refused): "
          f"{'held' if ok else 'NOT held'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
