"""Particle snapshots (run.snapshot_every) from a coupled run over loopback Zenoh, into results.h5, out
to ParaView's formats and read back by VTK's own readers; results.h5 opened by xarray as netCDF-4."""
from __future__ import annotations

import h5py
import numpy as np
import pytest

from wavecouple.schemas.messages import snapshot_due
from wavecouple.schemas.scene import load_scene


def test_snapshot_due_at_every_multiple_once():
    dt, every = 0.05, 0.2
    t = dt * np.arange(0, 41)
    due = [n for n in range(40) if snapshot_due(t[n], t[n + 1], every)]
    assert [round(t[n + 1], 9) for n in due] == [round(every * k, 9) for k in range(1, 11)]
    assert not any(snapshot_due(a, a + dt, 0.0) for a in t)
    assert snapshot_due(0.0, 1.0, 0.25)  # a step longer than the interval: one snapshot, at its end


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """wave3_stokes3_quick, 2 s two-way over Zenoh with snapshots every second (t = 0, 1, 2)."""
    from wavecouple import scenes
    from wavecouple.services.broker.run import run_scene

    out = tmp_path_factory.mktemp("snap")
    scene, _ = load_scene(scenes.path("wave3_stokes3_quick"), ["run.duration=2.0", "run.snapshot_every=1.0"])
    assert run_scene(scene, out, progress=False, report=True) == 0, out / "logs"
    return out


@pytest.mark.integration
def test_snapshots_in_results(run_dir):
    from wavecouple.services.broker.reading import open_results

    with h5py.File(run_dir / "results.h5", "r") as f:
        z = f["zones/z1"]
        assert np.allclose(z["snapshots/time"][()], [0.0, 1.0, 2.0])
        last = z["snapshots/000002"]
        n = last["x"].shape[0]
        assert n == int(z["particles"][-1]) - int(z["lost_particles"][-1])  # every particle but the lost
        assert np.all(np.diff(last["pid"][()]) > 0)                         # in particle-id order
        assert set(np.unique(last["kind"][()])) >= {0, 1, 2}                # fluid, boundary, layers
        assert last["x"].attrs["units"] == "m" and last["p"].attrs["units"] == "Pa"
        fluid = last["kind"][()] == 0
        # the fluid's pressure is hydrostatic to first order: rho g (eta - z) at the bed, within the wave
        zbed = last["z"][()][fluid].min()
        p_bed = last["p"][()][fluid][last["z"][()][fluid] < zbed + 0.03].mean()
        assert p_bed == pytest.approx(1000 * 9.81 * (-zbed), rel=0.15)
        ff = f["gauges/snapshots"]
        assert np.allclose(ff["time"][()], [0.0, 1.0, 2.0])
        assert ff["000002/x"].shape == ff["000002/eta"].shape and ff["000002/x"].shape[0] > 50
    run = open_results(run_dir)
    assert run.zones["z1"].snapshot["t"] == pytest.approx(2.0) and run.zones["z1"].snapshot_times.size == 3
    assert (run_dir / "zone_z1_surface.png").exists()
    assert "no particle snapshot" not in (run_dir / "report.md").read_text()


@pytest.mark.integration
@pytest.mark.parametrize("fmt", ["vtu", "vtkhdf"])
def test_export_read_back_by_vtk(run_dir, tmp_path, fmt):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    from wavecouple.services.export import export_run

    files = export_run(run_dir, to=fmt, out=tmp_path)
    names = {p.name for p in files}
    assert {f"z1_{k:06d}.{fmt}" for k in range(3)} <= names and f"farfield_000002.{fmt}" in names
    if fmt == "vtu":
        assert {"z1.pvd", "farfield.pvd"} <= names
        assert 'timestep="1.0"' in (tmp_path / "z1.pvd").read_text()
    def read(path):  # a fresh reader a file: vtkHDFReader keeps the first file's data on a new name
        reader = vtk.vtkXMLUnstructuredGridReader() if fmt == "vtu" else vtk.vtkHDFReader()
        reader.SetFileName(str(path))
        reader.Update()
        return reader.GetOutput()

    with h5py.File(run_dir / "results.h5", "r") as f:
        for k in range(3):
            grid = read(tmp_path / f"z1_{k:06d}.{fmt}")
            pts = vtk_to_numpy(grid.GetPoints().GetData())
            pd = grid.GetPointData()
            s = f[f"zones/z1/snapshots/{k:06d}"]
            assert grid.GetNumberOfCells() == s["x"].shape[0]
            assert np.array_equal(pts[:, 0], s["x"][()]) and np.array_equal(pts[:, 2], s["z"][()])
            assert not pts[:, 1].any()
            vel = vtk_to_numpy(pd.GetArray("velocity"))
            assert np.array_equal(vel[:, 0], s["u"][()]) and np.array_equal(vel[:, 2], s["w"][()])
            for name, key in (("pressure", "p"), ("density", "rho"), ("kind", "kind")):
                assert np.array_equal(vtk_to_numpy(pd.GetArray(name)), s[key][()]), name
        line = read(tmp_path / f"farfield_000002.{fmt}")
        assert np.array_equal(vtk_to_numpy(line.GetPoints().GetData())[:, 2], f["gauges/snapshots/000002/eta"][()])
        assert line.GetNumberOfCells() == f["gauges/snapshots/000002/x"].shape[0] - 1


def test_export_without_snapshots_says_how(tmp_path):
    from wavecouple.services.broker.fakes import tiny_scene
    from wavecouple.schemas.scene import validate_scene
    from wavecouple.services.coupling.inprocess import run_inprocess
    from wavecouple.services.export import export_run

    scene, _ = validate_scene(tiny_scene("two-way", 1, duration=0.2))
    p = run_inprocess(scene, tmp_path / "run", farfield="wavecouple.services.broker.fakes:farfield",
                      nearfield="wavecouple.services.broker.fakes:nearfield")
    with pytest.raises(ValueError, match="run.snapshot_every"):
        export_run(p, to="vtkhdf", out=tmp_path / "out")
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match="vtu, vtkhdf"):
        export_run(p, to="csv", out=tmp_path / "out")


def test_results_open_in_xarray_with_coordinates(tmp_path):
    """results.h5 is netCDF-4 readable: eta(time, x) with the gauges' real times and positions."""
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    from wavecouple.services.broker.fakes import tiny_scene
    from wavecouple.schemas.scene import validate_scene
    from wavecouple.services.coupling.inprocess import run_inprocess

    scene, _ = validate_scene(tiny_scene("two-way", 1, duration=0.5, bodies=True))
    p = run_inprocess(scene, tmp_path / "run", farfield="wavecouple.services.broker.fakes:farfield",
                      nearfield="wavecouple.services.broker.fakes:nearfield")
    with h5py.File(p, "r") as f:
        t, x, eta = f["gauges/time"][()], f["gauges/x"][()], f["gauges/eta"][()]
    ds = xr.open_dataset(p, group="gauges", engine="h5netcdf")
    assert ds["eta"].dims == ("time", "x")
    assert np.array_equal(ds["time"].values, t) and np.array_equal(ds["x"].values, x)
    assert np.array_equal(ds["eta"].values, eta) and ds["eta"].attrs["units"] == "m"
    assert np.allclose(t, 0.05 * np.arange(1, 11))
    z = xr.open_dataset(p, group="zones/z1", engine="h5netcdf")
    assert z["eta_sph"].dims == ("time", "x") and z["layer_left"].dims == ("time", "layer_left_index")
    b = xr.open_dataset(p, group="zones/z1/bodies/0", engine="h5netcdf")
    assert b["position"].dims == ("time", "component") and b.sizes["time"] == t.size
    # the pandas one-liner of the README
    df = ds["eta"].to_pandas()
    assert list(df.columns) == list(x) and df.index.name == "time"


@pytest.mark.integration
def test_animate_writes_one_frame_a_snapshot(run_dir, tmp_path):
    from PIL import Image

    from wavecouple.services.animate import animate_zone

    p = animate_zone(run_dir, zone="z1", out=tmp_path / "z1.gif")
    with Image.open(p) as im:
        assert im.n_frames == 3 and im.size[0] > 500
    with pytest.raises(ValueError, match="zones"):
        animate_zone(run_dir, zone="nope", out=tmp_path / "x.gif")


@pytest.mark.integration
def test_cli_export_and_animate(run_dir, tmp_path, caplog):
    from wavecouple.services.cli import main

    assert main(["export", str(run_dir), "--to", "vtkhdf", "--out", str(tmp_path / "vtk")]) == 0
    assert len(list((tmp_path / "vtk").glob("z1_*.vtkhdf"))) == 3
    assert main(["animate", str(run_dir), "--zone", "z1", "--out", str(tmp_path / "z1.webm")]) == 2
    assert ".gif or .mp4" in caplog.text and not (tmp_path / "z1.webm").exists()
    assert main(["export", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x")]) == 2


def test_a_stand_alone_case_takes_the_same_key(tmp_path):
    from wavecouple.services.export import export_run
    from wavecouple.services.nearfield.cases import run_case

    p = run_case("still-water", dict(duration=0.2, dp=0.03, snapshot_every=0.1), tmp_path / "c")
    with h5py.File(p, "r") as f:
        assert np.allclose(f["case/snapshots/time"][()], [0.0, 0.1, 0.2])
        assert f["case/snapshots/000001/kind"].shape == f["case/snapshots/000001/x"].shape
    files = export_run(p, to="vtkhdf", out=tmp_path / "vtk")
    assert sorted(q.name for q in files if q.suffix == ".vtkhdf") == [f"case_{k:06d}.vtkhdf" for k in range(3)]
