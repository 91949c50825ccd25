"""Wire contract: every message round-trips; decoding refuses wrong types, shapes, non-finite
values and unknown versions with a ContractError naming the field; JSON Schema files are fresh."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from wavecouple.schemas import keys
from wavecouple.schemas.codec import ContractError, decode_message, encode_message, packb, unpackb
from wavecouple.schemas.messages import (MESSAGES, SCHEMA_VERSION, Announce, BodyState, Checkpoint, CheckpointDone, Configure,
                              Diagnostics, Drive, Error, FarfieldReady, FarfieldState, Feedback, NearfieldReady,
                              NearfieldState, Overwrite, Points, Register, RelaxTarget, Shutdown, Step, Surface, Velocities,
                              check_farfield_state, check_nearfield_state, scene_hash)

H = dict(run_id="r1", step=3, t=0.15, sender="broker")
Z = np.linspace(-1, 0, 5)


def samples() -> dict[str, object]:
    v = Velocities(u_start=Z, w_start=Z, u=Z, w=Z)
    diag = Diagnostics(particles=100, substeps=7, compute_s=0.1, dt_last=1e-3, fluid_volume=1.0, lost_particles=0)
    return {
        "announce": Announce(**H, version="0.1.0", scene_hash="abc", needs=["farfield"]),
        "register": Register(**{**H, "sender": "nearfield/z1"}, role="nearfield", zone="z1", version="0.1.0",
                             capabilities=["checkpoint"], pid=12, host="h", instance="i1", instance_key="0" * 32),
        "configure": Configure(**H, instance="i1", scene={"name": "x"}, scene_hash="abc", mode="two-way", zone="z1"),
        "farfield_ready": FarfieldReady(**{**H, "sender": "farfield"}, nx=11, dx=0.1, levels=8,
                                        x_req={"z1": np.arange(3.0)}, gauges=np.array([1.0]), build_s=0.1),
        "nearfield_ready": NearfieldReady(**{**H, "sender": "nearfield/z1"}, zone="z1", particles=10, dp=0.05,
                                          layer_z_left=Z, layer_z_right=Z, layer_x_rest_left=1.0,
                                          layer_x_rest_right=2.0, build_s=0.0),
        "checkpoint": Checkpoint(**H, path="/tmp/x"),
        "checkpoint_done": CheckpointDone(**{**H, "sender": "farfield"}, path="/tmp/x/ff.h5", size=10, sha256="0" * 64),
        "shutdown": Shutdown(**H, reason="failed: farfield died", ok=False, retry="r2"),
        "error": Error(**H, message="boom", target="farfield"),
        "step": Step(**H, dt=0.05, points={"z1": {"left": Points(x=Z * 0, z=Z), "right": Points(x=Z * 0 + 1, z=Z)}}),
        "farfield_state": FarfieldState(**{**H, "sender": "farfield"}, velocities={"z1": {"left": v, "right": v}},
                                        surface={"z1": Surface(eta=np.zeros(3), phi=np.zeros(3))},
                                        gauges=np.zeros(2), compute_s=0.01),
        "drive": Drive(**H, zone="z1", t_end=0.2, left_start=Z, left_end=Z, right_start=Z, right_end=Z,
                       x_req=np.arange(3.0),
                       relax={"left": RelaxTarget(x=np.arange(3.0), z=Z[:2], u_start=np.ones(6), w_start=np.zeros(6),
                                                  u_end=np.ones(6), w_end=np.zeros(6))}),
        "nearfield_state": NearfieldState(**{**H, "sender": "nearfield/z1"}, zone="z1",
                                          eta_sph=np.array([0.0, np.nan, 0.1]), u_s=np.zeros(3), w_s=np.zeros(3),
                                          bodies=[BodyState(position=(1, 2, 3), velocity=(0, 0, 0), force=(0, 1, 0))],
                                          diagnostics=diag, step_s=0.5),
        "feedback": Feedback(**H, zones={"z1": Overwrite(x_lo=0, x_hi=2, x=np.arange(3.0), eta=np.zeros(3),
                                                        phi=np.zeros(3))}),
    }


def _eq(a, b):
    if isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    elif isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _eq(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _eq(x, y)
    else:
        assert a == b


def test_every_message_has_a_sample_and_round_trips():
    s = samples()
    assert set(s) == set(MESSAGES)
    for kind, msg in s.items():
        back = decode_message(encode_message(msg))
        assert type(back) is type(msg) and back.kind == kind
        _eq(msg.model_dump(), back.model_dump())
        for f in ("run_id", "step", "t", "sender", "schema_version"):
            assert getattr(back, f) == getattr(msg, f)
        assert keys.KEY_KIND[kind]


@settings(max_examples=40, deadline=None)
@given(n=st.integers(0, 40), step=st.integers(0, 10**6), t=st.floats(0, 1e6),
       zone=st.from_regex(r"[A-Za-z][A-Za-z0-9_-]{0,8}", fullmatch=True))
def test_lockstep_round_trip_hypothesis(n, step, t, zone):
    rng = np.random.default_rng(n)
    x = rng.normal(size=n)
    m = Drive(run_id="r", step=step, t=t, sender="broker", zone=zone, t_end=t + 1.0, left_start=x, left_end=x,
              right_start=x[::-1].copy(), right_end=x, x_req=rng.normal(size=n + 1))
    back = decode_message(encode_message(m), expect=Drive)
    _eq(m.model_dump(), back.model_dump())


def _mutated(kind, path, value):
    d = unpackb(encode_message(samples()[kind]))
    node = d
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return packb(d)


@pytest.mark.parametrize("kind, path, value, field", [
    ("step", ["points", "z1", "left", "xz"], np.zeros((3, 5)), "points.z1.left"),        # 3 rows, not x, z
    ("step", ["points", "z1", "left", "xz"], np.array([[0.0, np.inf], [0, 0]]), "points.z1.left.xz"),
    ("step", ["points", "z1", "left", "xz"], np.zeros((2, 5), np.int64), "points.z1.left.xz"),  # int where float
    ("step", ["points", "z1", "left", "xz"], np.zeros(10), "points.z1.left.xz"),         # 1-D
    ("step", ["points", "z1", "left", "xz"], "0,0,0", "points.z1.left.xz"),
    ("step", ["points", "z1", "left", "z"], np.zeros(5), "points.z1.left.z"),            # not a wire field
    ("step", ["points", "z1", "middle"], {"xz": np.zeros((2, 1))}, "points.z1.middle"),
    ("step", ["dt"], -1.0, "dt"),
    ("step", ["t"], float("nan"), "t"),
    ("step", ["step"], "3", "step"),
    ("step", ["surprise"], 1, "surprise"),
    ("farfield_state", ["velocities", "z1", "left", "uw"], np.zeros((3, 5)), "velocities.z1.left"),  # 3 rows, not 4
    ("farfield_state", ["velocities", "z1", "left", "uw"], np.zeros(20), "velocities.z1.left.uw"),     # 1-D
    ("farfield_state", ["velocities", "z1", "left", "w"], np.zeros(5), "velocities.z1.left.w"),        # not a wire field
    ("drive", ["relax", "left", "uw"], np.zeros((4, 5)), "relax.left"),                               # 5 values, 2 x 3 grid
    ("farfield_state", ["gauges"], np.array([np.nan, 0.0]), "gauges"),
    ("nearfield_state", ["u_s"], np.zeros(2), "nearfield_state"),
    ("nearfield_state", ["bodies", 0, "position"], [1.0, 2.0], "bodies.0.position"),
    ("feedback", ["zones", "z1", "eta"], np.array([0.0, np.nan, 0.0]), "zones.z1.eta"),
    ("register", ["sender"], "nearfield/z2", "register"),
    ("register", ["run_id"], "bad/run", "run_id"),
])
def test_decoding_refuses_and_names_the_field(kind, path, value, field):
    with pytest.raises(ContractError) as ei:
        decode_message(_mutated(kind, path, value))
    err = ei.value
    assert field in str(err), str(err)
    assert str(err).startswith(kind), str(err)


def test_unknown_version_kind_and_wrong_expectation():
    with pytest.raises(ContractError, match="unknown schema version 99") as ei:
        decode_message(_mutated("step", ["schema_version"], 99))
    assert ei.value.field == "schema_version"
    with pytest.raises(ContractError, match="unknown message kind"):
        decode_message(_mutated("step", ["kind"], "teleport"))
    with pytest.raises(ContractError, match="expected FarfieldState"):
        decode_message(encode_message(samples()["step"]), expect=FarfieldState)
    with pytest.raises(ContractError, match="must be a map"):
        decode_message(packb([1, 2]))


def test_cross_message_shapes():
    s = samples()
    step, state = s["step"], s["farfield_state"]
    check_farfield_state(step, state, {"z1": np.arange(3.0)})
    with pytest.raises(ContractError, match=r"velocities.z1.left.uw: 5 values per row for 6 sample points"):
        bigger = step.model_copy(update={"points": {"z1": {"left": Points(x=np.zeros(6), z=np.zeros(6))}}})
        check_farfield_state(bigger, state, {})
    with pytest.raises(ContractError, match=r"surface.z1.eta: 3 values for 4 points"):
        check_farfield_state(step, state, {"z1": np.arange(4.0)})
    with pytest.raises(ContractError, match="surface.z2"):
        check_farfield_state(step, state, {"z2": np.arange(3.0)})
    drive, ns = s["drive"], s["nearfield_state"]
    check_nearfield_state(drive, ns, n_bodies=1)
    with pytest.raises(ContractError, match="eta_sph: 3 values for 4"):
        check_nearfield_state(drive.model_copy(update={"x_req": np.arange(4.0)}), ns)
    with pytest.raises(ContractError, match="bodies"):
        check_nearfield_state(drive, ns, n_bodies=2)


def test_nan_allowed_only_where_documented():
    ns = samples()["nearfield_state"]
    assert np.isnan(decode_message(encode_message(ns)).eta_sph[1])
    with pytest.raises(ContractError, match="diagnostics.compute_s"):
        decode_message(_mutated("nearfield_state", ["diagnostics", "compute_s"], float("nan")))


def test_keys():
    assert keys.key("r42", "nearfield", "wec1", "state") == "wavecouple/@v1/r42/nearfield/wec1/state"
    assert keys.key("r42", "farfield", None, "step") == "wavecouple/@v1/r42/farfield/_/step"
    assert keys.alive("r42", "nearfield", "wec1") == "wavecouple/@v1/r42/alive/nearfield/wec1"
    assert keys.broadcast("r42", "shutdown") == "wavecouple/@v1/r42/broker/_/shutdown"
    assert keys.parse("wavecouple/@v1/r42/nearfield/wec1/state") == \
        {"run": "r42", "role": "nearfield", "zone": "wec1", "kind": "state"}
    assert keys.parse(keys.alive("r", "farfield"))["kind"] == "alive"
    for bad in [("r/1", "farfield", None, "x"), ("r", "nearfield", None, "x"), ("r", "pilot", None, "x"),
                ("r", "nearfield", "a*", "x")]:
        with pytest.raises(ValueError):
            keys.key(*bad)


def test_scene_hash_is_canonical():
    assert scene_hash({"a": 1, "b": [1, 2]}) == scene_hash({"b": [1, 2], "a": 1})
    assert scene_hash({"a": 1}) != scene_hash({"a": 2})


def test_json_schema_files_are_fresh():
    from wavecouple.schemas.export import stale
    bad = stale()
    assert not bad, f"stale schemas/json files {bad}: run `python -m wavecouple.schemas.export`"
    assert SCHEMA_VERSION == 4  # a change of the wire format bumps it (the json files above show the change)


def test_packed_series_read_back_by_name():
    """Velocities and RelaxTarget travel as one (4, n) array; built by keyword, read back by name, and
    a missing or ragged series is refused naming it."""
    a = np.arange(4.0)
    v = decode_message(encode_message(FarfieldState(
        **{**H, "sender": "farfield"}, velocities={"z1": {"left": Velocities(u_start=a, w_start=a + 1, u=a + 2, w=a + 3)}},
        gauges=np.zeros(0), compute_s=0.0))).velocities["z1"]["left"]
    assert v.uw.shape == (4, 4)
    for k, name in enumerate(Velocities.ROWS):
        np.testing.assert_array_equal(getattr(v, name), a + k)
    r = RelaxTarget(x=np.arange(2.0), z=np.arange(3.0), u_start=np.full(6, 1.0), w_start=np.full(6, 2.0),
                    u_end=np.full(6, 3.0), w_end=np.full(6, 4.0))
    assert [float(getattr(r, n)[0]) for n in RelaxTarget.ROWS] == [1.0, 2.0, 3.0, 4.0]
    with pytest.raises(ValueError, match="w missing"):
        Velocities(u_start=a, w_start=a, u=a)
    with pytest.raises(ValueError, match=r"one length \(got u_start \[4\], w_start \[4\], u \[4\], w \[3\]\)"):
        Velocities(u_start=a, w_start=a, u=a, w=a[:3])
