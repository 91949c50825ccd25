"""Piston transfer function (Dean & Dalrymple 1991 eq. 6.22) and paddle drive."""
import math

import numpy as np

from wavecouple.services.nearfield.wavemaker import piston_displacement, piston_height_to_stroke, piston_stroke
from wavecouple.services.waves.linear import wavenumber


def test_transfer_function_limits_and_value():
    # deep water H/S -> 2; shallow water H/S -> kd
    assert abs(piston_height_to_stroke(10.0, 1.0) - 2.0) < 1e-6
    assert abs(piston_height_to_stroke(0.01, 1.0) - 0.01) < 1e-5
    # kd = 1: 2 (cosh 2 - 1) / (sinh 2 + 2) = 5.5244 / 5.6269 = 0.9818
    assert abs(piston_height_to_stroke(1.0, 1.0) - 2 * (math.cosh(2) - 1) / (math.sinh(2) + 2)) < 1e-12
    assert abs(piston_height_to_stroke(1.0, 1.0) - 0.9818) < 1e-4


def test_dispersion_and_stroke():
    k = wavenumber(1.5, 1.0)
    assert abs((2 * math.pi / 1.5) ** 2 - 9.81 * k * math.tanh(k)) < 1e-9
    s = piston_stroke(0.02, 1.5, 1.0)
    assert abs(s * piston_height_to_stroke(k, 1.0) - 0.02) < 1e-12
    t = np.linspace(0, 10, 1001)
    x = piston_displacement(t, 0.02, 1.5, 1.0, ramp_periods=2)
    assert x[0] == 0 and abs(np.abs(x[t > 3.5]).max() - s / 2) < 1e-3 * s
