"""Common machinery for the wave theories of :mod:`wavecouple.services.waves`.

Conventions (shared by every theory, and by the far field and the reports):

* 2D x–z plane, ``z = 0`` at the still-water level (SWL), bed at ``z = -depth``,
  gravity ``g`` (m/s², default 9.81).
* Waves travel towards ``+x`` (``direction=+1``) or ``-x`` (``direction=-1``).
  Phase ``θ = k·direction·x − ω·t``; at ``x = 0, t = 0`` there is a crest.
* ``current`` is the mean Eulerian current U (m/s, along +x in the earth frame).
  With ``current = 0`` the celerity is Stokes' *first* definition of wave speed
  (zero time-mean horizontal velocity at every point below the trough).  With a
  current the absolute frequency is Doppler shifted, ``ω = σ(k) + k·U·direction``,
  where σ is the intrinsic frequency of the theory.
* The still-water level equals the mean water level: the mean of η over a
  period is zero (a wave in a closed flume of still-water depth ``depth``).

All regular theories here are represented by Fourier series in the phase,

    η(θ)      = Σ_j E_j cos(jθ)
    Φ(x,z,t)  = U·x + Σ_j P_j C_j(z) sin(jθ),   C_j(z) = cosh(jk(z+d)) / cosh(jkd)

so that u = U + direction·Σ_j jk P_j C_j(z) cos(jθ) and
w = Σ_j jk P_j S_j(z) sin(jθ), S_j(z) = sinh(jk(z+d)) / cosh(jkd).
Each theory only supplies its (E_j, P_j), k and ω; evaluation, broadcasting and
the crest/trough search live in :class:`FourierWave`.

Velocities and potentials are the analytic expressions evaluated *as is*, also
for z above the local surface (where they are an analytic continuation, not
fluid); callers that need values at or below the surface clamp z themselves.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = ["WaveTheory", "FourierWave", "cosh_ratio", "sinh_cosh_ratio"]


def cosh_ratio(jk: np.ndarray, z: np.ndarray, depth: float) -> np.ndarray:
    """cosh(jk (z + d)) / cosh(jk d), overflow free for large jk·d (dimensionless).

    Written as exp(jk z) (1 + exp(-2jk(z+d))) / (1 + exp(-2jk d)).  ``jk`` (rad/m)
    and ``z`` (m) broadcast against each other.
    """
    return np.exp(jk * z) * (1.0 + np.exp(-2.0 * jk * (z + depth))) / (1.0 + np.exp(-2.0 * jk * depth))


def sinh_cosh_ratio(jk: np.ndarray, z: np.ndarray, depth: float) -> np.ndarray:
    """sinh(jk (z + d)) / cosh(jk d), overflow free for large jk·d (dimensionless)."""
    return np.exp(jk * z) * (1.0 - np.exp(-2.0 * jk * (z + depth))) / (1.0 + np.exp(-2.0 * jk * depth))


class WaveTheory:
    """Base class of every wave theory (regular or irregular).

    Attributes (SI units): ``name`` (theory string), ``height`` H (m; Hs for
    irregular seas), ``period`` T (s; Tp for irregular seas), ``depth`` d (m),
    ``g`` (m/s²), ``current`` U (m/s), ``direction`` (±1), ``k`` (rad/m),
    ``omega`` (rad/s, absolute frequency in the earth frame), ``wavelength`` (m),
    ``celerity`` (m/s, absolute phase speed ω/k, positive).

    Methods, vectorised with numpy broadcasting over their array arguments:
    ``eta(x, t)`` (m), ``phi_surface(x, t)`` = Φ(x, η(x,t), t) (m²/s),
    ``potential(x, z, t)`` (m²/s), ``velocity(x, z, t) -> (u, w)`` (m/s).
    """

    name: str = "base"

    def __init__(self, *, height: float, period: float, depth: float, g: float = 9.81,
                 current: float = 0.0, direction: int = +1):
        if direction not in (1, -1):
            raise ValueError("direction must be +1 or -1")
        if not (height >= 0 and period > 0 and depth > 0 and g > 0):
            raise ValueError("need height >= 0, period > 0, depth > 0, g > 0")
        self.height = float(height)
        self.period = float(period)
        self.depth = float(depth)
        self.g = float(g)
        self.current = float(current)
        self.direction = int(direction)
        self.omega = 2.0 * np.pi / self.period
        # along-wave current: the +x problem is solved with this current, then mirrored
        self._u_rel = self.current * self.direction
        self.k: float = np.nan

    # -- derived attributes ---------------------------------------------------------
    @property
    def wavelength(self) -> float:
        """Wavelength L = 2π/k (m)."""
        return 2.0 * np.pi / self.k

    @property
    def celerity(self) -> float:
        """Absolute phase speed ω/k (m/s); includes the Doppler shift of ``current``."""
        return self.omega / self.k

    # -- interface ------------------------------------------------------------------
    def eta(self, x, t):
        raise NotImplementedError

    def potential(self, x, z, t):
        raise NotImplementedError

    def velocity(self, x, z, t):
        raise NotImplementedError

    def phi_surface(self, x, t):
        """Velocity potential at the free surface, Φ̃(x, t) = Φ(x, η(x, t), t) (m²/s)."""
        x = np.asarray(x, dtype=float)
        t = np.asarray(t, dtype=float)
        return self.potential(x, self.eta(x, t), t)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(H={self.height:g} m, T={self.period:g} s, d={self.depth:g} m, "
                f"L={self.wavelength:.6g} m, U={self.current:g} m/s, direction={self.direction:+d})")


class FourierWave(WaveTheory):
    """A regular wave given by Fourier coefficients (see the module docstring).

    Subclasses set ``self.k`` (rad/m), ``self._E`` (m, E_1..E_N, shape (N,)),
    ``self._P`` (m²/s, P_1..P_N) and optionally ``self._E0`` (mean level, m; zero by
    construction for every theory here), then call ``self._finish()``.
    """

    def _finish(self) -> None:
        self._E = np.asarray(self._E, dtype=float)
        self._P = np.asarray(self._P, dtype=float)
        self._E0 = float(getattr(self, "_E0", 0.0))
        n = self._E.size
        self._j = np.arange(1, n + 1, dtype=float)
        self._jk = self._j * self.k
        self._jkP = self._jk * self._P
        self.crest, self.trough = self._crest_trough()

    # -- phase ----------------------------------------------------------------------
    def _theta(self, x, t):
        return self.k * self.direction * np.asarray(x, dtype=float) - self.omega * np.asarray(t, dtype=float)

    def eta_theta(self, theta):
        """Surface elevation as a function of phase θ (m)."""
        th = np.asarray(theta, dtype=float)[..., None]
        return self._E0 + np.cos(self._j * th) @ self._E

    # -- public evaluation ----------------------------------------------------------
    def eta(self, x, t):
        """Surface elevation η(x, t) above still-water level (m)."""
        return self.eta_theta(self._theta(x, t))

    def potential(self, x, z, t):
        """Velocity potential Φ(x, z, t) (m²/s), including the current term U·x."""
        x = np.asarray(x, dtype=float)
        th = self._theta(x, t)[..., None]
        z = np.asarray(z, dtype=float)[..., None]
        periodic = np.sum(self._P * cosh_ratio(self._jk, z, self.depth) * np.sin(self._j * th), axis=-1)
        return self.current * x + periodic

    def velocity(self, x, z, t):
        """Velocity (u, w) at (x, z, t) (m/s), analytic expression as is (no clamping)."""
        th = self._theta(x, t)[..., None]
        z = np.asarray(z, dtype=float)[..., None]
        jth = self._j * th
        # shared exponentials of cosh/sinh(jk(z+d))/cosh(jkd) (see cosh_ratio)
        ez = np.exp(self._jk * z) * (self._jkP / (1.0 + np.exp(-2.0 * self._jk * self.depth)))
        em = np.exp(-2.0 * self._jk * (z + self.depth))
        u = self.current + self.direction * np.sum(ez * (1.0 + em) * np.cos(jth), axis=-1)
        w = np.sum(ez * (1.0 - em) * np.sin(jth), axis=-1)
        return u, w

    # -- crest and trough -----------------------------------------------------------
    def _crest_trough(self, n: int = 2048):
        """Max and min of η over a period (m from SWL), by sampling + bounded refinement."""
        th = np.linspace(-np.pi, np.pi, n, endpoint=False)
        e = self.eta_theta(th)
        dth = 2 * np.pi / n
        out = []
        for sign, i in ((1.0, int(np.argmax(e))), (-1.0, int(np.argmin(e)))):
            r = minimize_scalar(lambda s: -sign * float(self.eta_theta(s)),
                                bounds=(th[i] - dth, th[i] + dth), method="bounded",
                                options={"xatol": 1e-12})
            out.append(max(sign * e[i], -r.fun) * sign)
        return float(out[0]), float(out[1])
