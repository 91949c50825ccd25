"""Checkpoint folders on disk: crash-safe writes, the manifest, its verification, the schedule, pruning
(docs/architecture.md#checkpoints-and-resume).

A checkpoint is a folder ``checkpoint-<step>`` holding every service's file (``farfield.h5``,
``nearfield-<zone>.h5``) and the broker's ``broker.json``.  Every file is written by
:func:`atomic_file` (a temporary name beside it, fsynced, renamed into place).  ``broker.json`` is
written last, once every service has answered CheckpointDone: besides the broker's state it holds the
manifest (step, simulated time, scene hash, package version, each service file's name, size and
SHA-256, and the SHA-256 of the broker state itself), so it is the commit marker: a folder without
it is not a checkpoint.  :func:`verify` checks a folder against the manifest and the scene before a
resume touches anything.

The services import :func:`atomic_file` from here: this module imports nothing of the broker or the
solvers at module level.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import re
import shutil
import uuid
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

_LOG = logging.getLogger("wavecouple.broker")

BROKER_FILE = "broker.json"          # the broker's state and the manifest: written last, the commit marker
MANIFEST_FORMAT = 1
FOLDER = re.compile(r"checkpoint-(\d+)")
KEEP_DEFAULT = 2                     # complete checkpoints kept by `wavecouple run` (--keep-checkpoints)


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed from; ``str()`` names the file, what is wrong and the fix."""


# --------------------------------------------------------------------------- writing


def _fsync(path: Path, flags: int = os.O_RDONLY) -> None:
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_file(path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write (the caller opens and closes it); on a clean exit it is
    fsynced and renamed to ``path``, then the folder is fsynced, so ``path`` is either absent/the old
    file or the whole new one.  On an exception the temporary file is removed and ``path`` untouched."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp")
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        with suppress(OSError):
            tmp.unlink()
        raise
    with suppress(OSError):  # not every filesystem syncs a directory; the rename is done either way
        _fsync(path.parent, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))


def write_text(path, text: str) -> Path:
    """``path`` with ``text`` (UTF-8), through :func:`atomic_file`."""
    path = Path(path)
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def save_service_file(folder, name: str, group: str, save, **attrs) -> dict:
    """A service's checkpoint: ``save(h5 group)`` into ``folder/name`` (through :func:`atomic_file`, with the
    root attributes ``attrs``: step, zone, version).  Returns the CheckpointDone fields: path, size, sha256."""
    import h5py

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fname = folder / name
    with atomic_file(fname) as tmp, h5py.File(tmp, "w") as f:  # never a half-written file
        save(f.create_group(group))
        f.attrs.update(attrs)
    return dict(path=str(fname), size=fname.stat().st_size, sha256=sha256_of(fname))


def restore(path, group: str, load, what: str, *, zone: str | None = None, sha256: str | None = None):
    """(state, next step) from a service's checkpoint file: ``load(h5 group)`` of its ``group``; ``zone``: the
    zone the file must hold; ``sha256``: the checksum it had when written (the manifest's), checked first.
    Raises RunFailed naming the file and what to do."""
    import socket

    import h5py

    from wavecouple.services.protocol import RunFailed

    if sha256 is not None:
        if not Path(path).is_file():
            raise RunFailed(f"cannot resume {what}: {path} is not on this host ({socket.gethostname()}); a service "
                            "resumes from the file it wrote itself: start it where it ran, with that folder kept")
        if sha256_of(path) != sha256:
            raise RunFailed(f"cannot resume {what}: {path} differs from the file written at the checkpoint (its "
                            "SHA-256 changed: altered or replaced); resume from another checkpoint")
    try:
        with h5py.File(path, "r") as f:
            if zone is not None and f.attrs.get("zone") != zone:
                raise RunFailed(f"{path} holds zone {f.attrs.get('zone')!r}, not {zone!r}: resume from a checkpoint "
                                "of this scene")
            return load(f[group]), int(f.attrs["step"])
    except (OSError, KeyError) as e:
        raise RunFailed(f"cannot resume {what} from {path}: {type(e).__name__}: {e}; "
                        "resume from another checkpoint") from None


def sha256_of(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def manifest(folder, files: dict[str, dict], *, step: int, t: float, scene_hash: str, version: str,
             state_json: str, hosts: dict[str, str] | None = None) -> dict:
    """The manifest of the checkpoint in ``folder``: ``files`` service → what it reported of the file it
    wrote (CheckpointDone: path inside ``folder``, size, sha256), ``state_json`` the broker state stored
    beside the manifest.  A file this host sees is checked against the report (``local``: verified again
    before a resume); one it does not (a service on another host, ``hosts`` service → host name) is
    entered as reported, and its service checks it before restoring.  Raises CheckpointError when a
    file is outside ``folder`` or differs here from its report."""
    folder = Path(folder)
    entries = []
    for service, d in sorted(files.items()):
        p = Path(d["path"])
        if p.parent.resolve() != folder.resolve():
            raise CheckpointError(f"checkpoint {folder}: {service} wrote {p}, outside the checkpoint folder; "
                                  "its service must write into the folder of the Checkpoint command")
        e = dict(service=service, name=p.name, size=int(d["size"]), sha256=str(d["sha256"]), local=p.is_file())
        if e["local"] and (p.stat().st_size != e["size"] or sha256_of(p) != e["sha256"]):
            raise CheckpointError(f"checkpoint {folder}: {service}'s file {p} here is not the one it reports "
                                  f"writing ({e['size']} bytes, SHA-256 {e['sha256'][:12]}…): two services "
                                  "write one folder, or the file was replaced")
        if not e["local"]:
            e["host"] = (hosts or {}).get(service, "")
        entries.append(e)
    return dict(format=MANIFEST_FORMAT, step=int(step), t=float(t), scene_hash=scene_hash, version=version,
                files=entries, state_sha256=sha256_text(state_json))


def uncommit(folder) -> None:
    """Remove ``folder``'s manifest before a new checkpoint is written into it: until the new manifest,
    a mix of old and new files must not pass for a checkpoint."""
    with suppress(FileNotFoundError):
        (Path(folder) / BROKER_FILE).unlink()


# --------------------------------------------------------------------------- the schedule


class Schedule:
    """The steps after which a run is checkpointed, decided on demand (``step in schedule``, then
    ``schedule[step]`` → its folder) instead of listed, so that a run of 10⁸ steps checkpointed every
    step holds nothing per step: every ``every``-th step before the last (``nsteps``), into
    ``out_dir/checkpoint-<step>``, and the explicit ``at`` steps (step → folder).  ``keep``: after each
    new checkpoint, the complete checkpoints beyond the newest ``keep`` are deleted (None: keep all)."""

    def __init__(self, out_dir, *, every: int | None = None, at: dict | None = None, nsteps: int | None = None,
                 keep: int | None = None):
        if every is not None and int(every) < 1:
            raise ValueError(f"checkpoint every = {every}: give a number of coupling steps >= 1")
        if keep is not None and int(keep) < 1:
            raise ValueError(f"keep checkpoints = {keep}: give a count >= 1, or None to keep all")
        self.out_dir = Path(out_dir)
        self.every = int(every) if every else None
        self.at = {int(n): Path(p) for n, p in (at or {}).items()}
        self.nsteps = nsteps
        self.keep = None if keep is None else int(keep)

    def __contains__(self, step) -> bool:
        n = int(step)
        if n in self.at:
            return True
        return (self.every is not None and n > 0 and n % self.every == 0
                and (self.nsteps is None or n < self.nsteps))

    def __getitem__(self, step) -> Path:
        n = int(step)
        if n not in self:
            raise KeyError(n)
        return self.at.get(n, self.out_dir / f"checkpoint-{n}")

    def __bool__(self) -> bool:
        return self.every is not None or bool(self.at)

    def __repr__(self) -> str:
        return f"Schedule(every={self.every}, at={sorted(self.at)}, nsteps={self.nsteps}, keep={self.keep})"


# --------------------------------------------------------------------------- reading and checking


@dataclass
class Resume:
    """A verified checkpoint: ``state`` the broker's BrokerState, ``files`` service → its file, ``sha256``
    service → that file's checksum when written (a service on another host checks its own file)."""
    folder: Path
    step: int
    t: float
    state: object
    files: dict[str, str]
    version: str
    sha256: dict[str, str] = field(default_factory=dict)


def _h5_attrs(path: Path) -> dict | None:
    """The root attributes of an HDF5 file (step, zone, version), or None when it cannot be opened."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return {k: f.attrs[k] for k in ("step", "zone", "version") if k in f.attrs}
    except (OSError, ValueError):
        return None


def _read_broker_file(folder: Path) -> tuple[dict, dict]:
    """(broker state fields, manifest) of ``folder``'s broker.json.  Raises CheckpointError."""
    bj = folder / BROKER_FILE
    if not bj.exists():
        raise CheckpointError(f"{bj}: missing, so {folder.name} has no manifest and is not a complete checkpoint "
                              "(the run stopped while writing it); resume from an earlier checkpoint, "
                              "or use --resume latest")
    try:
        data = json.loads(bj.read_text(encoding="utf-8"))
    except (OSError, UnicodeError, ValueError) as e:
        raise CheckpointError(f"{bj}: unreadable ({type(e).__name__}: {e}); resume from another checkpoint, "
                              "or use --resume latest") from None
    man = data.pop("manifest", None) if isinstance(data, dict) else None
    if not isinstance(man, dict):
        raise CheckpointError(f"{bj}: no manifest in it (written by a version before checkpoints carried one, "
                              "or not by wavecouple); resume from a checkpoint written by this version")
    missing = [k for k in ("step", "t", "scene_hash", "version", "files", "state_sha256") if k not in man]
    if missing or not isinstance(man["files"], list):
        raise CheckpointError(f"{bj}: its manifest lacks {', '.join(missing) or 'a list of files'}; "
                              "resume from another checkpoint")
    return data, man


def manifest_step(folder) -> int | None:
    """The step of ``folder``'s manifest, None if it has none (a quick look: no checksums)."""
    try:
        return int(_read_broker_file(Path(folder))[1]["step"])
    except (CheckpointError, TypeError, ValueError):
        return None


def verify(folder, scene, *, results=None) -> Resume:
    """Check the checkpoint in ``folder`` for a resume of ``scene``, reading only: the manifest present,
    every file it lists present with its size, SHA-256 and own step attribute, the broker state's
    SHA-256 and step, the scene hash equal to this scene's, every service of the scene covered, and
    (``results``: the run's results.h5) the results holding the checkpoint's steps.  Returns the
    :class:`Resume`; raises CheckpointError naming the file, what is wrong and the fix."""
    from wavecouple.schemas.messages import scene_hash
    from wavecouple.services import __version__
    from wavecouple.services.broker.lockstep import needed_services
    from wavecouple.services.broker.state import BrokerState

    folder = Path(folder)
    if not folder.is_dir():
        raise CheckpointError(f"checkpoint {folder}: no such folder; give a checkpoint-<step> folder of the "
                              "interrupted run's --out, or --resume latest")
    data, man = _read_broker_file(folder)
    bj = folder / BROKER_FILE
    try:
        step, t = int(man["step"]), float(man["t"])
    except (TypeError, ValueError):
        raise CheckpointError(f"{bj}: manifest step = {man['step']!r}, t = {man['t']!r} are not numbers; "
                              "resume from another checkpoint") from None
    sh = scene_hash(scene.model_dump(mode="json"))
    if man["scene_hash"] != sh:
        raise CheckpointError(f"{bj}: it is a checkpoint of scene {man['scene_hash']}, this scene is {sh} "
                              "(resume with the scene and --set options of the interrupted run)")
    if sha256_text(json.dumps(data, sort_keys=True)) != man["state_sha256"]:
        raise CheckpointError(f"{bj}: the broker state does not match its manifest's SHA-256 (the file was "
                              "edited or damaged); resume from another checkpoint")
    if data.get("step") != step:
        raise CheckpointError(f"{bj}: the broker state is of step {data.get('step')}, its manifest of step {step}; "
                              "resume from another checkpoint")
    try:
        state = BrokerState(**data)
    except TypeError as e:
        raise CheckpointError(f"{bj}: not a broker state of this version ({e})") from None
    if state.scene_hash != sh:
        raise CheckpointError(f"{bj}: it is a checkpoint of scene {state.scene_hash}, this scene is {sh} "
                              "(resume with the scene and --set options of the interrupted run)")
    listed = {}
    for e in man["files"]:
        name = str(e.get("name", "")) if isinstance(e, dict) else ""
        if not name or Path(name).name != name or name in (".", "..", BROKER_FILE):
            raise CheckpointError(f"{bj}: manifest entry {e!r} is not a file of the folder; "
                                  "resume from another checkpoint")
        listed[str(e.get("service"))] = e
    absent = [s for s in needed_services(scene) if s not in listed]
    if absent:
        raise CheckpointError(f"{bj}: its manifest lists no file for {', '.join(absent)}, which this scene needs; "
                              "resume from a checkpoint of this scene")
    files, sums = {}, {}
    for service, e in listed.items():
        p = folder / e["name"]
        sums[service] = e.get("sha256")
        if e.get("local") is False:  # kept by its service on its own host: that service checks it (restore)
            files[service] = str(p)
            continue
        if not p.is_file():
            raise CheckpointError(f"{p}: missing ({service}'s state, {e.get('size')} bytes in the manifest); "
                                  "resume from another checkpoint")
        attrs = _h5_attrs(p)
        if attrs is not None and "step" in attrs and int(attrs["step"]) != step:
            raise CheckpointError(f"{p}: holds step {int(attrs['step'])}, the manifest is of step {step} "
                                  "(a file of another checkpoint was copied in); resume from another checkpoint")
        size = p.stat().st_size
        if size != e.get("size"):
            raise CheckpointError(f"{p}: {size} bytes, the manifest says {e.get('size')} (truncated or replaced); "
                                  "resume from another checkpoint")
        if sha256_of(p) != e.get("sha256"):
            raise CheckpointError(f"{p}: its SHA-256 differs from the manifest's (the file was altered or "
                                  "replaced); resume from another checkpoint")
        if attrs is None or "step" not in attrs:
            raise CheckpointError(f"{p}: not a checkpoint file (no step attribute); resume from another checkpoint")
        zone = service.partition("/")[2]
        if zone and attrs.get("zone") != zone:
            raise CheckpointError(f"{p}: holds zone {attrs.get('zone')!r}, the manifest says {zone!r}; "
                                  "resume from another checkpoint")
        files[service] = str(p)
    if results is not None:
        _check_results(Path(results), step)
    if man["version"] != __version__:
        _LOG.warning(f"{bj}: written by wavecouple {man['version']}, this is {__version__}: a resume is bit for bit "
                     "the uninterrupted run only with the same version")
    return Resume(folder=folder, step=step, t=t, state=state, files=files, version=str(man["version"]), sha256=sums)


def _check_results(path: Path, step: int) -> None:
    """The interrupted run's results.h5 holds at least ``step`` steps (read only)."""
    import h5py

    if not path.exists():
        raise CheckpointError(f"{path}: missing; a resume continues the interrupted run's results: give the "
                              "--out the checkpoint was written in")
    try:
        with h5py.File(path, "r") as f:
            have = int(f.attrs.get("steps", 0))
    except (OSError, ValueError) as e:
        raise CheckpointError(f"{path}: cannot be opened ({e}); is another run writing it?") from None
    if have < step:
        raise CheckpointError(f"{path}: holds {have} steps, the checkpoint is of step {step}: these are not "
                              "the checkpointed run's results; give the --out the checkpoint was written in")


def _candidates(out_dir: Path) -> list[tuple[int, Path]]:
    """The ``checkpoint-<step>`` folders under ``out_dir``, newest (by step in the name) first."""
    if not out_dir.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in out_dir.iterdir() if p.is_dir() and (m := FOLDER.fullmatch(p.name))]
    return sorted(found, key=lambda c: c[0], reverse=True)


def latest(out_dir, scene, *, results=None) -> Resume:
    """The newest complete checkpoint under ``out_dir`` that passes :func:`verify`, skipping (with a
    warning) newer ones that do not.  Raises CheckpointError when there is none."""
    out_dir = Path(out_dir)
    skipped = []
    for _, p in _candidates(out_dir):
        try:
            return verify(p, scene, results=results)
        except CheckpointError as e:
            _LOG.warning(f"--resume latest: skipping {p.name}: {e}")
            skipped.append(str(e))
    why = (f"{len(skipped)} checkpoint folder(s), none complete and intact (newest: {skipped[0]})" if skipped
           else "no checkpoint-<step> folder")
    raise CheckpointError(f"--resume latest: no complete checkpoint under {out_dir} ({why}); run without --resume "
                          "to start again, or give --out the folder of the interrupted run")


def prune(new, keep: int | None) -> list[Path]:
    """Delete the complete checkpoints beside ``new`` (just committed) beyond the newest ``keep``,
    ``new`` always kept; folders without a manifest are left alone.  Returns the folders removed."""
    if keep is None:
        return []
    new = Path(new)
    others = [(s, p) for _, p in _candidates(new.parent)
              if p.resolve() != new.resolve() and (s := manifest_step(p)) is not None]
    removed = []
    for _, p in sorted(others, key=lambda c: c[0], reverse=True)[max(keep - 1, 0):]:
        try:
            uncommit(p)  # first: a folder half deleted is then no checkpoint
            shutil.rmtree(p)
        except OSError as e:
            _LOG.warning(f"could not remove the old checkpoint {p} ({e}); remove it by hand")
            continue
        removed.append(p)
    if removed:
        _LOG.info(f"removed {len(removed)} old checkpoint(s) ({', '.join(p.name for p in removed)}), "
                  f"keeping the newest {keep}")
    return removed


def keep_option(text: str) -> int | None:
    """``--keep-checkpoints``: a count >= 1, or ``all`` (None)."""
    import argparse

    if str(text).strip().lower() == "all":
        return None
    try:
        k = int(text)
    except ValueError:
        k = 0
    if k < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: give a number of checkpoints to keep >= 1, or 'all'")
    return k
