"""Floor of the coupling's messaging: one Zenoh round trip between two Python processes, as the coupled
run makes them (a router session in this process, like the broker's; a client session in a child that
echoes every payload back; reliable, express publishers; loopback only).

    python bench/zenoh_roundtrip.py [--sizes 1000 2600] [--n 2000] [--gaps-ms 0 25 100 (the default)]

Prints the median and 99th percentile round trip per payload size (bench/RESULTS_coupling.md)
and per idle gap: with ``--gaps-ms`` both processes sleep that long before each round trip, as the
broker and an idle service do while a solver computes, so their threads (and, on a VM, their virtual
CPUs) have gone to sleep when the message comes.
"""
from __future__ import annotations

import argparse
import queue
import subprocess
import sys
import time

import numpy as np

from wavecouple.services import transport

PING, PONG, STOP = "wavecouple-bench/ping", "wavecouple-bench/pong", b"stop"


def echo(endpoint: str) -> None:
    """Child: send every ping back on the pong key until told to stop."""
    s = transport.open_session("client", connect=endpoint, retries=50)
    inbox: queue.SimpleQueue[bytes] = queue.SimpleQueue()  # as wavecouple.services.transport.Link's inbox
    s.declare_subscriber(PING, lambda sample: inbox.put(sample.payload.to_bytes()))
    pub = s.declare_publisher(PONG, express=True)
    pub.put(b"ready")
    while (b := inbox.get()) != STOP:
        pub.put(b)
    s.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 2600])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--gaps-ms", type=float, nargs="+", default=[0.0, 25.0, 100.0],
                    help="idle time before each round trip, ms (a solver's compute); --n is capped at 400 when > 0")
    ap.add_argument("--echo", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.echo:
        echo(a.echo)
        return 0
    session, endpoints = transport.open_router()
    inbox: queue.SimpleQueue[bytes] = queue.SimpleQueue()
    session.declare_subscriber(PONG, lambda sample: inbox.put(sample.payload.to_bytes()))
    pub = session.declare_publisher(PING, express=True)
    child = subprocess.Popen([sys.executable, __file__, "--echo", endpoints[0]])
    try:
        if inbox.get(timeout=30) != b"ready":
            raise RuntimeError("the echo process did not start")
        print("| payload (bytes) | idle gap (ms) | round trips | median (ms) | p99 (ms) |\n|---|---|---|---|---|")
        for gap_ms in a.gaps_ms:
            n = a.n if gap_ms <= 0 else min(a.n, 400)
            for size in a.sizes:
                payload, rt = b"x" * size, []
                for _ in range(n):
                    if gap_ms > 0:
                        time.sleep(gap_ms / 1e3)
                    t0 = time.perf_counter()
                    pub.put(payload)
                    inbox.get(timeout=10)
                    rt.append(time.perf_counter() - t0)
                ms = 1e3 * np.asarray(rt[n // 20:])  # first 5 %: warm-up
                print(f"| {size} | {gap_ms:g} | {ms.size} | {np.median(ms):.3f} | {np.percentile(ms, 99):.3f} |",
                      flush=True)
    finally:
        pub.put(STOP)
        child.wait(10)
        session.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
