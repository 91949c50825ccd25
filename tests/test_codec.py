"""msgpack codec: round trips (hypothesis) and refusal of anything outside the contract."""
from __future__ import annotations

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

from wavecouple.schemas.codec import NDARRAY_EXT, ContractError, packb, unpackb

DTYPES = [np.float32, np.float64, np.int32, np.int64, np.bool_]

arrays = st.sampled_from(DTYPES).flatmap(
    lambda dt: hnp.arrays(dtype=dt, shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=6)))
byte_orders = st.sampled_from(["<", ">", "="])


def _same(a, b):
    assert isinstance(b, np.ndarray)
    assert b.dtype == a.dtype.newbyteorder("=") and b.shape == a.shape
    np.testing.assert_array_equal(a, b)  # NaN == NaN for array_equal on floats (equal_nan default for assert)


@settings(max_examples=150, deadline=None)
@given(arrays, byte_orders)
def test_array_round_trip(a, order):
    a = a.astype(a.dtype.newbyteorder(order)) if a.dtype.kind != "b" else a
    b = unpackb(packb(a))
    _same(a, b)
    assert b.flags.writeable and b.dtype.isnative


@settings(max_examples=60, deadline=None)
@given(st.recursive(
    st.none() | st.booleans() | st.integers(-2**63, 2**63 - 1) | st.floats(allow_nan=False) | st.text(max_size=8) | arrays,
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=5), kids, max_size=4),
    max_leaves=12))
def test_nested_round_trip(obj):
    back = unpackb(packb(obj))

    def cmp(x, y):
        if isinstance(x, np.ndarray):
            _same(x, y)
        elif isinstance(x, dict):
            assert set(x) == set(y)
            for k in x:
                cmp(x[k], y[k])
        elif isinstance(x, list):
            assert len(x) == len(y)
            for p, q in zip(x, y):
                cmp(p, q)
        else:
            assert x == y and type(x) is type(y)

    cmp(obj, back)


def test_wire_format_is_explicit():
    a = np.arange(3, dtype=">f8")
    ext = msgpack.unpackb(packb(a), raw=False)
    assert ext.code == NDARRAY_EXT
    dt, shape, data = msgpack.unpackb(ext.data, raw=False)
    assert dt == "<f8" and shape == [3] and data == np.arange(3, dtype="<f8").tobytes()


@pytest.mark.parametrize("a", [np.zeros(2, np.complex128), np.zeros(2, np.float16), np.zeros(2, np.uint8),
                               np.array(["a"]), np.array([object()], dtype=object)])
def test_refuses_disallowed_dtypes_on_encode(a):
    with pytest.raises(ContractError, match="not allowed"):
        packb(a)


def _ext(parts):
    return msgpack.packb(msgpack.ExtType(NDARRAY_EXT, msgpack.packb(parts, use_bin_type=True)), use_bin_type=True)


@pytest.mark.parametrize("parts, match", [
    (["<c16", [1], b"\0" * 16], "dtype"),
    (["O", [1], b"\0" * 8], "dtype"),
    (["<f8", [2], b"\0" * 8], "needs 16 bytes"),
    (["<f8", [-1], b""], "shape"),
    (["<f8", "3", b"\0" * 24], "shape"),
    (["<f8", [3]], r"\[dtype, shape, bytes\]"),
    (["<f8", [1], "text"], "bytes"),
])
def test_refuses_malformed_arrays(parts, match):
    with pytest.raises(ContractError, match=match):
        unpackb(_ext(parts))


def test_refuses_unknown_ext_and_garbage():
    with pytest.raises(ContractError, match="unknown msgpack extension"):
        unpackb(msgpack.packb(msgpack.ExtType(42, b"x")))
    with pytest.raises(ContractError, match="not a valid msgpack"):
        unpackb(b"\xc1")  # never-used byte
    with pytest.raises(ContractError):
        unpackb(msgpack.packb({1: 2}))  # non-string map keys


def test_no_pickle_anywhere():
    import wavecouple.schemas.codec as c
    import inspect
    assert "pickle" not in inspect.getsource(c).replace("No pickle", "").replace("no pickle", "")
