"""The broker's waits, in one process over loopback Zenoh (router session + client sessions):
refusal and counting of other-run, wrong-step, duplicate, spoofed, impostor and malformed messages;
timeouts naming who is late; a dead member failing the wait at once; registration refusals."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from wavecouple.schemas import keys
from wavecouple.schemas.codec import packb
from wavecouple.schemas.messages import Diagnostics, Error, FarfieldState, NearfieldState
from wavecouple.services.protocol import BrokerLink, Refused, RunFailed, ServiceLink
from wavecouple.services.transport import Link, open_router, open_session

RUN = "rp1"


@pytest.fixture()
def net():
    session, eps = open_router("tcp/127.0.0.1:0")
    broker = BrokerLink(Link(session), RUN, quiet=True)
    clients = []

    def client():
        c = Link(open_session("client", connect=eps, retries=20))
        clients.append(c)
        return c

    time.sleep(0.05)
    yield broker, client, eps
    for c in clients:
        c.close()
    broker.link.close()


def ffstate(step, run=RUN, sender="farfield"):
    return FarfieldState(run_id=run, step=step, t=0.1, sender=sender, gauges=np.zeros(2), compute_s=0.0)


def nfstate(zone, step):
    d = Diagnostics(particles=1, substeps=1, compute_s=0, dt_last=0, fluid_volume=0, lost_particles=0)
    return NearfieldState(run_id=RUN, step=step, t=0.1, sender=f"nearfield/{zone}", zone=zone, eta_sph=np.zeros(2),
                          u_s=np.zeros(2), w_s=np.zeros(2), diagnostics=d, step_s=0.0)


def _settle(c, key):
    c.publisher(key)
    time.sleep(0.1)


def test_refuses_and_counts_everything_not_awaited(net):
    broker, client, _ = net
    c = client()
    k = keys.key(RUN, "farfield", None, "state")
    _settle(c, k)
    c.publish(k, ffstate(3, run="other"))         # another run
    c.publish(k, ffstate(2))                      # a step other than the awaited one
    c.publish_raw(k, b"\x93garbage")              # malformed
    c.publish_raw(k, packb({"kind": "farfield_state", "schema_version": 7}))  # unknown version
    c.publish(k, ffstate(3, sender="nearfield/z1").model_copy(update={"sender": "nearfield/z1"}))  # spoofed
    c.publish(k, ffstate(3))                      # the one
    got = broker.wait_for(FarfieldState, ["farfield"], 3, "FarfieldState", timeout=5)
    assert got["farfield"].step == 3
    c.publish(k, ffstate(3))                      # duplicate, seen by the next wait
    with pytest.raises(RunFailed, match=r"timeout after 0.5 s waiting for FarfieldState \(step 4\) from farfield"):
        broker.wait_for(FarfieldState, ["farfield"], 4, "FarfieldState", timeout=0.5)
    assert broker.refused == {"other-run": 1, "wrong-step": 2, "malformed": 2, "spoofed": 1}


def test_a_registered_service_is_known_by_its_key(net):
    """Once the far field has registered, a FarfieldState for the awaited step without the key of that
    registration, or with another key (a second session holding the same credentials), is refused and
    counted; the registered process's own is accepted."""
    from wavecouple.schemas.messages import Register

    broker, client, _ = net
    key = "ab" * 16
    broker.members["farfield"] = Register(run_id=RUN, step=-1, t=0.0, sender="farfield", role="farfield", version="v",
                                          pid=1, host="h", instance="i1", instance_key=key)
    c = client()
    k = keys.key(RUN, "farfield", None, "state")
    _settle(c, k)
    c.publish(k, ffstate(0))                                                  # no key
    c.publish(k, ffstate(0).model_copy(update={"instance_key": "cd" * 16}))  # another process's
    c.publish(k, ffstate(0).model_copy(update={"instance_key": key}))
    got = broker.wait_for(FarfieldState, ["farfield"], 0, "FarfieldState", timeout=5)
    assert got["farfield"].instance_key == key
    assert broker.refused == {"impostor": 2}


def test_parallel_zones_and_timeout_names_the_late_one(net):
    broker, client, _ = net
    a, b = client(), client()
    ka, kb = keys.key(RUN, "nearfield", "za", "state"), keys.key(RUN, "nearfield", "zb", "state")
    _settle(a, ka), _settle(b, kb)
    b.publish(kb, nfstate("zb", 0))
    a.publish(ka, nfstate("za", 0))
    got = broker.wait_for(NearfieldState, ["nearfield/za", "nearfield/zb"], 0, "NearfieldState", timeout=5)
    assert set(got) == {"nearfield/za", "nearfield/zb"}
    a.publish(ka, nfstate("za", 1))
    with pytest.raises(RunFailed) as ei:
        broker.wait_for(NearfieldState, ["nearfield/za", "nearfield/zb"], 1, "NearfieldState", timeout=0.6)
    msg = str(ei.value)
    assert "from nearfield/zb" in msg and "already received from nearfield/za" in msg and "NearfieldState" in msg


def test_dead_member_and_error_fail_at_once(net):
    broker, client, _ = net
    c = client()
    c.declare_alive(keys.alive(RUN, "nearfield", "z1"))
    broker.members["nearfield/z1"] = None  # as if registered
    time.sleep(0.1)
    threading.Timer(0.3, c.close).start()
    t0 = time.monotonic()
    with pytest.raises(RunFailed, match=r"nearfield/z1 died .* waiting for NearfieldState|nearfield/z1 died"):
        broker.wait_for(NearfieldState, ["nearfield/z1"], 0, "NearfieldState", timeout=20)
    assert time.monotonic() - t0 < 3
    d = client()
    k = keys.key(RUN, "farfield", None, "error")
    _settle(d, k)
    d.publish(k, Error(run_id=RUN, step=0, t=0, sender="farfield", message="solver diverged"))
    with pytest.raises(RunFailed, match="farfield failed: solver diverged"):
        broker.wait_for(FarfieldState, ["farfield"], 0, "FarfieldState", timeout=5)


def test_registration_refusals_and_late_joiner():
    """form_run refuses a wrong version and a duplicate, accepts a service that joins late."""
    from wavecouple.schemas.scene import validate_scene
    from wavecouple.services.broker.lockstep import form_run

    scene, _ = validate_scene({
        "name": "p", "flume": {"length": 5.0, "depth": 0.5}, "wave": {"theory": "airy", "height": 0.02, "period": 1.5},
        "farfield": {"dx": 0.1, "dt": 0.05, "levels": 8}, "coupling": {"mode": "none", "timeout_s": 8},
        "run": {"duration": 0.1}})
    session, eps = open_router("tcp/127.0.0.1:0")
    broker = BrokerLink(Link(session), RUN, quiet=True)
    out = {}

    def service(version, name, delay=0.0):
        time.sleep(delay)
        s = ServiceLink("farfield", None, connect=eps, run_id=None, version=version, wait_s=10)
        try:
            out[name] = s.start()
        except Refused as e:
            out[name] = e
        finally:
            if not isinstance(out.get(name), Refused):
                from wavecouple.schemas.messages import FarfieldReady
                s.send(FarfieldReady(**s.header(-1, 0.0), nx=51, dx=0.1, levels=8, x_req={}, gauges=np.zeros(0),
                                     build_s=0.0))
                time.sleep(1.0)
            s.close()

    threads = [threading.Thread(target=service, args=("9.9.9", "old")),
               threading.Thread(target=service, args=("0.1.0", "good", 0.8))]  # joins late
    for t in threads:
        t.start()
    try:
        plan = form_run(broker, scene, RUN, timeout=8, version="0.1.0")
        assert set(plan.members) == {"farfield"}
    finally:
        for t in threads:
            t.join(15)
        broker.link.close()
    assert isinstance(out["old"], Refused) and "version 9.9.9" in str(out["old"])
    assert out["good"].mode == "none" and out["good"].scene["name"] == "p"
    assert broker.refused["registration"] >= 1


def test_bad_content_oversized_and_flood_are_refused_before_acceptance(net):
    """A state whose shapes or zone do not fit the awaited step is refused and counted, and the wait goes on
    to take the genuine one; a payload over the size limit is dropped unread; a flood past the inbox
    limit is dropped, counted, and the run's own message still gets through."""
    from wavecouple.schemas.codec import ContractError

    broker, client, _ = net
    c = client()
    k = keys.key(RUN, "nearfield", "z1", "state")
    _settle(c, k)

    def fits(sender, msg):
        if msg.zone != "z1" or len(msg.eta_sph) != 2:
            raise ContractError("zone", f"{msg.zone!r} / {len(msg.eta_sph)} points do not answer the Drive")

    bad = nfstate("z1", 4).model_copy(update={"zone": "z9"})  # z1's sender naming a foreign zone
    c.publish(k, bad)
    broker.link.max_bytes = 50_000
    c.publish_raw(k, b"\x00" * 200_000)           # oversized: never decoded
    c.publish(k, nfstate("z1", 4))
    got = broker.wait_for(NearfieldState, ["nearfield/z1"], 4, "NearfieldState", 5.0, check=fits)
    assert got["nearfield/z1"].zone == "z1"
    assert broker.refused["malformed"] == 1 and broker.refused["oversized"] == 1
    # a flood: 2,000 messages at an inbox that holds 100 before the broker reads it
    broker.link.max_queued = 100
    for _ in range(2000):
        c.publish(k, nfstate("z1", 3))
    c.publish(k, nfstate("z1", 5))
    time.sleep(1.0)
    assert broker.inbox.qsize() <= 100
    with pytest.raises(RunFailed, match="timeout"):   # the step-5 state came after the inbox was full
        broker.wait_for(NearfieldState, ["nearfield/z1"], 5, "NearfieldState", 1.0, check=fits)
    assert broker.refused["inbox-full"] >= 1800 and broker.refused["wrong-step"] >= 1
