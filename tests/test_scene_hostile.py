"""Bad or hostile scene input is refused before anything starts, naming the key: non-finite numbers
anywhere, malformed --set paths, and runs that cannot fit this machine (the cost estimate)."""
from __future__ import annotations

import math
import time

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from wavecouple import scenes
from wavecouple.schemas.scene import SceneError, load_scene, read_scene_dict


def _leaves(node, path=()):
    """Every number in a scene dict, as (dotted path, value)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, path + (str(i),))
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield ".".join(path), node


SHIPPED = scenes.names()
PATHS = sorted({p for name in SHIPPED for p, _ in _leaves(read_scene_dict(scenes.path(name)))})


@pytest.mark.parametrize("name", SHIPPED)
def test_every_number_of_every_shipped_scene_refuses_inf_and_nan(name):
    """inf, -inf and nan in any number of a shipped scene: a SceneError naming that key, nothing else."""
    paths = [p for p, _ in _leaves(read_scene_dict(scenes.path(name)))]
    assert len(paths) > 10
    for path in paths:
        for bad in ("inf", "-inf", "nan"):
            with pytest.raises(SceneError) as e:
                load_scene(scenes.path(name), [f"{path}={bad}"])
            assert path in "\n".join(e.value.problems), (path, bad, e.value.problems)


SEGMENT = st.one_of(st.sampled_from(["flume", "wave", "farfield", "zones", "coupling", "run", "bodies", "sph", "x",
                                     "dp", "length", "0", "1", "-1", "99", "", "sub"]),
                    st.text(alphabet="abcxyz_.-0123456789", max_size=6))
VALUE = st.one_of(st.sampled_from(["inf", "-inf", "nan", "1e308", "1e-320", "-0.0", "[]", "{}", "[inf]",
                                   "[1.0, nan]", '"x"', "true", "0", "-1", "1e400", "[[0.0, inf]]"]),
                  st.floats(allow_nan=True, allow_infinity=True).map(repr),
                  st.text(max_size=8))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.one_of(st.sampled_from(PATHS), st.lists(SEGMENT, min_size=1, max_size=4).map(".".join)),
       value=VALUE)
def test_no_set_string_gives_a_traceback_or_a_non_finite_scene(path, value):
    """Any --set path and value: the scene loads, or a SceneError says why; a scene that loads holds only
    finite numbers."""
    try:
        scene, _ = load_scene(scenes.path("wec_quick"), [f"{path}={value}"])
    except SceneError as e:
        assert e.problems and all(isinstance(p, str) and p for p in e.problems)
        return
    for p, v in _leaves(scene.model_dump(mode="python")):
        assert math.isfinite(v), (path, value, p, v)


def test_set_paths_name_what_is_wrong():
    cases = {"zones.-1.dp=0.1": "is not an index of zones", "zones.7.dp=0.1": "a list of 1: 0 to 0",
             "flume.length.sub=1": "flume.length is a value", "zones..dp=1": "empty key part",
             "zones.0.bodies.0.x=1": "an empty list"}
    for item, msg in cases.items():
        with pytest.raises(SceneError) as e:
            load_scene(scenes.path("wave3_stokes3_quick"), [item])
        assert msg in "\n".join(e.value.problems), (item, e.value.problems)


BIG = ["flume.length=120", "farfield.absorption=[100.0,120.0]", "zones.0.x=[20.0,70.0]", "zones.0.dp=0.00001",
       "run.gauges=[10.0]"]


def test_the_cost_estimate_refuses_what_cannot_fit_in_under_a_second():
    """dp = 1e-5 m over a 50 m zone: 3.5e11 particles, ~350 TB; refused with the estimate in the message."""
    from wavecouple.services import cost

    scene, _ = load_scene(scenes.path("wave3_stokes3_quick"), BIG)
    t0 = time.perf_counter()
    est = cost.estimate(scene)
    why = cost.refusal(est, cost.available_memory_mb())
    assert time.perf_counter() - t0 < 1.0
    n = est.zones["z1"]["particles"]
    assert n == pytest.approx(50 * 0.7 / 1e-10, rel=0.01)       # the fluid alone: 3.5e11
    assert why and "TB" in why and "zones.<i>.dp" in why and "--force" in why
    assert cost.refusal(est, 1e12) is None                       # a machine with 1 PB would take it


def test_the_estimate_is_near_a_built_zone():
    """The particle count against the zone built for real (wave III quick at dp 0.05 and 0.02 m): within
    10 %, the estimate's stated 7 % with a margin."""
    from wavecouple.services import cost
    from wavecouple.services.nearfield.build import nearfield_from_zone

    for dp in (0.05, 0.02):
        scene, _ = load_scene(scenes.path("wave3_stokes3_quick"), [f"zones.0.dp={dp}"])
        built = nearfield_from_zone(scene, "z1").N
        assert cost.estimate(scene).zones["z1"]["particles"] == pytest.approx(built, rel=0.10), (dp, built)


def test_run_refuses_before_anything_starts(tmp_path, caplog):
    from wavecouple.services.cli import main

    sets = sum((["--set", s] for s in BIG), [])
    t0 = time.perf_counter()
    assert main(["run", "wave3_stokes3_quick", "--out", str(tmp_path / "big"), *sets]) == 2
    assert time.perf_counter() - t0 < 10 and not (tmp_path / "big").exists()
    assert "particles" in caplog.text and "available" in caplog.text
    assert main(["check", "wave3_stokes3_quick", *sets]) == 1


def test_wall_limit_stops_the_run_and_keeps_the_steps(tmp_path):
    import h5py

    from wavecouple.schemas.scene import validate_scene
    from wavecouple.services.broker.fakes import tiny_scene
    from wavecouple.services.broker.run import run_scene

    data = tiny_scene("two-way", 1, duration=60.0)
    data["run"]["wall_limit_s"] = 2.0
    scene, _ = validate_scene(data)
    t0 = time.perf_counter()
    rc = run_scene(scene, tmp_path, progress=False, report=False,
                   factories={"farfield": "wavecouple.services.broker.fakes:farfield",
                              "nearfield": "wavecouple.services.broker.fakes:nearfield"})
    assert rc == 1 and time.perf_counter() - t0 < 40
    with h5py.File(tmp_path / "results.h5", "r") as f:
        assert str(f.attrs["status"]).startswith("failed: wall-clock limit: run.wall_limit_s = 2 s")
        n = int(f.attrs["steps"])
        assert 1 <= n < 1200 and f["gauges/eta"].shape[0] == n
