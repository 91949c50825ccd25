"""Relaxation zones: wave generation and absorption by blending toward a target.

After every Runge–Kutta stage the far field replaces, inside a zone,

    q ← (1 − w(x)) · q + w(x) · q_target,        q ∈ {η, Φ̃},

with the target the incident wave (generation, times the start-up ramp) or
still water (absorption).  The weight is Engsig-Karup's exponential
relaxation function (Engsig-Karup 2006, PhD thesis DTU §4.2; Jacobsen,
Fuhrman & Fredsøe 2012, Int. J. Numer. Meth. Fluids 70, eq. 8):

    w = (exp(χ^3.5) − 1)/(exp(1) − 1),   χ = 1 − s,   s = distance from the
    outer end of the zone / zone length ∈ [0, 1],

(Jacobsen's α = 1 − w is the weight of the computed solution) so w = 1 (pure
target) at the end of the zone facing the flume's end wall and w → 0 with
zero slope (χ^3.5) at its inner edge.  ``shape="poly"`` gives the paper's
polynomial w = χ^3.5 (eq. 5 of the method paper).
"""

from __future__ import annotations

import numpy as np

__all__ = ["RelaxationZone", "relaxation_weight", "ramp_factor", "ramp_square_integral"]


def relaxation_weight(s: np.ndarray, shape: str = "exp") -> np.ndarray:
    """Weight w(s) ∈ [0, 1] of the target, s ∈ [0, 1] from the zone's outer end."""
    chi = 1.0 - np.clip(np.asarray(s, float), 0.0, 1.0)
    if shape == "exp":
        return np.expm1(chi ** 3.5) / np.expm1(1.0)
    if shape == "poly":
        return chi ** 3.5
    raise ValueError(f"unknown relaxation shape {shape!r}")


def ramp_factor(t: float, ramp: float) -> float:
    """Start-up ramp (dimensionless): ½(1 − cos(π t/ramp)) for 0 ≤ t < ramp, 1 after;
    ``ramp`` in s (0: no ramp)."""
    if ramp <= 0.0 or t >= ramp:
        return 1.0
    if t <= 0.0:
        return 0.0
    return 0.5 * (1.0 - np.cos(np.pi * t / ramp))


def ramp_square_integral(t: float, ramp: float) -> float:
    """∫₀ᵗ r(s)² ds (s) of :func:`ramp_factor` r: the weight of the Bernoulli
    constant's drift of the target surface potential during the ramp."""
    if t <= 0.0:
        return 0.0
    if ramp <= 0.0:
        return float(t)
    if t >= ramp:
        return 0.375 * ramp + (t - ramp)
    a = np.pi * t / ramp
    return float(0.25 * (1.5 * t - 2.0 * ramp / np.pi * np.sin(a) + ramp / (4.0 * np.pi) * np.sin(2.0 * a)))


class RelaxationZone:
    """One relaxation zone on the grid ``x`` (m) over ``[x0, x1]`` (m).

    The outer end is the zone end nearer to a flume end (x = 0 or x = length);
    ``kind`` is ``"generation"`` or ``"absorption"``.
    """

    def __init__(self, x: np.ndarray, x0: float, x1: float, length: float, kind: str,
                 shape: str = "exp"):
        if not x1 > x0:
            raise ValueError(f"relaxation zone needs x0 < x1, got [{x0}, {x1}]")
        self.x0, self.x1, self.kind, self.shape = float(x0), float(x1), kind, shape
        tol = 1e-9 * max(1.0, length)
        self.idx = np.flatnonzero((x >= x0 - tol) & (x <= x1 + tol))
        self.x = x[self.idx]
        zl = x1 - x0
        if x0 <= length - x1:     # outer end on the left
            s = (self.x - x0) / zl
        else:
            s = (x1 - self.x) / zl
        self.w = relaxation_weight(s, shape)

    def apply(self, q: np.ndarray, target: np.ndarray | float) -> None:
        """Blend ``q`` (in place, at the zone's grid points) toward ``target``."""
        w = self.w
        q[self.idx] = (1.0 - w) * q[self.idx] + w * target
