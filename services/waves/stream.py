"""Fenton stream-function waves (Rienecker & Fenton 1981), solved with ``raschii``.

M. M. Rienecker & J. D. Fenton (1981), *A Fourier approximation method for steady
water waves*, J. Fluid Mech. 104, 119–137; J. D. Fenton (1988), *The numerical
solution of steady water wave problems*, Comput. Geosci. 14(3), 357–368.

``raschii.FentonWave`` solves the problem for a given *wavelength* with N Fourier
modes by Newton iteration, in Stokes' first definition (zero mean Eulerian current,
celerity c = B0).  Its conventions, converted here:

* z is measured from the bed (z_r = z + d); x and the phase origin coincide with
  ours (crest at x − ct = 0), waves towards +x;
* its elevation is the cosine series through the collocation values with
  trapezoid weights, mean level = depth (so mean η = 0 about our SWL);
* the earth-frame potential is φ = Σ_j B_j cosh(jk z_r)/cosh(jk d) sin(jk(x − ct)),
  with B_j dimensional (m²/s) — exactly our (E_j, P_j) representation.

The wavelength for a given period T and current U is found here by a secant
iteration on L − T (B0(L) + U) = 0 (first with few modes, then with N), to a
relative 1e-13, rather than with raschii's ``compute_length_from_period``
(absolute 1e-4 m).
"""

from __future__ import annotations

import math

import numpy as np

from .base import FourierWave
from .linear import solve_dispersion

__all__ = ["StreamFunction", "breaking_height"]


def breaking_height(wavelength: float, depth: float) -> float:
    """Miche-type limiting height H_b = 0.142 L tanh(kd) (m) (the bound used by raschii)."""
    return 0.142 * wavelength * math.tanh(2 * math.pi * depth / wavelength)


def _default_modes(ratio: float) -> int:
    """Fourier modes N from the steepness ratio H/H_b (enough for the 1e-6 Bernoulli check)."""
    if ratio < 0.3:
        return 16
    if ratio < 0.6:
        return 24
    if ratio < 0.8:
        return 32
    return 40


def _fenton(height, depth, length, N, g):
    from raschii import FentonWave, NonConvergenceError
    try:
        return FentonWave(height=height, depth=depth, length=length, N=N, g=g, relax=1.0)
    except NonConvergenceError:
        return FentonWave(height=height, depth=depth, length=length, N=N, g=g, relax=0.5)


def _length_for_period(height, depth, period, U, g, N, L0, rtol):
    """Secant on F(L) = L − T (c(L) + U) = 0, c = B0 the first-definition celerity."""
    def F(L):
        return L - period * (_fenton(height, depth, L, N, g).c + U)

    L1, L2 = L0, L0 * 1.02
    F1, F2 = F(L1), F(L2)
    for _ in range(40):
        if F2 == F1:
            break
        L3 = L2 - F2 * (L2 - L1) / (F2 - F1)
        L1, F1 = L2, F2
        L2 = L3
        if abs(L2 - L1) <= rtol * L2:
            break
        F2 = F(L2)
    return L2


class StreamFunction(FourierWave):
    """Fenton stream-function wave of height H (m) and period T (s) on depth d (m).

    ``n_fourier`` N modes (default from H/H_b: 16, 24, 32 or 40).  Valid up to close
    to breaking (tested to 90 % of H_b = 0.142 L tanh kd for kd ∈ [0.4, 3]).
    Attributes besides the common ones: ``n_fourier``, ``bernoulli_R`` (wave-frame
    Bernoulli constant ½|u − c|² + gη on the surface, m²/s², with η from SWL),
    ``Q`` (volume flux in the wave frame, m²/s, raschii convention), ``raschii``
    (the underlying ``raschii.FentonWave``, z from the bed).
    """

    name = "stream"

    def __init__(self, *, height, period, depth, g=9.81, current=0.0, direction=+1, n_fourier=None):
        super().__init__(height=height, period=period, depth=depth, g=g, current=current, direction=direction)
        if self.height <= 0:
            raise ValueError("stream: height must be > 0")
        d, H, T, U = self.depth, self.height, self.period, self._u_rel
        k_lin = solve_dispersion(self.omega, d, self.g, U)
        L0 = 2 * math.pi / k_lin
        if n_fourier is None:
            n_fourier = _default_modes(H / breaking_height(L0, d))
        N = self.n_fourier = int(n_fourier)
        L = _length_for_period(H, d, T, U, self.g, min(N, 10), L0, 1e-9)
        if N > 10:
            L = _length_for_period(H, d, T, U, self.g, N, L, 1e-13)
        fw = self.raschii = _fenton(H, d, L, N, self.g)
        self.k = fw.k
        # the absolute frequency is fixed by T; c = B0 + U reproduces it to the secant tolerance
        Nr = len(fw.eta) - 1
        Ecos = np.asarray(fw.E, dtype=float)
        E = 2.0 * Ecos[1:] / Nr
        E[-1] *= 0.5  # trapezoid end weight of mode N
        self._E0 = Ecos[0] / Nr - d  # ~1e-8·d: mean level = SWL to raschii's tolerance
        self._E = E
        self._P = np.asarray(fw.data["B"][1:], dtype=float)
        self.Q = float(fw.Q)
        self._c_rel = float(fw.c)  # B0: celerity relative to the current
        self.bernoulli_R = float(fw.data["R"]) - self.g * d
        self._finish()
