"""Smoothing filters of wavecouple.services.farfield.filters: amplitude responses."""

import numpy as np

from wavecouple.services.farfield.filters import highorder_smooth, savgol_smooth


def _response(f, ppw, n=120):
    x = np.arange(n)
    q = np.cos(2 * np.pi * x / ppw + 0.3)
    return float(np.dot(f(q), q) / np.dot(q, q))


def test_highorder_filter_response_periodic():
    """1 − sin^12(k dx/2) for window 13: removes the 2-point mode, keeps 8 ppw to 1e-5."""
    f = lambda q: highorder_smooth(q, 13, periodic=True)
    for ppw in (2, 3, 4, 5, 8, 10):
        exact = 1.0 - np.sin(np.pi / ppw) ** 12
        assert abs(_response(f, ppw) - exact) < 1e-12
    assert _response(f, 2) < 1e-12 and _response(f, 8) > 1 - 2e-5


def test_highorder_filter_walls_leave_ends_and_smooth_interior():
    x = np.arange(60)
    q = np.cos(2 * np.pi * x / 12) + 0.01 * (-1.0) ** x
    out = highorder_smooth(q, 13, periodic=False)
    assert np.array_equal(out[:6], q[:6]) and np.array_equal(out[-6:], q[-6:])
    assert np.max(np.abs(out[6:-6] - np.cos(2 * np.pi * x[6:-6] / 12))) < 1e-4


def test_savgol_does_not_remove_two_point_mode():
    """Savitzky–Golay (13, 6) only damps the 2-point mode (response −0.20)."""
    r = _response(lambda q: savgol_smooth(q, 13, 6, periodic=True), 2)
    assert -0.21 < r < -0.19
