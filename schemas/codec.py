"""msgpack codec for the wire contract: plain msgpack plus one extension type for numpy arrays.

No pickle anywhere.  An array travels as msgpack ext type :data:`NDARRAY_EXT` whose payload is
itself a msgpack array ``[dtype, shape, data]``:

* ``dtype``: an explicit numpy dtype string with its byte order, one of ``<f4 <f8 <i4 <i8 |b1``
  (``>`` big-endian forms are accepted on decode and converted to native order);
* ``shape``: a list of non-negative ints;
* ``data``: the raw bytes, C order, exactly ``prod(shape) * itemsize`` long.

Anything else (object, complex, float16, unsigned, strings in an array, a truncated buffer, an
unknown ext type) is refused with :class:`ContractError`, which names what was wrong.

:func:`encode_message` / :func:`decode_message` turn the pydantic message models of
:mod:`wavecouple.schemas.messages` into bytes and back; decoding checks the schema version before anything
else and turns every pydantic error into a :class:`ContractError` naming the field.
"""
from __future__ import annotations

from typing import Any

import msgpack
import numpy as np
from pydantic import BaseModel

NDARRAY_EXT = 1

# dtype name -> canonical little-endian wire string
_ALLOWED = {
    "float32": "<f4",
    "float64": "<f8",
    "int32": "<i4",
    "int64": "<i8",
    "bool": "|b1",
}
_WIRE_OK = {"<f4", "<f8", "<i4", "<i8", "|b1", ">f4", ">f8", ">i4", ">i8"}
MAX_NDIM = 8


class ContractError(ValueError):
    """A message that breaks the wire contract.  ``field`` names the offending field (dotted path)."""

    def __init__(self, field: str, problem: str, kind: str | None = None):
        self.field = field
        self.problem = problem
        self.kind = kind
        where = f"{kind}.{field}" if kind and field else (kind or field or "message")
        super().__init__(f"{where}: {problem}")


# --------------------------------------------------------------------------- arrays


_ALLOWED_DT = {np.dtype(k): v for k, v in _ALLOWED.items()}  # native dtypes: no dtype.name string per call
_WIRE_DT = {w: np.dtype(w) for w in _WIRE_OK}                     # wire string -> dtype (built once, not per array)
_NATIVE_DT = {w: d.newbyteorder("=") for w, d in _WIRE_DT.items()}  # == the wire dtype on a little-endian host
_PACK_ARRAY_HEADER = msgpack.Packer(use_bin_type=True)


def _pack_array(a: np.ndarray) -> msgpack.ExtType:
    wire = _ALLOWED_DT.get(a.dtype) or _ALLOWED.get(a.dtype.name)  # the name only for other byte orders
    if wire is None:
        raise ContractError("", f"array dtype {a.dtype} is not allowed on the wire (allowed: {', '.join(_ALLOWED)})")
    if a.ndim > MAX_NDIM:
        raise ContractError("", f"array with {a.ndim} dimensions (at most {MAX_NDIM})")
    le = np.asarray(a, dtype=_WIRE_DT[wire])  # (ascontiguousarray would turn 0-d into 1-d)
    payload = _PACK_ARRAY_HEADER.pack([wire, list(le.shape), le.tobytes(order="C")])
    return msgpack.ExtType(NDARRAY_EXT, payload)


def _unpack_array(data: bytes, _unpackb=msgpack.unpackb, _wire=_WIRE_DT, _native=_NATIVE_DT) -> np.ndarray:
    try:
        parts = _unpackb(data, raw=False, use_list=True)
    except Exception as e:  # noqa: BLE001 - msgpack raises several types
        raise ContractError("", f"array extension payload is not msgpack: {e}") from None
    if type(parts) is not list or len(parts) != 3:
        raise ContractError("", "array extension payload must be [dtype, shape, bytes]")
    dt, shape, buf = parts
    dtype = _wire.get(dt) if type(dt) is str else None
    if dtype is None:
        raise ContractError("", f"array dtype {dt!r} is not allowed (allowed: {sorted(_WIRE_OK)})")
    n = 1
    if type(shape) is list and len(shape) <= MAX_NDIM:
        for s in shape:
            if type(s) is not int or s < 0:  # (type: a bool is not a dimension)
                n = -1
                break
            n *= s
    else:
        n = -1
    if n < 0:
        raise ContractError("", f"array shape {shape!r} must be a list of at most {MAX_NDIM} non-negative ints")
    if type(buf) is not bytes and not isinstance(buf, (bytes, bytearray)):
        raise ContractError("", "array data must be bytes")
    if n * dtype.itemsize != len(buf):
        raise ContractError("", f"array of shape {shape} and dtype {dt} needs {n * dtype.itemsize} bytes, got {len(buf)}")
    # writable and native byte order; a bytearray copy + frombuffer costs less than frombuffer + astype
    native = _native[dt]
    arr = np.frombuffer(bytearray(buf), dtype=dtype) if native == dtype else np.frombuffer(buf, dtype=dtype).astype(native)
    return arr if len(shape) == 1 else arr.reshape(shape)


def _default(obj: Any):
    if isinstance(obj, np.ndarray):
        return _pack_array(obj)
    if isinstance(obj, BaseModel):
        # a message model: its fields, in declaration order (what model_dump gives, without its
        # copy of every nested model; extra fields are forbidden, so __dict__ holds just the fields)
        return obj.__dict__
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, (tuple, set, frozenset)):
        return list(obj)
    raise ContractError("", f"cannot encode a {type(obj).__name__} (only msgpack types and numpy arrays)")


def _ext_hook(code: int, data: bytes):
    if code == NDARRAY_EXT:
        return _unpack_array(data)
    raise ContractError("", f"unknown msgpack extension type {code}")


def packb(obj: Any) -> bytes:
    """Encode plain data (dicts, lists, str, numbers, bytes, numpy arrays) to msgpack bytes."""
    return msgpack.packb(obj, default=_default, use_bin_type=True, strict_types=False)


def unpackb(data: bytes) -> Any:
    """Decode msgpack bytes made by :func:`packb`; refuses unknown extensions and malformed arrays."""
    try:
        return msgpack.unpackb(data, ext_hook=_ext_hook, raw=False, strict_map_key=True, use_list=True)
    except ContractError:
        raise
    except Exception as e:  # noqa: BLE001
        raise ContractError("", f"not a valid msgpack message: {type(e).__name__}: {e}") from None


# --------------------------------------------------------------------------- messages


def encode_message(msg) -> bytes:
    """A :class:`wavecouple.schemas.messages.Message` → bytes (its fields, arrays as ext type)."""
    return packb(msg)


def decode_message(data: bytes, expect: type | tuple[type, ...] | None = None):
    """bytes → the message model named by its ``kind`` field, fully validated.

    ``expect`` optionally restricts which message classes are acceptable.  Raises
    :class:`ContractError` on anything that breaks the contract.
    """
    from wavecouple.schemas.messages import decode_dict  # late import: messages imports this module

    return decode_dict(unpackb(data), expect=expect)
