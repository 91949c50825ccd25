"""The far field's time-step limit (the Courant rule the scene validator applies).

The fastest mode a grid of spacing dx resolves is the deep-water wave of wavenumber π/dx, with
ω_max = √(g π / dx); classical RK4 is stable on the imaginary axis for |ω Δt| ≤ 2√2 ≈ 2.83.  The
limit of the discrete operator, measured for orders 2, 4 and 6, is 1.13–1.27× the ``safety = 1``
value (bench/farfield_stability.py, BENCHMARKS.md "Stability and dt"), so the default 0.5 keeps a
margin above 2.  Pure Python: the scene validator imports it without the solver's numerics.
"""
from __future__ import annotations

import math

__all__ = ["RK4_IMAG_LIMIT", "COURANT_SAFETY", "courant_dt_limit"]

RK4_IMAG_LIMIT = 2.0 * math.sqrt(2.0)  # |λ Δt| ≤ 2√2 on the imaginary axis
COURANT_SAFETY = 0.5


def courant_dt_limit(dx: float, g: float = 9.81, safety: float = COURANT_SAFETY) -> float:
    """Largest far-field dt (s) for grid spacing ``dx`` (m): ``safety`` · 2√2 · √(dx / (π g))."""
    return safety * RK4_IMAG_LIMIT * math.sqrt(dx / (math.pi * g))
