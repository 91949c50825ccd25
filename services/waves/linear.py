"""Linear waves: the dispersion relation, Airy waves and JONSWAP irregular seas.

References
----------
* G. B. Airy (1845), *Tides and waves*; R. G. Dean & R. A. Dalrymple (1991),
  *Water Wave Mechanics for Engineers and Scientists*, ch. 3–4.
* K. Hasselmann et al. (1973), *Measurements of wind-wave growth and swell decay
  during the Joint North Sea Wave Project (JONSWAP)*, Dtsch. Hydrogr. Z. A8(12).
* Y. Goda (2010), *Random Seas and Design of Maritime Structures*, 3rd ed., §2.3
  (spectral width σ = 0.07 / 0.09, normalisation by m0).
* Z. Guo (2002), *Simple and explicit solution of wave dispersion equation*,
  Coastal Eng. 45, 71–74 (start value of the Newton iteration).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from .base import FourierWave, WaveTheory, cosh_ratio, sinh_cosh_ratio
from .second_order import CHUNK, BoundWaves, bernoulli_constant

__all__ = ["solve_dispersion", "wavenumber", "intrinsic_frequency", "Airy", "Jonswap", "jonswap_spectrum"]


def intrinsic_frequency(k, depth: float, g: float = 9.81):
    """Linear intrinsic frequency σ(k) = sqrt(g k tanh(k d)) (rad/s)."""
    k = np.asarray(k, dtype=float)
    return np.sqrt(g * k * np.tanh(k * depth))


def solve_dispersion(omega, depth: float, g: float = 9.81, current: float = 0.0):
    """Wavenumber k (rad/m) solving the linear dispersion relation with a current,

        ω = sqrt(g k tanh(k d)) + k U,      (U = current along the wave direction, m/s)

    to machine precision (Newton iteration from Guo's 2002 explicit estimate,
    bracketing fallback).  ``omega`` (rad/s) may be an array.  For U = 0 the
    relative residual of ω² = g k tanh(k d) is ~1e-16.
    """
    om = np.atleast_1d(np.asarray(omega, dtype=float))
    out = np.empty_like(om)
    for i, w in enumerate(om):
        out[i] = _solve_one(w, depth, g, current)
    return out.reshape(np.shape(omega)) if np.ndim(omega) else float(out[0])


def wavenumber(period: float, depth: float, g: float = 9.81) -> float:
    """k (rad/m) of the linear wave of period ``period`` (s) on depth ``depth`` (m), no current:
    :func:`solve_dispersion` at ω = 2π/T."""
    return solve_dispersion(2.0 * np.pi / period, depth, g)


def _solve_one(omega: float, d: float, g: float, U: float) -> float:
    if omega <= 0:
        raise ValueError("omega must be positive")
    y = omega * omega * d / g
    if omega * np.sqrt(d / g) < 1e-4:  # very long waves: Guo's form underflows; the shallow-water limit
        k = omega / np.sqrt(g * d)
    else:
        k = y / d * (1.0 - np.exp(-(omega * np.sqrt(d / g)) ** 2.5)) ** -0.4  # Guo (2002), U = 0

    def f(kk):
        return np.sqrt(g * kk * np.tanh(kk * d)) + kk * U - omega

    for _ in range(60):
        kd = k * d
        sig = np.sqrt(g * k * np.tanh(kd))
        cg = 0.5 * sig / k * (1.0 + (2.0 * kd / np.sinh(2.0 * kd) if kd < 350 else 0.0))
        fp = cg + U
        if fp <= 0 or not np.isfinite(k) or k <= 0:
            break
        dk = -(sig + k * U - omega) / fp
        k_new = k + dk
        if k_new <= 0:
            k_new = 0.5 * k
        if abs(k_new - k) <= 4e-16 * k:
            return float(k_new)
        k = k_new
    else:
        return float(k)
    # fallback: bracket on the branch where ω - kU > 0
    hi = omega / U if U > 0 else 1e6 / d
    lo = 1e-12 / d
    if f(lo) * f(hi * (1 - 1e-12)) > 0:
        raise ValueError("no wave solution (current blocking?)")
    return float(brentq(f, lo, hi * (1 - 1e-12), xtol=1e-300, rtol=1e-15, maxiter=500))


class Airy(FourierWave):
    """Linear (Airy) wave: η = (H/2) cos θ, Φ = U x + (g H / 2σ) cosh(k(z+d))/cosh(kd) sin θ.

    σ = ω − k U·direction is the intrinsic frequency; k solves the exact linear
    dispersion relation σ² = g k tanh(k d) (see :func:`solve_dispersion`).
    Dean & Dalrymple (1991) §4.
    """

    name = "airy"

    def __init__(self, *, height, period, depth, g=9.81, current=0.0, direction=+1):
        super().__init__(height=height, period=period, depth=depth, g=g, current=current, direction=direction)
        self.k = solve_dispersion(self.omega, self.depth, self.g, self._u_rel)
        sigma = self.omega - self.k * self._u_rel
        self.sigma = sigma
        self._E = [0.5 * self.height]
        self._P = [0.5 * self.g * self.height / sigma]
        self._finish()


def jonswap_spectrum(f, *, hs: float, tp: float, gamma: float = 3.3):
    """JONSWAP variance density S(f) (m²/Hz) normalised so that 4 sqrt(∫S df) = Hs over f ∈ (0, ∞).

    S(f) ∝ f⁻⁵ exp(−5/4 (f_p/f)⁴) γ^r,  r = exp(−(f − f_p)² / (2 s² f_p²)),
    s = 0.07 for f ≤ f_p, 0.09 above (Hasselmann et al. 1973; Goda 2010).  The
    normalisation constant is found numerically (so any γ is exact).
    """
    fp = 1.0 / tp

    def shape(ff):
        ff = np.asarray(ff, dtype=float)
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            s = np.where(ff <= fp, 0.07, 0.09)
            r = np.exp(-((ff - fp) ** 2) / (2 * s * s * fp * fp))
            val = ff ** -5.0 * np.exp(-1.25 * (fp / ff) ** 4) * gamma ** r
        return np.where(ff > 0, val, 0.0)

    fq = np.linspace(0.2 * fp, 20 * fp, 40001)
    m0_shape = np.trapezoid(shape(fq), fq) if hasattr(np, "trapezoid") else np.trapz(shape(fq), fq)
    return shape(f) * (hs / 4.0) ** 2 / m0_shape


class Jonswap(WaveTheory):
    """Irregular long-crested sea: linear superposition of N Airy components.

    Frequencies f_i are the midpoints of N equal bins over [f_lo, f_hi]·f_p
    (default 0.5–3 f_p); amplitudes a_i = sqrt(2 S(f_i) Δf) from
    :func:`jonswap_spectrum`, then rescaled so that Σ a_i²/2 = m0 = (Hs/4)²
    exactly (4·sqrt(m0) = Hs); phases ψ_i uniform on [0, 2π) from
    ``numpy.random.default_rng(seed)``; each k_i from the exact dispersion
    relation.  η = Σ a_i cos(θ_i), θ_i = k_i·direction·x − ω_i t + ψ_i.  After 1/Δf
    (s, ``repeat_period``) every component comes back with the same phase shift
    2π f_1/Δf (mod 2π), so the record repeats only where f_1/Δf is an integer.
    Attributes ``k``, ``omega``, ``wavelength`` refer to the peak frequency;
    ``frequencies`` (Hz), ``amplitudes`` (m), ``phases`` (rad), ``wavenumbers``
    (rad/m) hold the components.

    ``order=2`` adds the bound second-order sub- and super-harmonics of every pair of
    components (Sharma & Dean 1981; Schäffer 1996; Dalzell 1999), see
    :mod:`wavecouple.services.waves.second_order`: η = η1 + η2, Φ = Φ1 + φ2 and (u, w) from Φ,
    with the mean level at z = 0 and the Eulerian mean current U.  The components
    and their phases are those of ``order=1`` (the linear amplitudes set Hs of η1).
    ``phi_surface`` is Φ1 + φ2 evaluated at z = η1 + η2 (the analytic expressions
    as is, like every theory here), consistent with η to second order.  The
    difference terms repeat after 1/Δf, the sum terms only where 2 f_1/Δf is an
    integer.  ``bernoulli`` (m²/s², both orders) is the second-order Bernoulli
    constant C of Φ_t + ½|∇Φ|² + gη = C on the surface
    (:func:`wavecouple.services.waves.second_order.bernoulli_constant`).
    """

    name = "jonswap"

    def __init__(self, *, height, period, depth, g=9.81, gamma=3.3, seed=1, n_components=128,
                 f_range=(0.5, 3.0), current=0.0, direction=+1, order=1):
        super().__init__(height=height, period=period, depth=depth, g=g, current=current, direction=direction)
        if order not in (1, 2):
            raise ValueError(f"jonswap order must be 1 or 2, got {order!r}")
        self.order = int(order)
        self.hs, self.tp, self.gamma, self.seed = self.height, self.period, float(gamma), seed
        fp = 1.0 / self.tp
        edges = np.linspace(f_range[0] * fp, f_range[1] * fp, int(n_components) + 1)
        f = 0.5 * (edges[1:] + edges[:-1])
        df = edges[1] - edges[0]
        a = np.sqrt(2.0 * jonswap_spectrum(f, hs=self.hs, tp=self.tp, gamma=self.gamma) * df)
        a *= (self.hs / 4.0) / np.sqrt(0.5 * np.sum(a * a))
        rng = np.random.default_rng(seed)
        self.phases = rng.uniform(0.0, 2.0 * np.pi, f.size)
        self.frequencies = f
        self.amplitudes = a
        self.omegas = 2.0 * np.pi * f
        self.wavenumbers = solve_dispersion(self.omegas, self.depth, self.g, self._u_rel)
        self._sigmas = self.omegas - self.wavenumbers * self._u_rel
        self._P = self.g * a / self._sigmas
        self.k = solve_dispersion(self.omega, self.depth, self.g, self._u_rel)
        self.repeat_period = 1.0 / df
        self.bernoulli = bernoulli_constant(a, self._sigmas, self.wavenumbers, self.depth, self.current)
        self._bound = None
        if self.order == 2:
            self._bound = BoundWaves(amplitudes=a, sigmas=self._sigmas, wavenumbers=self.wavenumbers,
                                     depth=self.depth, g=self.g, direction=self.direction)
            self._rkd = 1.0 / (1.0 + np.exp(-2.0 * self.wavenumbers[:, None] * self.depth))
            self._kP = self.wavenumbers * self._P

    def _theta(self, x, t):
        x = np.asarray(x, dtype=float)[..., None]
        t = np.asarray(t, dtype=float)[..., None]
        return self.wavenumbers * self.direction * x - self.omegas * t + self.phases

    def _eta1(self, x, t):
        return np.cos(self._theta(x, t)) @ self.amplitudes

    def _potential1(self, x, z, t):
        x = np.asarray(x, dtype=float)
        z = np.asarray(z, dtype=float)[..., None]
        c = cosh_ratio(self.wavenumbers, z, self.depth)
        return self.current * x + np.sum(self._P * c * np.sin(self._theta(x, t)), axis=-1)

    def _velocity1(self, x, z, t):
        th = self._theta(x, t)
        z = np.asarray(z, dtype=float)[..., None]
        kP = self.wavenumbers * self._P
        u = self.current + self.direction * np.sum(kP * cosh_ratio(self.wavenumbers, z, self.depth) * np.cos(th), axis=-1)
        w = np.sum(kP * sinh_cosh_ratio(self.wavenumbers, z, self.depth) * np.sin(th), axis=-1)
        return u, w

    def eta(self, x, t):
        """Surface elevation η(x, t) (m); with ``order=2`` η1 + η2."""
        if self._bound is None:
            return self._eta1(x, t)
        return self._second_order("eta", x, t)[0]

    def potential(self, x, z, t):
        """Velocity potential Φ(x, z, t) (m²/s), plus U·x; with ``order=2`` Φ1 + φ2."""
        if self._bound is None:
            return self._potential1(x, z, t)
        return self._second_order("potential", x, t, z)[0]

    def velocity(self, x, z, t):
        """Velocity (u, w) (m/s), analytic expressions as is (no clamping above η);
        with ``order=2`` the gradient of Φ1 + φ2."""
        if self._bound is None:
            return self._velocity1(x, z, t)
        u, w = self._second_order("velocity", x, t, z)
        return u, w

    def phi_surface(self, x, t):
        """Φ̃(x, t) = Φ(x, η(x, t), t) (m²/s); with ``order=2`` Φ1 + φ2 at z = η1 + η2."""
        if self._bound is None:
            return super().phi_surface(x, t)
        return self._second_order("phi_surface", x, t)[0]

    def ramped(self, x, t, r: float) -> tuple[np.ndarray, np.ndarray]:
        """(η, Φ̃) (m, m²/s) of the same sea with every amplitude times the start-up ramp ``r`` ∈ [0, 1]:
        the first-order terms scale with r, the bound ones with r² (a target r·(η1 + η2) would hold
        bound waves too large for its first-order waves while the ramp rises, and shed the difference
        as free long waves)."""
        if self._bound is None:
            return r * self.eta(x, t), r * self.phi_surface(x, t)
        e = self._second_order("eta", x, t, scale=r)[0]
        return e, self._second_order("phi_surface", x, t, scale=r)[0]

    def _second_order(self, what: str, x, t, z=None, scale: float = 1.0):
        """η, Φ, (u, w) or Φ̃ of the second-order sea, in chunks of points (SI units); ``scale``
        multiplies every amplitude (first-order terms × scale, bound terms × scale²)."""
        arrays = [np.asarray(v, dtype=float) for v in ((x, t) if z is None else (x, t, z))]
        shape = np.broadcast_shapes(*(v.shape for v in arrays))
        flat = [np.broadcast_to(v, shape).reshape(-1) for v in arrays]
        n_out = 2 if what == "velocity" else 1
        out = np.empty((n_out, flat[0].size))
        k, b = self.wavenumbers[:, None], self._bound
        for p0 in range(0, flat[0].size, CHUNK):
            sl = slice(p0, p0 + CHUNK)
            xc, tc = flat[0][sl], flat[1][sl]
            th = k * self.direction * xc - self.omegas[:, None] * tc + self.phases[:, None]
            e = np.empty(th.shape, dtype=complex)
            np.cos(th, out=e.real)
            np.sin(th, out=e.imag)
            s1, s2 = scale, scale * scale
            if what in ("eta", "phi_surface"):
                eta = s1 * (self.amplitudes @ e.real) + s2 * b.eta(e)
                if what == "eta":
                    out[0, sl] = eta
                    continue
                zc = eta
            else:
                zc = flat[2][sl]
            top, bottom = f = b.depth_factors(zc)
            ch = (top + bottom) * self._rkd                      # cosh k(z+d) / cosh kd
            if what == "velocity":
                u2, w2 = b.velocity(e, zc, f)
                sh = (top - bottom) * self._rkd                  # sinh k(z+d) / cosh kd
                out[0, sl] = self.current + s1 * self.direction * (self._kP @ (ch * e.real)) + s2 * u2
                out[1, sl] = s1 * (self._kP @ (sh * e.imag)) + s2 * w2
            else:
                out[0, sl] = self.current * xc + s1 * (self._P @ (ch * e.imag)) + s2 * b.potential(e, zc, f)
        return out.reshape((n_out,) + shape)
