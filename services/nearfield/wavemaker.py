"""First-order piston wavemaker (Biesel 1951; Dean & Dalrymple 1991, sec. 6.3)."""
from __future__ import annotations

import math

import numpy as np

from ..waves.linear import wavenumber

__all__ = ["piston_height_to_stroke", "piston_stroke", "piston_displacement"]


def piston_height_to_stroke(k, depth):
    """Piston transfer function H/S = 2 (cosh 2kd - 1) / (sinh 2kd + 2kd)
    (Dean & Dalrymple 1991, eq. 6.22), S the full stroke."""
    kd2 = 2 * k * depth
    return 2 * (math.cosh(kd2) - 1) / (math.sinh(kd2) + kd2)


def piston_stroke(height, period, depth, g=9.81):
    """Full stroke S (m) that generates a regular wave of height H."""
    k = wavenumber(period, depth, g)
    return height / piston_height_to_stroke(k, depth)


def piston_displacement(t, height, period, depth, ramp_periods=2.0, g=9.81):
    """Paddle displacement X(t) = (S/2) r(t) sin(omega t), with a half-cosine
    start-up ramp r over ``ramp_periods`` periods (applied to the whole
    rigid paddle: all left layers)."""
    t = np.asarray(t, dtype=float)
    s = piston_stroke(height, period, depth, g)
    w = 2 * math.pi / period
    tr = ramp_periods * period
    r = np.where(t < tr, 0.5 * (1 - np.cos(np.pi * np.clip(t, 0, None) / tr)), 1.0) if tr > 0 else 1.0
    return 0.5 * s * r * np.sin(w * t)
