"""Transport helper: config rules, and two real OS processes exchanging typed messages over 127.0.0.1."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from wavecouple.schemas import keys
from wavecouple.schemas.codec import decode_message
from wavecouple.schemas.messages import FarfieldState, Points, Step
from wavecouple.services.transport import Link, make_config, open_router

RUN = "t1"

CHILD = textwrap.dedent("""
    import sys, queue, numpy as np
    from wavecouple.schemas import keys
    from wavecouple.schemas.codec import decode_message
    from wavecouple.schemas.messages import FarfieldState, Velocities, Surface, Shutdown, Step
    from wavecouple.services.transport import Link, open_session
    run, ep = sys.argv[1], sys.argv[2]
    link = Link(open_session("client", connect=[ep], retries=20))
    link.subscribe(keys.key(run, "farfield", None, "step"))
    link.subscribe(keys.broadcast(run, "shutdown"))
    link.declare_alive(keys.alive(run, "farfield"))  # after subscribing: alive means listening
    while True:
        item = link.inbox.get(timeout=30)
        msg = decode_message(item.payload)
        if isinstance(msg, Shutdown):
            break
        pts = msg.points["z1"]["left"]
        u = np.sin(pts.z) * msg.step
        vel = Velocities(u_start=u, w_start=u, u=u, w=u)
        link.publish(keys.key(run, "farfield", None, "state"),
                     FarfieldState(run_id=run, step=msg.step, t=msg.t + msg.dt, sender="farfield",
                                   velocities={"z1": {"left": vel}}, gauges=np.array([msg.t]), compute_s=0.0))
    link.close()
""")


def _child(ep):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-c", CHILD, RUN, ep], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _wait_alive(link, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        item = link.inbox.get(timeout=max(0.01, deadline - time.monotonic()))
        if item.kind == "alive":
            return item
    raise AssertionError("child never became alive")


def test_config_rules():
    cfg = make_config("client", connect="tcp/127.0.0.1:7447")
    assert json.loads(cfg.get_json("scouting/multicast/enabled")) is False
    assert json.loads(cfg.get_json("scouting/gossip/enabled")) is False
    assert json.loads(cfg.get_json("scouting/delay")) == 0
    assert json.loads(cfg.get_json("mode")) == "client"
    assert json.loads(cfg.get_json("connect/endpoints")) == ["tcp/127.0.0.1:7447"]
    with pytest.raises(ValueError, match="connect"):
        make_config("client")
    with pytest.raises(ValueError, match="mode"):
        make_config("bogus", connect="tcp/127.0.0.1:1")


def test_two_processes_exchange_typed_messages():
    session, eps = open_router("tcp/127.0.0.1:0")
    link = Link(session)
    link.watch_alive(keys.alive_all(RUN))
    link.subscribe(keys.key(RUN, "farfield", None, "state"))
    child = _child(eps[0])
    try:
        alive = _wait_alive(link)
        assert keys.parse(alive.key) == {"run": RUN, "role": "farfield", "zone": None, "kind": "alive"}
        z = np.linspace(-1.0, 0.0, 7)
        for n in range(20):
            link.publish(keys.key(RUN, "farfield", None, "step"),
                         Step(run_id=RUN, step=n, t=0.05 * n, sender="broker", dt=0.05,
                              points={"z1": {"left": Points(x=np.zeros(7), z=z)}}))
            item = link.inbox.get(timeout=10)
            assert item.kind == "msg"
            msg = decode_message(item.payload, expect=FarfieldState)
            assert msg.step == n and msg.sender == "farfield"
            np.testing.assert_array_equal(msg.velocities["z1"]["left"].u, np.sin(z) * n)
        # a killed process: its liveliness token disappears at once
        child.kill()
        t0 = time.monotonic()
        item = link.inbox.get(timeout=5)
        assert item.kind == "dead" and "farfield" in item.key
        assert time.monotonic() - t0 < 3.0
    finally:
        if child.poll() is None:
            child.kill()
        child.wait(5)
        link.close()
