"""Stokes waves of 2nd, 3rd and 5th order on finite depth, and the paper's deep-water forms.

* ``stokes2`` — R. G. Dean & R. A. Dalrymple (1991), *Water Wave Mechanics for
  Engineers and Scientists*, §11.3 (eqs. 11.72–11.77, finite depth):

      η = (H/2) cos θ + (k H²/16) cosh(kd) (2 + cosh 2kd) / sinh³(kd) cos 2θ
      Φ = (g H / 2σ) cosh k(z+d)/cosh kd sin θ + (3/32) H² σ cosh 2k(z+d)/sinh⁴(kd) sin 2θ

  with the linear dispersion relation σ² = g k tanh kd (no amplitude dispersion at
  2nd order).  Crest − trough = H exactly; mean of η = 0.

* ``stokes3`` and ``stokes5`` — J. D. Fenton (1985), *A fifth-order Stokes theory
  for steady waves*, J. Waterway Port Coastal Ocean Eng. 111(2), 216–234 (with the
  corrections of Fenton 1990), expansion parameter ε = kH/2:

      kη  = Σ_i ε^i Σ_j B_ij cos(jθ),
      Φ   = U x + C0 (g/k³)^½ Σ_i ε^i Σ_j A_ij cosh(jk(z+d)) sin(jθ),
      σ/k = (C0 + ε² C2 + ε⁴ C4) (g/k)^½       (Stokes' first definition, U = Eulerian current),

  truncated at i ≤ 3 for ``stokes3`` (so including the amplitude-dispersion term
  C2) and i ≤ 5 for ``stokes5``.  Because the odd-order corrections of the first
  harmonic are balanced by the third/fifth harmonics, crest − trough = H exactly
  at every order.  The 3rd-order coefficients are coded here from Fenton (1985);
  the 5th-order ones are taken from ``raschii.wave_stokes.stokes_coefficients``
  (the same paper), which the tests cross-check against ours up to 3rd order.

* :func:`paper_eq7_eta`, :func:`paper_eq11_eta` — the forms printed in the
  coupling paper (its eqs. 7–11), for the reports only.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from .base import FourierWave
from .linear import solve_dispersion

__all__ = ["Stokes2", "Stokes3", "Stokes5", "fenton1985_coefficients",
           "paper_eq7_eta", "paper_eq8_height", "paper_eq8_amplitude", "paper_eq11_eta"]


#: kd beyond which the coefficients are evaluated at kd = 20 (tanh 20 = 1 − 8e-18)
KD_DEEP = 20.0


class Stokes2(FourierWave):
    """Second-order Stokes wave on finite depth (Dean & Dalrymple 1991, §11.3).

    ``height`` H (m) is the crest-to-trough height (exact at this order); k from the
    linear dispersion relation with Doppler shift by ``current``.
    """

    name = "stokes2"

    def __init__(self, *, height, period, depth, g=9.81, current=0.0, direction=+1):
        super().__init__(height=height, period=period, depth=depth, g=g, current=current, direction=direction)
        k = self.k = solve_dispersion(self.omega, self.depth, self.g, self._u_rel)
        sigma = self.sigma = self.omega - k * self._u_rel
        kd, H = min(k * self.depth, KD_DEEP), self.height
        e2 = k * H * H / 16.0 * math.cosh(kd) * (2.0 + math.cosh(2 * kd)) / math.sinh(kd) ** 3
        p2 = 3.0 / 32.0 * H * H * sigma * math.cosh(2 * kd) / math.sinh(kd) ** 4
        self._E = [0.5 * H, e2]
        self._P = [0.5 * self.g * H / sigma, p2]
        self._finish()


def fenton1985_coefficients(kd: float, order: int) -> dict:
    """Coefficients A_ij, B_ij, C0, C2 (and C4 for order 5) of Fenton (1985), dimensionless.

    Orders 1–3 are coded here from the paper (S = sech 2kd); order 5 takes the
    full set from ``raschii.wave_stokes.stokes_coefficients`` (same source).
    kd is capped at :data:`KD_DEEP` = 20 (deep water to ~1e-17, avoids overflow).
    """
    kd = min(kd, KD_DEEP)
    if order >= 4:
        from raschii.wave_stokes import stokes_coefficients
        return dict(stokes_coefficients(kd, 5 if order >= 5 else 4))
    S = 1.0 / math.cosh(2.0 * kd)
    sh, th = math.sinh(kd), math.tanh(kd)
    c = {"A11": 1.0 / sh, "C0": math.sqrt(th), "C2": 0.0, "C4": 0.0}
    if order >= 2:
        c["A22"] = 3.0 * S ** 2 / (2.0 * (1.0 - S) ** 2)
        c["B22"] = (1.0 / th) * (1.0 + 2.0 * S) / (2.0 * (1.0 - S))
    if order >= 3:
        c["A31"] = (-4.0 - 20.0 * S + 10.0 * S ** 2 - 13.0 * S ** 3) / (8.0 * sh * (1.0 - S) ** 3)
        c["A33"] = (-2.0 * S ** 2 + 11.0 * S ** 3) / (8.0 * sh * (1.0 - S) ** 3)
        c["B31"] = -3.0 * (1.0 + 3.0 * S + 3.0 * S ** 2 + 2.0 * S ** 3) / (8.0 * (1.0 - S) ** 3)
        c["C2"] = math.sqrt(th) * (2.0 + 7.0 * S ** 2) / (4.0 * (1.0 - S) ** 2)
    return c


# (i, j) pairs of the Fenton (1985) series: eta uses B_ij (with B11 = 1, B33 = -B31,
# B51 = -(B53 + B55)); the potential uses A_ij.
_A_TERMS = [(1, 1), (2, 2), (3, 1), (3, 3), (4, 2), (4, 4), (5, 1), (5, 3), (5, 5)]


def _fenton_eta_terms(c: dict, order: int):
    terms = [(1, 1, 1.0)]
    if order >= 2:
        terms.append((2, 2, c["B22"]))
    if order >= 3:
        terms += [(3, 1, c["B31"]), (3, 3, -c["B31"])]
    if order >= 4:
        terms += [(4, 2, c["B42"]), (4, 4, c["B44"])]
    if order >= 5:
        terms += [(5, 1, -(c["B53"] + c["B55"])), (5, 3, c["B53"]), (5, 5, c["B55"])]
    return terms


class _FentonStokes(FourierWave):
    """Fenton (1985) Stokes wave truncated at ``order`` (3 or 5)."""

    order = 5

    def __init__(self, *, height, period, depth, g=9.81, current=0.0, direction=+1):
        super().__init__(height=height, period=period, depth=depth, g=g, current=current, direction=direction)
        d, H, g_, U, om = self.depth, self.height, self.g, self._u_rel, self.omega

        def residual(k):
            c = fenton1985_coefficients(k * d, self.order)
            eps = 0.5 * k * H
            sig = k * (c["C0"] + eps ** 2 * c["C2"] + eps ** 4 * c.get("C4", 0.0)) * math.sqrt(g_ / k)
            return sig + k * U - om

        k_lin = solve_dispersion(om, d, g_, U)
        lo, hi = 0.98 * k_lin, 1.0001 * k_lin
        while residual(lo) > 0 and lo > 0.2 * k_lin:
            lo *= 0.9
        if residual(lo) * residual(hi) > 0:
            raise ValueError(f"{self.name}: no solution of the Stokes dispersion relation "
                             f"(H={H}, T={self.period}, d={d}); theory out of range")
        k = self.k = float(brentq(residual, lo, hi, xtol=1e-15 * k_lin, rtol=1e-15, maxiter=200))
        c = self.coefficients = fenton1985_coefficients(k * d, self.order)
        eps = self.epsilon = 0.5 * k * H
        self.sigma = om - k * U
        n = self.order if self.order >= 3 else 2
        E = np.zeros(n)
        for i, j, b in _fenton_eta_terms(c, self.order):
            E[j - 1] += eps ** i * b / k
        P = np.zeros(n)
        scale = c["C0"] * math.sqrt(g_ / k ** 3)
        for i, j in _A_TERMS:
            if i <= self.order and j <= n:
                P[j - 1] += scale * eps ** i * c.get(f"A{i}{j}", 0.0) * math.cosh(j * min(k * d, KD_DEEP))
        self._E, self._P = E, P
        #: first-harmonic amplitude of η (m)
        self.a1 = float(E[0])
        self._finish()


class Stokes3(_FentonStokes):
    """Third-order Stokes wave, Fenton (1985) truncated at ε³ (finite depth).

    Includes the amplitude-dispersion correction σ = k (g/k)^½ (C0 + ε² C2).
    ``height`` is crest-to-trough H (m), exact at this order (ε = kH/2); the
    first-harmonic amplitude is ``a1`` = (ε + ε³ B31)/k.
    """

    name = "stokes3"
    order = 3


class Stokes5(_FentonStokes):
    """Fifth-order Stokes wave, Fenton (1985) (coefficients via raschii)."""

    name = "stokes5"
    order = 5


# ----------------------------------------------------------------------------------
# The coupling paper's printed forms (eqs. 7–11), for reports
# ----------------------------------------------------------------------------------

def paper_eq8_height(a: float, k: float) -> float:
    """Paper eq. 8: H = 2a (1 + 3/8 k²a²) (m)."""
    return 2.0 * a * (1.0 + 0.375 * (k * a) ** 2)


def paper_eq8_amplitude(height: float, k: float) -> float:
    """Invert paper eq. 8 for a (m) given H (m) and k (rad/m), by Newton on the cubic."""
    a = 0.5 * height
    for _ in range(50):
        f = paper_eq8_height(a, k) - height
        a_new = a - f / (2.0 + 2.25 * k * k * a * a)
        if abs(a_new - a) < 1e-16 * max(height, 1e-300):
            break
        a = a_new
    return a_new


def _paper_setup(height, period, depth, g, a):
    k = solve_dispersion(2 * math.pi / period, depth, g)
    if a is None:
        a = paper_eq8_amplitude(height, k)
    return k, a


def paper_eq7_eta(x, t, *, height, period, depth, g=9.81, a=None):
    """Paper eq. 7 (Stokes 2nd order): η = a [cos θ + ka (3 − σ²)/(4σ³) cos 2θ], σ = tanh kd (eq. 9).

    θ = kx − 2πt/T (eq. 10 at x = 0, where cos is even), k from the linear
    dispersion relation.  The paper pairs eq. 7 with eq. 8, so by default a is
    found from H with eq. 8; note that the crest-to-trough height of eq. 7 is then
    2a < H.  Pass ``a`` (m) to override.  Returns η (m).
    """
    k, a = _paper_setup(height, period, depth, g, a)
    s = math.tanh(k * depth)
    th = k * np.asarray(x, dtype=float) - 2 * math.pi / period * np.asarray(t, dtype=float)
    return a * (np.cos(th) + k * a * (3.0 - s * s) / (4.0 * s ** 3) * np.cos(2 * th))


def paper_eq11_eta(x, t, *, height, period, depth, g=9.81, a=None):
    """Paper eq. 11 (Stokes 3rd order, deep-water form):
    η = a [cos θ + (ka/2) cos 2θ + (3 (ka)²/8) cos 3θ], with a from H by eq. 8
    (crest − trough = H exactly).  θ = kx − 2πt/T, k from the linear
    finite-depth dispersion relation (the paper does not say which; no amplitude
    dispersion).  Returns η (m).
    """
    k, a = _paper_setup(height, period, depth, g, a)
    th = k * np.asarray(x, dtype=float) - 2 * math.pi / period * np.asarray(t, dtype=float)
    ka = k * a
    return a * (np.cos(th) + 0.5 * ka * np.cos(2 * th) + 0.375 * ka * ka * np.cos(3 * th))
