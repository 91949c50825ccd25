"""Every message of the coupling protocol (docs/architecture.md, "The message flow") and its control messages, as pydantic 2 models.

Every message carries ``kind`` (its name on the wire), ``schema_version``, ``run_id``, ``step``
(the coupling step it belongs to; -1 before the first step), ``t`` (simulated time, s) and
``sender`` (``broker``, ``farfield`` or ``nearfield/<zone>``).

Life cycle (keys in :mod:`wavecouple.schemas.keys`)::

    broker   Announce  (repeated while waiting)                 -> anyone listening
    service  Register  (repeated until Configure or Error)       -> broker
    broker   Configure (scene + per-service info) | Error        -> service
    service  Ready     (build info: grid / layers / particles)   -> broker
    per step n:  Step -> FarfieldState ; Drive -> NearfieldState (all zones) ; Feedback (two-way)
    broker   Checkpoint(path) -> service -> CheckpointDone(path)
    broker   Shutdown(reason); anyone: Error(message)

Arrays are numpy arrays (1-D unless said otherwise) and travel through the msgpack extension
of :mod:`wavecouple.schemas.codec`.  Validation refuses wrong dtypes, wrong shapes, and non-finite values
except where a field allows them.  Cross-message shapes (a FarfieldState's velocities against
the Step's sample points, a NearfieldState against the Drive's x_req) are checked by
:func:`check_farfield_state` and :func:`check_nearfield_state`.
"""
from __future__ import annotations

import hashlib
import json
import math
from typing import Annotated, Any, ClassVar, Literal, Optional, Union

import numpy as np
from pydantic import (BaseModel, ConfigDict, Field, PlainSerializer, PlainValidator, ValidationError,
                      WithJsonSchema, model_validator)

from wavecouple.schemas.codec import ContractError

SCHEMA_VERSION = 4  # 2: series packed as one (2|4, n) array; 3: NearfieldState carries particle snapshots;
# 4: CheckpointDone carries its file's size and SHA-256, Configure the SHA-256 to restore, Shutdown a retry;
# a service's messages carry its instance_key
SIDES = ("left", "right")
Role = Literal["broker", "farfield", "nearfield"]

# --------------------------------------------------------------------------- array field types


def _array_validator(kind: str, ndim: int, finite: bool):
    allowed = {"float": ("float64", "float32"), "int": ("int64", "int32"), "bool": ("bool",)}[kind]
    allowed_dt = frozenset(np.dtype(a) for a in allowed)  # dtype.name builds a string each call: slow
    target = {"float": np.float64, "int": np.int64, "bool": np.bool_}[kind]
    target_dt = np.dtype(target)  # compared by identity first (``a.dtype != np.float64`` costs more)
    check_finite = finite and kind == "float"

    def validate(v: Any) -> np.ndarray:
        if isinstance(v, np.ndarray):
            if v.dtype is not target_dt and v.dtype not in allowed_dt and v.dtype.name not in allowed:
                raise ValueError(f"array dtype {v.dtype} where {kind} ({'/'.join(allowed)}) is required")
            a = v
        elif isinstance(v, (list, tuple)):
            flat = np.asarray(v, dtype=object).ravel() if len(v) else []
            for e in flat:
                ok = (isinstance(e, bool) if kind == "bool" else
                      isinstance(e, int) and not isinstance(e, bool) if kind == "int" else
                      isinstance(e, (int, float)) and not isinstance(e, bool))
                if not ok:
                    raise ValueError(f"list element {e!r} is not a {kind}")
            try:
                a = np.asarray(v, dtype=target)
            except ValueError as e:
                raise ValueError(f"ragged or malformed list: {e}") from None
            if len(v) == 0:
                a = a.reshape((0,) * ndim) if ndim > 1 else a
        else:
            raise ValueError(f"expected an array of {kind}, got {type(v).__name__}")
        if a.ndim != ndim:
            raise ValueError(f"expected a {ndim}-D array, got shape {list(a.shape)}")
        if a.dtype is not target_dt and a.dtype != target_dt:
            a = a.astype(target)
        # Σ a² is finite when every value is (NaN and ±inf survive squaring and a sum of non-negative
        # terms; one BLAS call, ~1 µs against ~3 µs for isfinite().all() on a small array); a
        # non-finite result is then checked element by element (it may be an overflow)
        if check_finite and a.size:
            r = a.ravel()
            if not math.isfinite(r.dot(r)) and not np.isfinite(r).all():
                bad = int(np.flatnonzero(~np.isfinite(r))[0])
                raise ValueError(f"non-finite value {r[bad]} at flat index {bad} (must be finite)")
        return a

    return validate


def _array_type(kind: str = "float", ndim: int = 1, finite: bool = True, desc: str = ""):
    item = {"float": {"type": "number"}, "int": {"type": "integer"}, "bool": {"type": "boolean"}}[kind]
    for _ in range(ndim):
        item = {"type": "array", "items": item}
    item["description"] = ((desc + "; ") if desc else "") + (
        f"numpy {kind} array, {ndim}-D, msgpack ext type 1 on the wire"
        + ("" if finite or kind != "float" else "; NaN allowed"))
    return Annotated[
        np.ndarray,
        PlainValidator(_array_validator(kind, ndim, finite)),
        PlainSerializer(lambda a: a.tolist(), when_used="json"),
        WithJsonSchema(item),
    ]


FArray = _array_type("float")
FArray2 = _array_type("float", ndim=2)
FArrayNaN = _array_type("float", finite=False, desc="NaN where no value exists")
IArray = _array_type("int")
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]  # lists: msgpack has no tuples

# --------------------------------------------------------------------------- base


class _row:
    """Row ``i`` of a model's packed array ``field``, read by the series' own name (a read-only view)."""

    def __init__(self, field: str, i: int):
        self.field, self.i = field, i

    def __get__(self, obj, owner=None):
        return self if obj is None else getattr(obj, self.field)[self.i]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", arbitrary_types_allowed=True, allow_inf_nan=False, ignored_types=(_row,))


class Message(_Model):
    kind: str
    schema_version: int = Field(default=SCHEMA_VERSION, description="wire schema version; only SCHEMA_VERSION is accepted")
    run_id: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$")
    step: int = Field(ge=-1, description="coupling step n this message belongs to; -1 before the first step")
    t: float = Field(description="simulated time, s")
    sender: str = Field(pattern=r"^(broker|farfield|nearfield/[A-Za-z][A-Za-z0-9_-]{0,31})$",
                        description="broker | farfield | nearfield/<zone>")
    instance_key: Optional[str] = Field(
        default=None, pattern=r"^[0-9a-f]{32}$",
        description="service → broker: the secret its Register carried; the broker refuses a message of a registered "
                    "sender without it (no role may subscribe to its own outgoing keys, so no one else has it)")

    @model_validator(mode="after")
    def _version(self):
        if self.schema_version != SCHEMA_VERSION:
            raise ValueError(f"unknown schema_version {self.schema_version} (this build speaks {SCHEMA_VERSION})")
        return self


def sender_name(role: str, zone: str | None) -> str:
    return f"nearfield/{zone}" if role == "nearfield" else role


# --------------------------------------------------------------------------- control


class Announce(Message):
    """Broker → anyone: 'run <run_id> is forming'; repeated while the broker waits for registrations.
    A service started without a run id adopts the first one it hears."""

    kind: Literal["announce"] = "announce"
    version: str
    scene_hash: str
    needs: list[str] = Field(description="senders the run still waits for, e.g. ['farfield', 'nearfield/z1']")


class Register(Message):
    """Service → broker: who I am; repeated until a Configure (or an Error) comes back."""

    kind: Literal["register"] = "register"
    role: Literal["farfield", "nearfield"]
    zone: Optional[str] = None
    version: str = Field(description="package version of the service")
    capabilities: list[str] = Field(default_factory=list, description="e.g. 'checkpoint', 'velocity-at-points'")
    pid: int = Field(ge=0)
    host: str
    instance: str = Field(min_length=1, description="random id of this process, tells two processes of one role apart")
    instance_key: str = Field(pattern=r"^[0-9a-f]{32}$", description="a random secret of this process, in every "
                              "message it sends after this one")
    scene_hash: Optional[str] = Field(default=None, description="if set, the scene this service insists on")

    @model_validator(mode="after")
    def _zone(self):
        if (self.role == "nearfield") != (self.zone is not None):
            raise ValueError("zone: a nearfield registers with its zone name, a farfield with none")
        if self.sender != sender_name(self.role, self.zone):
            raise ValueError(f"sender {self.sender!r} does not match role/zone {sender_name(self.role, self.zone)!r}")
        return self


class ZoneInfo(_Model):
    name: str
    x: Annotated[list[float], Field(min_length=2, max_length=2)]
    dp: float


class Configure(Message):
    """Broker → one service: the scene (as JSON-able dict) and what this service is to be."""

    kind: Literal["configure"] = "configure"
    instance: str = Field(description="the Register.instance this answers")
    scene: dict[str, Any]
    scene_hash: str
    mode: Literal["none", "one-way", "two-way"]
    zone: Optional[str] = None
    zones: list[ZoneInfo] = Field(default_factory=list, description="zones the far field must serve")
    gauges: list[float] = Field(default_factory=list, description="far-field gauge positions, m")
    checkpoint: Optional[str] = Field(default=None, description="resume: restore from this checkpoint file (written by the service on a Checkpoint command) before Ready")
    checkpoint_sha256: Optional[str] = Field(default=None, pattern=r"^[0-9a-f]{64}$",
                                             description="the SHA-256 that file had when written (CheckpointDone): the service refuses another")


class FarfieldReady(Message):
    kind: Literal["farfield_ready"] = "farfield_ready"
    nx: int = Field(ge=2)
    dx: float = Field(gt=0)
    levels: int = Field(ge=1)
    x_req: dict[str, FArray] = Field(description="per zone: the far-field grid points inside the zone, m")
    gauges: FArray = Field(description="gauge positions actually sampled, m")
    build_s: float = Field(ge=0)
    path: str = Field(default="", max_length=16, description="the far field's path: linear or nonlinear")
    path_reason: str = Field(default="", max_length=400, description="what decided the path (one line)")


class BodyInfo(_Model):
    shape: str
    mass: float
    dof: list[str]


class NearfieldReady(Message):
    kind: Literal["nearfield_ready"] = "nearfield_ready"
    zone: str
    particles: int = Field(ge=0)
    dp: float = Field(gt=0)
    layer_z_left: FArray = Field(description="z of the left boundary layer's sample points, m")
    layer_z_right: FArray = Field(description="z of the right boundary layer's sample points, m")
    layer_x_rest_left: float = Field(description="x of the left layer's fluid-side face at rest, m")
    layer_x_rest_right: float = Field(description="x of the right layer's fluid-side face at rest, m")
    bodies: list[BodyInfo] = Field(default_factory=list)
    build_s: float = Field(ge=0)


class Checkpoint(Message):
    """Broker → every service: save your state to ``path`` (a directory; the service picks its file name)."""

    kind: Literal["checkpoint"] = "checkpoint"
    path: str
    tag: str = ""


class CheckpointDone(Message):
    """Service → broker: the state is saved; the file's size and SHA-256 go into the checkpoint's manifest,
    so that a file on a host the broker cannot see is still checked before it is restored."""

    kind: Literal["checkpoint_done"] = "checkpoint_done"
    path: str = Field(description="the file written")
    tag: str = ""
    size: int = Field(ge=0, description="the file's size, bytes")
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$", description="the file's SHA-256")


class Shutdown(Message):
    kind: Literal["shutdown"] = "shutdown"
    reason: str
    ok: bool = True
    retry: Optional[str] = Field(default=None, min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$",
                                 description="the run id of the next try (serve broker --restarts): a service that "
                                             "gets this Shutdown joins that run instead of exiting")


class Error(Message):
    """Anyone → anyone: something failed or was refused.  ``target`` names the addressee when the broker refuses a service."""

    kind: Literal["error"] = "error"
    message: str
    target: Optional[str] = None
    fatal: bool = True


# --------------------------------------------------------------------------- lockstep


def _same_length(ref: str, *others: str):
    """An after-validator: every field of ``others`` as long as ``ref``, else the error names both."""

    def check(self):
        n = len(getattr(self, ref))
        for f in others:
            if len(getattr(self, f)) != n:
                raise ValueError(f"{f} has {len(getattr(self, f))} values but {ref} has {n}")
        return self

    return model_validator(mode="after")(check)


def _rows(names: tuple[str, ...], field: str):
    """A before-validator that stacks the named 1-D arrays into one (len(names), n) array ``field``, and an
    after-validator that checks its row count:
    one array on the wire instead of several (each costs ~9 µs to encode and decode), built by keyword
    as before (``Velocities(u_start=…, w_start=…, u=…, w=…)``)."""

    def gather(cls, data):
        if isinstance(data, dict) and field not in data and any(k in data for k in names):
            missing = [k for k in names if k not in data]
            if missing:
                raise ValueError(f"{', '.join(missing)} missing (give all of {', '.join(names)}, or {field})")
            rows = [np.asarray(data[k]) for k in names]
            if len({r.shape for r in rows}) != 1 or rows[0].ndim != 1:
                shapes = ", ".join(f"{k} {list(r.shape)}" for k, r in zip(names, rows))
                raise ValueError(f"{', '.join(names)} must be 1-D arrays of one length (got {shapes})")
            out = np.empty((len(rows), rows[0].shape[0]), np.result_type(*rows))  # (np.stack costs 5x more)
            for i, r in enumerate(rows):
                out[i] = r
            rest = {k: v for k, v in data.items() if k not in names}
            return {**rest, field: out}
        return data

    def check(self):
        a = getattr(self, field)
        if a.shape[0] != len(names):
            raise ValueError(f"{field} has {a.shape[0]} rows, needs {len(names)}: {', '.join(names)}")
        return self

    return model_validator(mode="before")(classmethod(gather)), model_validator(mode="after")(check)


class Points(_Model):
    """Sample points (x, z), m, as one (2, n) array on the wire."""

    ROWS: ClassVar[tuple[str, ...]] = ("x", "z")
    xz: FArray2 = Field(description="rows x, z of the sample points, m")
    _gather, _nrows = _rows(ROWS, "xz")
    x, z = _row("xz", 0), _row("xz", 1)


SampleSet = Literal["left", "right", "relax_left", "relax_right"]


class Step(Message):
    """Broker → far field: advance from t_n = ``t`` by ``dt``; sample u, w at these layer points."""

    kind: Literal["step"] = "step"
    dt: float = Field(gt=0)
    points: dict[str, dict[SampleSet, Points]] = Field(
        default_factory=dict, description="per zone: the layers' current sample points (x, z) per side, and the "
                                          "nodes of the SPH velocity-relaxation grids (relax_left, relax_right), m")


class Velocities(_Model):
    """u, w at a sample set before and after the far field's step, as one (4, n) array on the wire."""

    ROWS: ClassVar[tuple[str, ...]] = ("u_start", "w_start", "u", "w")
    uw: FArray2 = Field(description="rows u_start (u at the points at t_n, before the step), w_start, u (at t_{n+1}, "
                                    "after the step), w; m/s")
    _gather, _nrows = _rows(ROWS, "uw")
    u_start, w_start, u, w = (_row("uw", i) for i in range(4))


class Surface(_Model):
    eta: FArray = Field(description="surface elevation at x_req, m")
    phi: FArray = Field(description="surface velocity potential Φ̃ at x_req, m²/s")
    _len = _same_length("eta", "phi")


class SurfaceSnapshot(_Model):
    """The far field's whole surface at time ``t`` (run.snapshot_every)."""

    t: float = Field(ge=0, description="simulated time, s")
    x: FArray = Field(description="grid points, m")
    eta: FArray = Field(description="surface elevation at x, m")
    _len = _same_length("x", "eta")


class FarfieldState(Message):
    """Far field → broker, after its step n (``t`` = t_{n+1})."""

    kind: Literal["farfield_state"] = "farfield_state"
    velocities: dict[str, dict[SampleSet, Velocities]] = Field(default_factory=dict)
    surface: dict[str, Surface] = Field(default_factory=dict, description="per zone: η, Φ̃ at x_req at t_{n+1}")
    gauges: FArray = Field(description="η at the gauges at t_{n+1}, m")
    compute_s: float = Field(ge=0)
    snapshots: list[SurfaceSnapshot] = Field(default_factory=list, description="whole-surface snapshots taken in "
                                                                                 "this step (run.snapshot_every)")


class RelaxTarget(_Model):
    """The far-field velocity on a uniform (z, x) grid over one SPH velocity-relaxation zone."""

    ROWS: ClassVar[tuple[str, ...]] = ("u_start", "w_start", "u_end", "w_end")
    x: FArray = Field(description="grid columns, uniform, increasing, m")
    z: FArray = Field(description="grid levels, uniform, increasing, m")
    uw: FArray2 = Field(description="rows u_start (u at the nodes at t_n), w_start, u_end (at t_{n+1}), w_end; "
                                    "each z-major, len(z)·len(x) values; m/s")
    _gather, _nrows = _rows(ROWS, "uw")
    u_start, w_start, u_end, w_end = (_row("uw", i) for i in range(4))

    @model_validator(mode="after")
    def _len(self):
        n = len(self.x) * len(self.z)
        if self.uw.shape[1] != n:
            raise ValueError(f"uw has {self.uw.shape[1]} values per row for a {len(self.z)} x {len(self.x)} grid")
        return self


class Drive(Message):
    """Broker → near field: advance from ``t`` = t_n to ``t_end`` moving the layers between these displacements."""

    kind: Literal["drive"] = "drive"
    zone: str
    t_end: float
    left_start: FArray = Field(description="left layer displacement from rest at t_n, per point, m")
    left_end: FArray
    right_start: FArray
    right_end: FArray
    x_req: FArray = Field(description="points where η, u, w of the SPH surface are wanted, m")
    relax: dict[Literal["left", "right"], RelaxTarget] = Field(
        default_factory=dict, description="targets of the SPH velocity-relaxation zones at each end (none: off)")

    @model_validator(mode="after")
    def _len(self):
        if len(self.left_start) != len(self.left_end):
            raise ValueError(f"left_end has {len(self.left_end)} values but left_start has {len(self.left_start)}")
        if len(self.right_start) != len(self.right_end):
            raise ValueError(f"right_end has {len(self.right_end)} values but right_start has {len(self.right_start)}")
        if not self.t_end > self.t:
            raise ValueError(f"t_end = {self.t_end} must be after t = {self.t}")
        return self


class BodyState(_Model):
    position: Vec3 = Field(description="x, z, rotation (m, m, rad)")
    velocity: Vec3 = Field(description="u, w, ω (m/s, m/s, rad/s)")
    force: Vec3 = Field(description="Fx, Fz, My (N/m, N/m, N)")


class Diagnostics(_Model):
    particles: int = Field(ge=0)
    substeps: int = Field(ge=0, description="SPH sub-steps so far")
    compute_s: float = Field(ge=0, description="seconds spent stepping so far")
    dt_last: float = Field(ge=0)
    fluid_volume: float = Field(ge=0, description="m² per unit width: the SPH fluid between the zone's layer stacks")
    lost_particles: int = Field(ge=0)


def snapshot_due(t: float, t_end: float, every: float) -> bool:
    """Whether a multiple of ``every`` (s) falls in (t, t_end]: the step ending at t_end takes a snapshot."""
    if every <= 0:
        return False
    eps = 1e-9 * max(1.0, t_end / every)  # a multiple that rounding puts a hair past t_end still counts
    return math.floor(t_end / every + eps) > math.floor(t / every + eps)


class Snapshot(_Model):
    """Every particle of a zone at time ``t`` (lost ones left out), in particle-id order."""

    ROWS: ClassVar[tuple[str, ...]] = ("x", "z", "u", "w", "p", "rho")
    KINDS: ClassVar[tuple[str, ...]] = ("fluid", "boundary", "layer", "body")
    t: float = Field(ge=0, description="simulated time of the snapshot, s")
    fields: FArray2 = Field(description="rows x, z (m), u, w (m/s), p (Pa), rho (kg/m³)")
    kind: IArray = Field(description="particle kind: index into KINDS (0 fluid, 1 boundary, 2 layer, 3 body)")
    pid: IArray = Field(description="particle id, fixed for the run")
    _gather, _nrows = _rows(ROWS, "fields")
    x, z, u, w, p, rho = (_row("fields", i) for i in range(6))

    @model_validator(mode="after")
    def _len(self):
        n = self.fields.shape[1]
        for f in ("kind", "pid"):
            if len(getattr(self, f)) != n:
                raise ValueError(f"{f} has {len(getattr(self, f))} values but fields has {n} columns")
        if n and not (0 <= self.kind.min() and self.kind.max() < len(self.KINDS)):
            raise ValueError(f"kind holds values outside 0..{len(self.KINDS) - 1}")
        return self


class NearfieldState(Message):
    """Near field → broker, after advancing to ``t`` = t_{n+1}."""

    kind: Literal["nearfield_state"] = "nearfield_state"
    zone: str
    eta_sph: FArrayNaN = Field(description="SPH surface elevation at x_req, m (NaN: no surface found, or under a floating body)")
    u_s: FArrayNaN = Field(description="SPH surface u at x_req, m/s")
    w_s: FArrayNaN = Field(description="SPH surface w at x_req, m/s")
    bodies: list[BodyState] = Field(default_factory=list)
    diagnostics: Diagnostics
    step_s: float = Field(ge=0, description="wall seconds of this advance")
    snapshots: list[Snapshot] = Field(default_factory=list, description="particle snapshots taken in this step "
                                                                           "(run.snapshot_every)")
    _len = _same_length("eta_sph", "u_s", "w_s")


class Overwrite(_Model):
    x_lo: float
    x_hi: float
    x: FArray
    eta: FArray
    phi: FArray
    _len = _same_length("x", "eta", "phi")

    @model_validator(mode="after")
    def _span(self):
        if not self.x_hi > self.x_lo:
            raise ValueError(f"x_hi = {self.x_hi} must exceed x_lo = {self.x_lo}")
        return self


class Feedback(Message):
    """Broker → far field (two-way): overwrite η, Φ̃ inside each zone at t_{n+1} before step n+1."""

    kind: Literal["feedback"] = "feedback"
    zones: dict[str, Overwrite]


# --------------------------------------------------------------------------- registry / decoding

MESSAGES: dict[str, type[Message]] = {
    c.model_fields["kind"].default: c
    for c in (Announce, Register, Configure, FarfieldReady, NearfieldReady, Checkpoint, CheckpointDone,
              Shutdown, Error, Step, FarfieldState, Drive, NearfieldState, Feedback)
}
AnyMessage = Union[tuple(MESSAGES.values())]  # type: ignore[valid-type]


def _loc(loc) -> str:
    return ".".join(str(p) for p in loc if not (isinstance(p, str) and p.startswith("function-")))


def decode_dict(d: Any, expect: type | tuple[type, ...] | None = None) -> Message:
    """Validate a decoded msgpack map into its message class; raises :class:`ContractError`."""
    if not isinstance(d, dict):
        raise ContractError("", f"a message must be a map, got {type(d).__name__}")
    ver = d.get("schema_version")
    if ver != SCHEMA_VERSION:
        raise ContractError("schema_version", f"unknown schema version {ver!r} (this build speaks {SCHEMA_VERSION})",
                            d.get("kind") if isinstance(d.get("kind"), str) else None)
    kind = d.get("kind")
    cls = MESSAGES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ContractError("kind", f"unknown message kind {kind!r} (known: {', '.join(MESSAGES)})")
    if expect is not None and not issubclass(cls, expect):
        names = [c.__name__ for c in (expect if isinstance(expect, tuple) else (expect,))]
        raise ContractError("kind", f"got {cls.__name__}, expected {' or '.join(names)}", kind)
    try:
        return cls.model_validate(d, strict=True)  # strict on the wire: no "3" for 3
    except ValidationError as e:
        err = e.errors()[0]
        more = f" (+{e.error_count() - 1} more)" if e.error_count() > 1 else ""
        raise ContractError(_loc(err["loc"]), err["msg"].removeprefix("Value error, ") + more, kind) from None


def check_farfield_state(step: Step, state: FarfieldState, x_req: dict[str, np.ndarray]) -> None:
    """Shapes of a FarfieldState against the Step it answers and the zones' x_req."""
    for zone, sides in step.points.items():
        got = state.velocities.get(zone)
        if got is None:
            raise ContractError(f"velocities.{zone}", "missing: the Step asked for this zone", state.kind)
        for side, pts in sides.items():
            v = got.get(side)
            if v is None:
                raise ContractError(f"velocities.{zone}.{side}", "missing", state.kind)
            if v.uw.shape[1] != len(pts.x):
                raise ContractError(f"velocities.{zone}.{side}.uw",
                                    f"{v.uw.shape[1]} values per row for {len(pts.x)} sample points", state.kind)
    for zone, xs in x_req.items():
        s = state.surface.get(zone)
        if s is None:
            raise ContractError(f"surface.{zone}", "missing", state.kind)
        if len(s.eta) != len(xs):
            raise ContractError(f"surface.{zone}.eta", f"{len(s.eta)} values for {len(xs)} points x_req", state.kind)


def check_nearfield_state(drive: Drive, state: NearfieldState, n_bodies: int | None = None) -> None:
    if state.zone != drive.zone:
        raise ContractError("zone", f"{state.zone!r} answers a Drive for {drive.zone!r}", state.kind)
    if len(state.eta_sph) != len(drive.x_req):
        raise ContractError("eta_sph", f"{len(state.eta_sph)} values for {len(drive.x_req)} points x_req", state.kind)
    if n_bodies is not None and len(state.bodies) != n_bodies:
        raise ContractError("bodies", f"{len(state.bodies)} bodies, the zone has {n_bodies}", state.kind)


def scene_hash(scene_dict: dict) -> str:
    """sha256 (first 16 hex digits) of the scene's canonical JSON."""
    blob = json.dumps(scene_dict, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]
