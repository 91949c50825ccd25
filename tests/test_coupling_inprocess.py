"""A coupled run in one process (wavecouple.services.coupling.inprocess: the solvers stepped in turn
through the pure coupling step) writes the same results.h5 arrays, bit for bit, as the services over
loopback Zenoh (wavecouple.services.broker.run.run_scene).

Not compared, as they differ between any two runs:

* ``/timing/*`` and ``/zones/<z>/compute_s`` (and that attribute): wall-clock seconds;
* root attributes ``run_id`` (a new id per run), ``wall_time_s`` (wall clock), ``services`` (the
  hosts and process ids that took part) and ``refused`` (messages the broker refused: messaging);
* the dimension scales' object references (compared by the scales' names instead).
"""
from __future__ import annotations

import h5py
import numpy as np
import pytest

from wavecouple.schemas.scene import load_scene, validate_scene
from wavecouple.services.broker.fakes import tiny_scene
from wavecouple.services.coupling.inprocess import run_inprocess

pytestmark = pytest.mark.integration

RUN_SPECIFIC_ATTRS = {"run_id", "wall_time_s", "services", "refused"}
SCALE_REFS = {"DIMENSION_LIST", "REFERENCE_LIST"}  # object references into their own file: compared by scale name
FAKES = {"farfield": "wavecouple.services.broker.fakes:farfield",
         "nearfield": "wavecouple.services.broker.fakes:nearfield"}


def wall_clock(name: str) -> bool:
    return name.startswith("timing/") or name.endswith("/compute_s")


def assert_same_results(a_path, b_path) -> int:
    """Every dataset and attribute of the two files equal bit for bit (NaN where NaN), save the
    run-specific ones; returns the number of datasets compared."""
    with h5py.File(a_path, "r") as a, h5py.File(b_path, "r") as b:
        names = {}
        for f in (a, b):
            found = []
            f.visititems(lambda n, o: found.append(n) if isinstance(o, h5py.Dataset) else None)
            names[f] = sorted(found)
        assert names[a] == names[b]
        compared = 0
        for n in names[a]:
            if wall_clock(n):
                continue
            x, y = a[n][()], b[n][()]
            assert x.dtype == y.dtype and x.shape == y.shape, n
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f"{n} differs"
            assert ([[sc.name for sc in d.values()] for d in a[n].dims]
                    == [[sc.name for sc in d.values()] for d in b[n].dims]), f"{n}: other dimension scales"
            compared += 1
        groups = [""]
        a.visit(lambda n: groups.append(n) if isinstance(a[n], h5py.Group) else None)
        for g in groups + names[a]:
            ka, kb = (set(f[g or "/"].attrs) - RUN_SPECIFIC_ATTRS - {"compute_s"} - SCALE_REFS for f in (a, b))
            assert ka == kb, g
            for k in ka:
                assert np.array_equal(a[g or "/"].attrs[k], b[g or "/"].attrs[k]), f"{g}/@{k} differs"
        assert a.attrs["status"] == "complete"
    return compared


def both(tmp_path, scene, factories=None):
    from wavecouple.services.broker.run import run_scene

    rc = run_scene(scene, tmp_path / "zenoh", progress=False, report=False, factories=factories)
    assert rc == 0, (tmp_path / "zenoh" / "logs")
    kw = {} if factories is None else dict(farfield=factories["farfield"], nearfield=factories["nearfield"])
    return tmp_path / "zenoh" / "results.h5", run_inprocess(scene, tmp_path / "inprocess", **kw)


@pytest.mark.parametrize("mode, zones", [("two-way", 2), ("one-way", 1), ("none", 1)])
def test_fake_solvers_in_process_as_over_zenoh(tmp_path, mode, zones):
    scene, _ = validate_scene(tiny_scene(mode, zones, duration=0.5, bodies=True))
    a, b = both(tmp_path, scene, FAKES)
    # a floor on the datasets compared, so that an empty file cannot pass
    assert assert_same_results(a, b) >= {"two-way": 20, "one-way": 15, "none": 3}[mode]


@pytest.mark.slow
def test_real_solvers_in_process_as_over_zenoh(tmp_path, cached_kernels):
    """A shipped scene with a zone, 1 s of it with particle snapshots: far field, SPH and interface maths
    in one process give the services' results.h5 exactly.  Both sides load the SPH kernels from numba's
    cache (the in-process run in a fresh interpreter): see the ``cached_kernels`` fixture."""
    import json
    import subprocess
    import sys

    from wavecouple import scenes
    from wavecouple.services.broker.run import run_scene

    scene, _ = load_scene(scenes.path("wave3_stokes3_quick"), ["run.duration=1.0", "run.snapshot_every=0.5"])
    cached_kernels(scene)
    assert run_scene(scene, tmp_path / "zenoh", progress=False, report=False) == 0, tmp_path / "zenoh" / "logs"
    (tmp_path / "scene.json").write_text(json.dumps(scene.model_dump(mode="json")))
    code = ("import json, sys; from wavecouple.schemas.scene import validate_scene; "
            "from wavecouple.services.coupling.inprocess import run_inprocess; "
            "s, _ = validate_scene(json.load(open(sys.argv[1]))); run_inprocess(s, sys.argv[2])")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path / "scene.json"), str(tmp_path / "inprocess")],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    a, b = tmp_path / "zenoh" / "results.h5", tmp_path / "inprocess" / "results.h5"
    with h5py.File(b, "r") as f:
        assert f["zones/z1/eta_sph"].shape[0] == 20 and f["zones/z1/substeps"][-1] > 20
        assert f["zones/z1/snapshots/time"].shape == f["gauges/snapshots/time"].shape == (3,)  # t = 0, 0.5, 1
    assert assert_same_results(a, b) > 10
