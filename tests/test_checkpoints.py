"""Checkpoints (wavecouple.services.checkpoints, docs/architecture.md#checkpoints-and-resume): every file
written atomically; broker.json, written last, carries the manifest (the commit marker); a resume
verifies the folder before anything is touched and refuses a damaged, mixed, foreign or manifest-less
checkpoint in seconds naming the file (exit 2, the run folder unchanged); ``--resume latest``;
``--keep-checkpoints``; checkpoint steps decided lazily; the exit codes and status of a run stopped
by SIGINT (130) or SIGTERM (143), every service stopped."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import h5py
import numpy as np
import pytest

from wavecouple.schemas.scene import validate_scene
from wavecouple.services import checkpoints
from wavecouple.services.broker.fakes import tiny_scene
from wavecouple.services.broker.state import BrokerState
from wavecouple.services.checkpoints import CheckpointError, Schedule, atomic_file

BROKER = [sys.executable, "-m", "wavecouple.services.broker.run"]
REFUSED_WITHIN_S = 20.0   # a refusal reads a few small files: seconds, never the services' start-up


def scene_of(d: dict):
    return validate_scene(d, "test scene")[0]


def tree(folder: Path) -> dict:
    """Every file under ``folder``: relative path → (size, mtime_ns, SHA-256)."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns,
                                         hashlib.sha256(p.read_bytes()).hexdigest())
            for p in sorted(folder.rglob("*")) if p.is_file()}


# --------------------------------------------------------------------------- the atomic writer


def test_atomic_file_killed_midway_leaves_no_file_under_the_final_name(tmp_path):
    target = tmp_path / "farfield.h5"
    with pytest.raises(RuntimeError, match="killed"):
        with atomic_file(target) as tmp:
            with open(tmp, "wb") as f:
                f.write(b"x" * 1000)
                raise RuntimeError("killed midway")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []          # the temporary file is gone too
    # an existing file is kept whole when its replacement fails
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_file(target) as tmp, h5py.File(tmp, "w") as f:
            f.attrs["step"] = 3
            raise RuntimeError("killed midway")
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["farfield.h5"]


def test_atomic_file_renames_the_whole_file_into_place(tmp_path):
    target = tmp_path / "broker.json"
    with atomic_file(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name != target.name
        tmp.write_text("{}")
        assert not target.exists()                 # nothing under the final name until the rename
    assert target.read_text() == "{}" and [p.name for p in tmp_path.iterdir()] == ["broker.json"]
    checkpoints.write_text(target, '{"a": 1}')
    assert json.loads(target.read_text()) == {"a": 1}


# --------------------------------------------------------------------------- a short run with checkpoints


def run_broker(scene_file: Path, out: Path, *extra: str, timeout: float = 120):
    t0 = time.monotonic()
    r = subprocess.run(BROKER + [str(scene_file), "--out", str(out), "--fake", "--no-report", "--no-progress", *extra],
                       capture_output=True, text=True, timeout=timeout)
    return r, time.monotonic() - t0


SCENE = tiny_scene("two-way", 2, duration=0.5)   # 10 steps of 0.05 s, two zones: three services


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    """A finished fake run checkpointed every 2 steps, all kept: checkpoint-2, -4, -6, -8."""
    base = tmp_path_factory.mktemp("cp")
    (base / "scene.json").write_text(json.dumps(SCENE))
    r, _ = run_broker(base / "scene.json", base / "out", "--checkpoint-every", "2", "--keep-checkpoints", "all")
    assert r.returncode == 0, r.stderr[-3000:]
    return base


@pytest.fixture()
def run_copy(done, tmp_path):
    """A copy of the finished run (mtimes kept) to damage, with its scene file."""
    shutil.copytree(done / "out", tmp_path / "out", copy_function=shutil.copy2)
    shutil.copy2(done / "scene.json", tmp_path / "scene.json")
    return tmp_path


def test_every_checkpoint_has_a_manifest_of_its_files(done):
    out = done / "out"
    assert sorted(p.name for p in out.glob("checkpoint-*")) == [f"checkpoint-{n}" for n in (2, 4, 6, 8)]
    for n in (2, 4, 6, 8):
        d = out / f"checkpoint-{n}"
        # no temporary file left behind, and the folder's layout as before
        assert sorted(p.name for p in d.iterdir()) == ["broker.json", "farfield.h5", "nearfield-z1.h5",
                                                      "nearfield-z2.h5"]
        data = json.loads((d / "broker.json").read_text())
        man = data["manifest"]
        assert man["step"] == n and man["t"] == pytest.approx(0.05 * n)
        assert man["version"] and man["scene_hash"] == data["scene_hash"]
        assert {e["service"]: e["name"] for e in man["files"]} == {
            "farfield": "farfield.h5", "nearfield/z1": "nearfield-z1.h5", "nearfield/z2": "nearfield-z2.h5"}
        for e in man["files"]:
            p = d / e["name"]
            assert e["size"] == p.stat().st_size and e["sha256"] == hashlib.sha256(p.read_bytes()).hexdigest()
            with h5py.File(p, "r") as f:
                assert f.attrs["step"] == n
        assert BrokerState.load(d / "broker.json").step == n   # the state reads as before
        cp = checkpoints.verify(d, scene_of(SCENE), results=out / "results.h5")
        assert cp.step == n and set(cp.files) == {"farfield", "nearfield/z1", "nearfield/z2"}


def _truncate(d: Path) -> None:
    p = d / "nearfield-z1.h5"
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])


def _swap_in_another_step(d: Path) -> None:
    shutil.copy2(d.parent / "checkpoint-4" / "nearfield-z2.h5", d / "nearfield-z2.h5")


def _remove_manifest(d: Path) -> None:
    (d / "broker.json").unlink()


def _old_format(d: Path) -> None:
    data = json.loads((d / "broker.json").read_text())
    del data["manifest"]
    (d / "broker.json").write_text(json.dumps(data))


def _manifest_checksum(d: Path) -> None:
    data = json.loads((d / "broker.json").read_text())
    e = next(e for e in data["manifest"]["files"] if e["name"] == "farfield.h5")
    e["sha256"] = "0" * 64
    (d / "broker.json").write_text(json.dumps(data, sort_keys=True))


def _flip_a_byte(d: Path) -> None:
    p = d / "farfield.h5"
    b = bytearray(p.read_bytes())
    b[-1] ^= 0xFF
    p.write_bytes(bytes(b))


def _edit_state(d: Path) -> None:
    data = json.loads((d / "broker.json").read_text())
    data["displacement"]["z1"]["left"][0] += 1e-3
    (d / "broker.json").write_text(json.dumps(data, sort_keys=True))


CORRUPTIONS = {
    "truncated": (_truncate, "nearfield-z1.h5: ", "truncated"),
    "another step's file": (_swap_in_another_step, "nearfield-z2.h5: holds step 4", "manifest is of step 8"),
    "manifest missing": (_remove_manifest, "broker.json: missing", "no manifest"),
    "manifest of an older format": (_old_format, "broker.json: no manifest", "version"),
    "manifest checksum mismatch": (_manifest_checksum, "farfield.h5: its SHA-256 differs", "manifest"),
    "a byte flipped": (_flip_a_byte, "farfield.h5: its SHA-256 differs", "altered"),
    "broker state edited": (_edit_state, "broker.json: the broker state does not match", "SHA-256"),
}


@pytest.mark.parametrize("case", CORRUPTIONS)
def test_a_damaged_checkpoint_is_refused_in_seconds_and_nothing_changes(run_copy, case):
    damage, names, why = CORRUPTIONS[case]
    out = run_copy / "out"
    damage(out / "checkpoint-8")
    before = tree(out)
    r, wall = run_broker(run_copy / "scene.json", out, "--resume", str(out / "checkpoint-8"))
    assert r.returncode == 2, r.stderr[-3000:]
    assert names in r.stderr and why in r.stderr, r.stderr[-3000:]
    assert wall < REFUSED_WITHIN_S
    assert tree(out) == before     # results.h5 (bytes and mtime), the logs, every checkpoint: untouched


def test_a_checkpoint_of_another_scene_is_refused(run_copy):
    out = run_copy / "out"
    (run_copy / "other.json").write_text(json.dumps(dict(SCENE, run=dict(SCENE["run"], duration=0.55))))
    before = tree(out)
    r, wall = run_broker(run_copy / "other.json", out, "--resume", str(out / "checkpoint-8"))
    assert r.returncode == 2 and "checkpoint of scene" in r.stderr and "broker.json" in r.stderr, r.stderr[-3000:]
    assert wall < REFUSED_WITHIN_S and tree(out) == before


def test_a_resume_into_another_folder_is_refused_before_it_is_made(run_copy):
    """results.h5 is continued, so the checkpoint's own run folder must be --out."""
    elsewhere = run_copy / "elsewhere"
    r, _ = run_broker(run_copy / "scene.json", elsewhere, "--resume", str(run_copy / "out" / "checkpoint-8"))
    assert r.returncode == 2 and "results.h5: missing" in r.stderr, r.stderr[-3000:]
    assert not elsewhere.exists()


def test_resume_latest_takes_the_newest_complete_checkpoint(run_copy):
    out = run_copy / "out"
    scene = scene_of(SCENE)
    assert checkpoints.latest(out, scene).step == 8
    _remove_manifest(out / "checkpoint-8")            # stopped while writing it
    (out / "checkpoint-10").mkdir()                    # started, nothing committed
    shutil.copy2(out / "checkpoint-6" / "farfield.h5", out / "checkpoint-10" / "farfield.h5")
    cp = checkpoints.latest(out, scene, results=out / "results.h5")
    assert cp.step == 6 and cp.folder == out / "checkpoint-6"
    for n in (2, 4, 6):
        _remove_manifest(out / f"checkpoint-{n}")
    with pytest.raises(CheckpointError, match="no complete checkpoint under"):
        checkpoints.latest(out, scene)
    before = tree(out)
    r, wall = run_broker(run_copy / "scene.json", out, "--resume", "latest")
    assert r.returncode == 2 and "--resume latest: no complete checkpoint" in r.stderr, r.stderr[-3000:]
    assert "skipping checkpoint-10" in r.stderr
    assert wall < REFUSED_WITHIN_S and tree(out) == before


def test_keep_checkpoints_leaves_the_newest(tmp_path):
    (tmp_path / "scene.json").write_text(json.dumps(SCENE))
    r, _ = run_broker(tmp_path / "scene.json", tmp_path / "out", "--checkpoint-every", "2")   # default: keep 2
    assert r.returncode == 0, r.stderr[-3000:]
    assert sorted(p.name for p in (tmp_path / "out").glob("checkpoint-*")) == ["checkpoint-6", "checkpoint-8"]
    assert checkpoints.KEEP_DEFAULT == 2


def test_prune_deletes_only_complete_checkpoints_beyond_keep(run_copy):
    out = run_copy / "out"
    _remove_manifest(out / "checkpoint-2")              # incomplete: not counted, not deleted
    removed = checkpoints.prune(out / "checkpoint-6", keep=2)   # just committed; checkpoint-8 is newer
    assert sorted(p.name for p in removed) == ["checkpoint-4"]
    assert sorted(p.name for p in out.glob("checkpoint-*")) == ["checkpoint-2", "checkpoint-6", "checkpoint-8"]
    assert checkpoints.prune(out / "checkpoint-8", keep=None) == []


# --------------------------------------------------------------------------- lazy checkpoint steps


def test_checkpoint_steps_are_decided_lazily(tmp_path):
    from wavecouple.services.broker.run import checkpoint_schedule

    scene = scene_of(tiny_scene("two-way", 1, duration=1e7))   # 2·10⁸ steps
    tracemalloc.start()
    t0 = time.perf_counter()
    s = checkpoint_schedule(scene, tmp_path, every=1, at={3: tmp_path / "here"})
    wall = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert wall < 0.5 and peak < 1_000_000, (wall, peak)
    assert s and 1 in s and 123_456_789 in s and s[5] == tmp_path / "checkpoint-5"
    assert 0 not in s and 200_000_000 not in s           # not the start, not the end of the run
    assert s[3] == tmp_path / "here"                      # an explicit step keeps its folder
    every7 = Schedule(tmp_path, every=7, nsteps=100)
    assert [n for n in range(120) if n in every7] == list(range(7, 100, 7))
    assert not Schedule(tmp_path) and 4 in Schedule(tmp_path, at={4: tmp_path})
    with pytest.raises(KeyError):
        every7[8]
    with pytest.raises(ValueError, match="checkpoint every = 0"):
        Schedule(tmp_path, every=0)


# --------------------------------------------------------------------------- the real far field


def wavecouple(*args: str, timeout: float = 300):
    r = subprocess.run(["wavecouple", *args], capture_output=True, text=True, timeout=timeout)
    return r


QUICK = ["wave1_airy_quick", "--set", "coupling.mode=none", "--no-report"]   # the far field alone: seconds


@pytest.mark.integration
def test_resume_latest_with_the_real_far_field_equals_the_uninterrupted_run(tmp_path):
    full = tmp_path / "full"
    r = wavecouple("run", *QUICK, "--set", "run.duration=1.0", "--out", str(full), "--checkpoint-every", "5")
    assert r.returncode == 0, r.stderr[-3000:]
    assert sorted(p.name for p in full.glob("checkpoint-*")) == ["checkpoint-10", "checkpoint-15"]
    again = tmp_path / "again"
    shutil.copytree(full, again, copy_function=shutil.copy2)
    _remove_manifest(again / "checkpoint-15")          # as though the run stopped while writing it
    before = tree(again)
    (again / "checkpoint-10" / "farfield.h5").rename(again / "farfield.h5.away")
    r = wavecouple("run", *QUICK, "--set", "run.duration=1.0", "--out", str(again), "--resume", "latest")
    assert r.returncode == 2 and "no complete checkpoint" in r.stderr and "farfield.h5: missing" in r.stderr, \
        r.stderr[-3000:]
    (again / "farfield.h5.away").rename(again / "checkpoint-10" / "farfield.h5")
    assert tree(again) == before
    r = wavecouple("run", *QUICK, "--set", "run.duration=1.0", "--out", str(again), "--resume", "latest")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "checkpoint-15" in r.stderr and "resumed from" in r.stderr and "at step 10" in r.stderr
    with h5py.File(full / "results.h5", "r") as a, h5py.File(again / "results.h5", "r") as b:
        assert b.attrs["status"] == "complete" and int(b.attrs["steps"]) == 20
        for k in ("gauges/time", "gauges/eta"):
            assert np.array_equal(a[k][:], b[k][:]), k


# --------------------------------------------------------------------------- stopped by a signal


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def _steps_written(results: Path) -> int:
    try:
        with h5py.File(results, "r", locking=False) as f:   # the writer holds it open
            return int(f.attrs.get("steps", 0))
    except (OSError, KeyError, ValueError):
        return 0


def _stop_after_first_steps(argv: list[str], out: Path, sig: int, env: dict | None = None):
    """Start ``argv``, send ``sig`` once results.h5 holds a few steps; (exit code, its stderr)."""
    err = out.parent / f"{out.name}.stderr"
    with open(err, "w") as fh:
        p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=fh, env=dict(os.environ, **(env or {})),
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # not inherited ignored
        try:
            deadline = time.monotonic() + 120
            while _steps_written(out / "results.h5") < 3:
                assert p.poll() is None and time.monotonic() < deadline, err.read_text()[-3000:]
                time.sleep(0.1)
            p.send_signal(sig)
            rc = p.wait(60)
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
    return rc, err.read_text()


STOPS = {signal.SIGINT: (130, "failed: interrupted (Ctrl-C)"), signal.SIGTERM: (143, "failed: terminated (SIGTERM)")}


def _check_stopped(out: Path, sig: int, rc: int, stderr: str, services: set[str]) -> None:
    code, status = STOPS[sig]
    assert rc == code, stderr[-3000:]
    with h5py.File(out / "results.h5", "r") as f:
        assert f.attrs["status"] == status
        assert int(f.attrs["steps"]) >= 3
        members = json.loads(f.attrs["services"])
    assert set(members) == services
    deadline = time.monotonic() + 10
    while any(_alive(m["pid"]) for m in members.values()) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [s for s, m in members.items() if _alive(m["pid"])], "a service outlived the run"


@pytest.mark.integration
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_wavecouple_run_stopped_by_a_signal(tmp_path, sig):
    out = tmp_path / "out"
    rc, err = _stop_after_first_steps(["wavecouple", "run", *QUICK, "--set", "run.duration=600", "--out", str(out)],
                                      out, sig)
    _check_stopped(out, sig, rc, err, {"farfield"})


@pytest.mark.integration
def test_a_coupled_run_stopped_by_sigterm_stops_every_service(tmp_path):
    (tmp_path / "scene.json").write_text(json.dumps(tiny_scene("two-way", 2, duration=20.0)))
    out = tmp_path / "out"
    rc, err = _stop_after_first_steps(BROKER + [str(tmp_path / "scene.json"), "--out", str(out), "--fake",
                                                "--no-report", "--no-progress"],
                                      out, signal.SIGTERM, env={"WAVECOUPLE_FAKE_SLEEP": "0.02"})
    _check_stopped(out, signal.SIGTERM, rc, err, {"farfield", "nearfield/z1", "nearfield/z2"})


def test_a_service_file_on_another_host_is_checked_by_its_service(tmp_path):
    """A file the broker cannot see enters the manifest as its service reported it (size, SHA-256, not
    local); verify() passes it on with its checksum, and the service's restore() refuses it when it is
    missing on its host or altered, naming the file; a file the broker sees must match the report."""
    from wavecouple.services.protocol import RunFailed

    ff_disk, folder = tmp_path / "farfield-host" / "checkpoint-5", tmp_path / "run" / "checkpoint-5"
    done = checkpoints.save_service_file(ff_disk, "farfield.h5", "farfield", lambda g: g.create_dataset("x", data=[1.0]),
                                         step=5, version="v")
    assert done["size"] == (ff_disk / "farfield.h5").stat().st_size
    assert done["sha256"] == hashlib.sha256((ff_disk / "farfield.h5").read_bytes()).hexdigest()
    reported = dict(done, path=str(folder / "farfield.h5"))   # the path the broker gave, on the far field's disk
    folder.mkdir(parents=True)
    man = checkpoints.manifest(folder, {"farfield": reported}, step=5, t=0.25, scene_hash="h", version="v",
                               state_json="{}", hosts={"farfield": "ff-host"})
    assert man["files"] == [dict(service="farfield", name="farfield.h5", size=done["size"], sha256=done["sha256"],
                                 local=False, host="ff-host")]
    load = lambda g: g["x"][()].tolist()  # noqa: E731
    assert checkpoints.restore(ff_disk / "farfield.h5", "farfield", load, "the far field",
                               sha256=done["sha256"]) == ([1.0], 5)
    with pytest.raises(RunFailed, match="is not on this host"):
        checkpoints.restore(folder / "farfield.h5", "farfield", load, "the far field", sha256=done["sha256"])
    with h5py.File(ff_disk / "farfield.h5", "a") as f:
        f["farfield/x"][0] = 2.0
    with pytest.raises(RunFailed, match="SHA-256 changed"):
        checkpoints.restore(ff_disk / "farfield.h5", "farfield", load, "the far field", sha256=done["sha256"])
    shutil.copy(ff_disk / "farfield.h5", folder / "farfield.h5")   # now the broker sees a file, not the reported one
    with pytest.raises(CheckpointError, match="not the one it reports"):
        checkpoints.manifest(folder, {"farfield": reported}, step=5, t=0.25, scene_hash="h", version="v",
                             state_json="{}")
