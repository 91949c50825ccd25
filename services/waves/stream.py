"""Fenton stream-function waves (Rienecker & Fenton 1981; Fenton 1988), own Newton solver.

Own, not raschii's ``FentonWave``: that one is given the wavelength and has no current (its period mode,
a secant on L, is 50–350× slower on waves II–IV and leaves k off by up to 1e-8), while here the period T
and the current U are equations of the one Newton system (at equal L the two agree to 1e-8 H).

References
----------
* M. M. Rienecker & J. D. Fenton (1981), *A Fourier approximation method for steady
  water waves*, J. Fluid Mech. 104, 119–137.
* J. D. Fenton (1988), *The numerical solution of steady water wave problems*,
  Comput. Geosci. 14(3), 357–368 (period as input, height stepping).
* J. D. Fenton (1990), *Nonlinear wave theories*, in The Sea vol. 9A, 3–25
  (fit of the highest wave, :func:`max_height`).

Formulation (dimensionless with d and sqrt(g d); Z from the bed, X in the frame
moving with the wave, crest at X = 0; nodes X_m = mL/2N, m = 0..N, crest to trough):

    ψ(X, Z) = −B0 Z + Σ_{j=1..N} B_j sinh(jkZ)/cosh(jk) cos(jkX)

Unknowns k, B0..B_N, η_0..η_N, Q, R (2N+5); equations: ψ(X_m, η_m) = −Q (surface
is a streamline), ½|∇ψ|² + η_m = R (Bernoulli), mean(η) = 1 (mean level = still
water level), η_0 − η_N = H, and k (B0 + U) T = 2π (the given period with
Stokes' first definition: U is the mean Eulerian current, B0 the celerity
relative to it).  Newton iteration with the analytic Jacobian, height
stepping with linear extrapolation for steep waves.

Earth-frame fields (our representation, :class:`wavecouple.services.waves.base.FourierWave`):
η(θ) = Σ E_j cos jθ (cosine interpolation through the nodes, DCT-I), and
Φ = U x + Σ B_j cosh(jk(z+d))/cosh(jkd) sin jθ (B_j in m²/s).
"""

from __future__ import annotations

import math

import numpy as np

from .base import FourierWave
from .linear import solve_dispersion

__all__ = ["StreamFunction", "miche_breaking_height", "max_height", "solve_stream_function"]


def miche_breaking_height(wavelength: float, depth: float) -> float:
    """Miche's limiting height H_b = 0.142 L tanh(2πd/L) (m).

    Over-predicts the true highest wave in shallow water (kd ≲ 0.7): at kd = 0.4 it
    gives H/d = 0.85 against 0.75 from :func:`max_height`.
    """
    return 0.142 * wavelength * math.tanh(2 * math.pi * depth / wavelength)


def max_height(wavelength: float, depth: float) -> float:
    """Height of the highest steady wave (m), Fenton (1990) fit to Williams' results:
    H_m/d = (0.141063 λ + 0.0095721 λ² + 0.0077829 λ³) / (1 + 0.078834 λ + 0.0317567 λ² + 0.0093407 λ³), λ = L/d.
    """
    r = wavelength / depth
    return depth * (0.141063 * r + 0.0095721 * r ** 2 + 0.0077829 * r ** 3) / (
        1.0 + 0.078834 * r + 0.0317567 * r ** 2 + 0.0093407 * r ** 3)


def _default_modes(ratio: float, kd: float, h_over_d: float) -> int:
    """Fourier modes N from H/H_max, capped for conditioning.

    The Jacobian carries factors exp(N k (η_crest − d)); keeping N k H·0.75 ≲ 20
    (with η_crest − d ≈ 0.75 H for steep waves) keeps them below ~5e8, so that Newton
    reaches a ≲1e-9 residual.  Steep waves get as many modes as that allows (≤ 96).
    """
    if ratio < 0.3:
        return 16
    if ratio < 0.6:
        return 24
    cap = int(20.0 / (kd * 0.75 * h_over_d))
    if ratio < 0.8:
        return max(24, min(32, cap))
    return max(32, min(96, cap))


def _ch(jk, z):
    """cosh(jk z)/cosh(jk) and sinh(jk z)/cosh(jk), overflow free, complex-safe."""
    e = np.exp(jk * (z - 1.0))
    a = np.exp(-2.0 * jk * z)
    b = 1.0 + np.exp(-2.0 * jk)
    return e * (1.0 + a) / b, e * (1.0 - a) / b


def _residual(v, N, H, T, U, cosm, sinm):
    """Residual of the 2N+5 equations; v may carry a leading batch axis (complex step)."""
    k = v[..., 0:1]
    B0 = v[..., 1:2]
    B = v[..., 2:N + 2]
    eta = v[..., N + 2:2 * N + 3]
    Q = v[..., 2 * N + 3:2 * N + 4]
    R = v[..., 2 * N + 4:2 * N + 5]
    j = np.arange(1, N + 1)
    jk = j * k[..., None]                     # (..., 1, N)
    C1, S1 = _ch(jk, eta[..., :, None])       # (..., N+1, N)
    kjB = (jk * B[..., None, :])
    u = -B0 + np.sum(kjB * C1 * cosm, axis=-1)
    w = np.sum(kjB * S1 * sinm, axis=-1)
    f_stream = -B0 * eta + np.sum(B[..., None, :] * S1 * cosm, axis=-1) + Q
    f_bern = 0.5 * (u * u + w * w) + eta - R
    wts = np.ones(N + 1)
    wts[0] = wts[-1] = 0.5
    f_mean = np.sum(eta * wts, axis=-1, keepdims=True) / N - 1.0
    f_h = eta[..., :1] - eta[..., -1:] - H
    f_T = k * (B0 + U) * T - 2.0 * math.pi
    return np.concatenate([f_stream, f_bern, f_mean, f_h, f_T], axis=-1)


def _jacobian(v, N, U, T, cosm, sinm):
    """Analytic Jacobian of :func:`_residual` (checked against the complex step in the tests)."""
    k, B0 = v[0], v[1]
    B = v[2:N + 2]
    eta = v[N + 2:2 * N + 3]
    j = np.arange(1, N + 1)
    a = j * k
    th = np.tanh(a)
    C1, S1 = _ch(a, eta[:, None])                       # (N+1, N)
    dC1 = j * (eta[:, None] * S1 - C1 * th)              # d/dk
    dS1 = j * (eta[:, None] * C1 - S1 * th)
    u = -B0 + (a * B * C1 * cosm).sum(-1)
    w = (a * B * S1 * sinm).sum(-1)
    n = 2 * N + 5
    J = np.zeros((n, n))
    rs = np.arange(N + 1)              # stream rows
    rb = N + 1 + rs                    # Bernoulli rows
    ie = N + 2 + rs                    # eta columns
    # surface streamline
    J[rs, 0] = (B * cosm * dS1).sum(-1)
    J[rs, 1] = -eta
    J[rs, 2:N + 2] = S1 * cosm
    J[rs, ie] = u
    J[rs, 2 * N + 3] = 1.0
    # Bernoulli
    du_k = (B * cosm * (j * C1 + a * dC1)).sum(-1)
    dw_k = (B * sinm * (j * S1 + a * dS1)).sum(-1)
    du_e = (a * a * B * S1 * cosm).sum(-1)
    dw_e = (a * a * B * C1 * sinm).sum(-1)
    J[rb, 0] = u * du_k + w * dw_k
    J[rb, 1] = -u
    J[rb, 2:N + 2] = u[:, None] * a * C1 * cosm + w[:, None] * a * S1 * sinm
    J[rb, ie] = 1.0 + u * du_e + w * dw_e
    J[rb, 2 * N + 4] = -1.0
    # mean level, height, period
    wts = np.ones(N + 1)
    wts[0] = wts[-1] = 0.5
    J[2 * N + 2, ie] = wts / N
    J[2 * N + 3, N + 2] = 1.0
    J[2 * N + 3, 2 * N + 2] = -1.0
    J[2 * N + 4, 0] = (B0 + U) * T
    J[2 * N + 4, 1] = k * T
    return J


def _jacobian_complex_step(v, N, H, T, U, cosm, sinm, h=1e-30):
    """Exact Jacobian by the complex-step method (slow; for checking :func:`_jacobian`)."""
    eye = np.eye(v.size)
    return _residual(v[None, :] + 1j * h * eye, N, H, T, U, cosm, sinm).imag.T / h


def _newton(v, N, H, T, U, tol=1e-13, maxiter=40):
    m = np.arange(N + 1)[:, None]
    jj = np.arange(1, N + 1)[None, :]
    cosm, sinm = np.cos(jj * m * np.pi / N), np.sin(jj * m * np.pi / N)
    err_prev = np.inf
    for it in range(maxiter):
        f = _residual(v, N, H, T, U, cosm, sinm)
        err = float(np.max(np.abs(f)))
        # converged, or stalled at the round-off floor of an ill-conditioned steep case
        if err < tol or (err < 1e-9 and err > 0.5 * err_prev):
            return v, err, it
        err_prev = err
        dv = np.linalg.solve(_jacobian(v, N, U, T, cosm, sinm), -f)
        v = v + dv
        if not np.all(np.isfinite(v)) or v[0] <= 0 or np.min(v[N + 2:2 * N + 3]) < 0.05:
            raise RuntimeError("stream-function Newton iteration diverged")
    raise RuntimeError(f"stream-function Newton iteration did not converge (residual {err:.3g})")


def solve_stream_function(height, period, depth, *, g=9.81, current=0.0, N=24, n_steps=None):
    """Solve the Rienecker–Fenton equations for H (m), T (s), d (m), U (m/s), N modes.

    Returns a dict with dimensional ``k`` (rad/m), ``c_rel`` = B0 (m/s, celerity
    relative to the current), ``B`` (B_1..B_N, m²/s), ``eta_nodes`` (m above the bed,
    crest to trough at X_m = mL/2N), ``Q`` (m²/s), ``R`` (m²/s², Bernoulli constant
    with the bed as datum), ``residual`` (max |equation residual|, dimensionless),
    ``iterations``.
    """
    d = float(depth)
    Hn, Tn, Un = height / d, period * math.sqrt(g / d), current / math.sqrt(g * d)
    k0 = solve_dispersion(2 * math.pi / period, d, g, current) * d
    ratio = height / max_height(2 * math.pi * d / k0, d)
    if n_steps is None:
        n_steps = 1 if ratio < 0.3 else (4 if ratio < 0.6 else (8 if ratio < 0.8 else 16))
    x = np.arange(N + 1) * np.pi / N  # kX at the nodes

    def linear_guess(h):
        c0 = math.sqrt(math.tanh(k0) / k0)
        v = np.zeros(2 * N + 5)
        v[0] = k0
        v[1] = c0
        v[2] = 0.5 * h * c0 / math.tanh(k0)      # B1 from the linearised streamline condition
        v[N + 2:2 * N + 3] = 1.0 + 0.5 * h * np.cos(x)
        v[2 * N + 3] = c0                          # Q ≈ B0·D
        v[2 * N + 4] = 1.0 + 0.5 * c0 * c0
        return v

    hs = Hn * np.arange(1, n_steps + 1) / n_steps
    sols = []
    total_it = 0
    for i, h in enumerate(hs):
        if i == 0:
            v = linear_guess(h)
        elif i == 1:
            v = sols[-1].copy()
        else:
            v = 2 * sols[-1] - sols[-2]
        v, err, it = _newton(v, N, h, Tn, Un)
        total_it += it
        sols.append(v)
    v = sols[-1]
    sq = math.sqrt(g * d)
    return {
        "k": v[0] / d,
        "c_rel": v[1] * sq,
        "B": v[2:N + 2] * d * sq,
        "eta_nodes": v[N + 2:2 * N + 3] * d,
        "Q": v[2 * N + 3] * d * sq,
        "R": v[2 * N + 4] * g * d,
        "residual": err,
        "iterations": total_it,
    }


class StreamFunction(FourierWave):
    """Fenton stream-function wave of height H (m) and period T (s) on depth d (m).

    ``n_fourier`` N modes (default from H/H_max with :func:`max_height`: 16, 24,
    up to 32, or up to 96 for H > 0.8 H_max, see :func:`_default_modes`).  Extra attributes: ``n_fourier``, ``bernoulli_R``
    (wave-frame Bernoulli constant ½|u − c|² + gη on the surface, m²/s², η from
    SWL), ``Q`` (m²/s), ``c_rel`` (celerity relative to the current, m/s),
    ``eta_nodes`` (m from SWL), ``solver_residual``.
    """

    name = "stream"

    def __init__(self, *, height, period, depth, g=9.81, current=0.0, direction=+1, n_fourier=None):
        super().__init__(height=height, period=period, depth=depth, g=g, current=current, direction=direction)
        if self.height <= 0:
            raise ValueError("stream: height must be > 0")
        d = self.depth
        if n_fourier is None:
            k_lin = solve_dispersion(self.omega, d, self.g, self._u_rel)
            n_fourier = _default_modes(self.height / max_height(2 * math.pi / k_lin, d), k_lin * d,
                                       self.height / d)
        N = self.n_fourier = int(n_fourier)
        sol = self.solution = solve_stream_function(self.height, self.period, d, g=self.g,
                                                    current=self._u_rel, N=N)
        self.k = float(sol["k"])
        self.c_rel = float(sol["c_rel"])
        self.Q = float(sol["Q"])
        self.bernoulli_R = float(sol["R"]) - self.g * d
        self.solver_residual = sol["residual"]
        en = sol["eta_nodes"] - d
        self.eta_nodes = en
        # DCT-I: cosine interpolant through the nodes (trapezoid weights)
        m = np.arange(N + 1)
        w = np.ones(N + 1)
        w[0] = w[-1] = 0.5
        cj = np.cos(np.outer(np.arange(N + 1), m) * np.pi / N)
        E = (2.0 / N) * cj @ (w * en)
        E[0] *= 0.5
        E[-1] *= 0.5
        self._E0 = float(E[0])  # ~1e-14 m: mean level = SWL
        self._E = E[1:]
        self._P = np.asarray(sol["B"], dtype=float)
        self._finish()
