"""The far-field service's message loop when messages on different keys arrive out of the order the
broker sent them (Zenoh keeps order per key, not across keys): a Checkpoint or Step that overtakes the
Feedback of the previous step waits for it.  A scripted link replays the arrival order; the fake far
field counts the overwrites it was given and writes the count into its checkpoint."""
from __future__ import annotations

import json

import h5py
import numpy as np

from wavecouple.schemas.messages import Checkpoint, Configure, Feedback, Overwrite, Points, Shutdown, Step, ZoneInfo
from wavecouple.services.broker.fakes import farfield as fake_farfield, tiny_scene
from wavecouple.services.farfield.service import _body
from wavecouple.services.protocol import ServiceLink

RUN = "ord1"


class ScriptedLink:
    """Stands in for ServiceLink: recv() returns the scripted messages in turn; send() records."""

    sender, run = "farfield", RUN

    def __init__(self, messages):
        self.script, self.sent, self.logs = list(messages), [], []

    def header(self, step, t):
        return dict(run_id=RUN, step=step, t=float(t), sender=self.sender)

    def send(self, msg):
        self.sent.append(msg)

    def recv(self, timeout):
        return self.script.pop(0) if self.script else None

    def log(self, text):
        self.logs.append(text)

    next_message = ServiceLink.next_message


def _hdr(n, t):
    return dict(run_id=RUN, step=n, t=t, sender="broker")


def _run(order, tmp_path):
    scene = tiny_scene("two-way", 1)
    cfg = Configure(**_hdr(-1, 0.0), instance="i1", scene=scene, scene_hash="h", mode="two-way",
                    zones=[ZoneInfo(name="z1", x=[2.0, 3.0], dp=0.05)], gauges=[1.0])
    dt = scene["farfield"]["dt"]
    pts = {"z1": {"left": Points(x=np.array([2.0]), z=np.array([-0.1])),
                  "right": Points(x=np.array([3.0]), z=np.array([-0.1]))}}
    x = np.linspace(2.0, 3.0, 11)
    msgs = dict(
        step0=Step(**_hdr(0, 0.0), dt=dt, points=pts),
        feedback0=Feedback(**_hdr(0, dt), zones={"z1": Overwrite(x_lo=2.0, x_hi=3.0, x=x, eta=0 * x, phi=0 * x)}),
        checkpoint1=Checkpoint(**_hdr(1, dt), path=str(tmp_path / "cp"), tag="step1"),
        step1=Step(**_hdr(1, dt), dt=dt, points=pts),
        shutdown=Shutdown(**_hdr(2, 2 * dt), reason="done"))
    link = ScriptedLink([msgs[k] for k in order])
    assert _body(link, cfg, fake_farfield) == 0
    return link


def test_checkpoint_that_overtakes_the_feedback_waits_for_it(tmp_path):
    """Broker order: step0, feedback0, checkpoint1; arrival: checkpoint1 first.  The checkpoint must hold
    the state after the overwrite (1 overwrite, step 1 next), exactly as in the in-order arrival."""
    for order in (["step0", "feedback0", "checkpoint1", "shutdown"],
                  ["step0", "checkpoint1", "feedback0", "shutdown"]):
        link = _run(order, tmp_path)
        kinds = [m.kind for m in link.sent]
        assert kinds == ["farfield_ready", "farfield_state", "checkpoint_done"], (order, kinds)
        with h5py.File(tmp_path / "cp" / "farfield.h5", "r") as f:
            saved = json.loads(f["farfield"].attrs["fake"])
            assert saved["overwrites"] == 1 and saved["step_index"] == 1, (order, saved)
            assert int(f.attrs["step"]) == 1


def test_step_that_overtakes_the_feedback_waits_for_it(tmp_path):
    """A Step n+1 that arrives before the Feedback of step n is taken only after that Feedback."""
    link = _run(["step0", "step1", "feedback0", "shutdown"], tmp_path)
    states = [m for m in link.sent if m.kind == "farfield_state"]
    assert [m.step for m in states] == [0, 1]
    assert not [s for s in link.logs if "refused" in s]
