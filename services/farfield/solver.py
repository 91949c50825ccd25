"""FarField: a 2D fully nonlinear potential-flow (FNPF) numerical wave flume.

After OceanWave3D (Engsig-Karup, Bingham & Lindberg 2009, J. Comput. Phys.
228, 2100–2118).  State: the free-surface elevation η(x, t) (m) and the
surface potential Φ̃(x, t) = Φ(x, η, t) (m²/s) on a uniform x grid.  They
evolve by the kinematic and dynamic free-surface conditions (method paper,
eqs. 1–2, in 2D):

    η_t = −η_x Φ̃_x + w̃ (1 + η_x²),
    Φ̃_t = −g η − ½ (Φ̃_x² − w̃² (1 + η_x²)),

with w̃ = ∂_z Φ at z = η from the σ-transformed Laplace problem
(:mod:`.operators`).  Classical four-stage RK4 in time; relaxation zones
(:mod:`.relaxation`) blend η and Φ̃ toward the incident wave (generation,
ramped) or still water (absorption) after every stage.

Two paths:

* **linear** (``solver="linear"``, or ``"auto"`` when the wave's bound second
  harmonic is at most 1 % of the first at the flume's shallowest depth,
  :mod:`.path`): the Laplace problem on the still-water domain (η = 0 in the
  operator) and the linearised conditions η_t = w̃, Φ̃_t = −g η.  The operator
  is constant: factorised once (SuperLU), one triangular solve per stage.
* **nonlinear**: the operator is re-assembled for the current η at every
  stage (vectorised, :class:`~.operators.SigmaLaplace`) and solved either
  directly (``"direct"``: sparse LU per stage) or by GMRES preconditioned with
  the factorised η = 0 operator, warm-started from the previous solution
  (``"gmres"``).  ``"auto"`` picks GMRES, the faster on every grid measured
  (bench/farfield_speed.py, bench/RESULTS_farfield.md).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import scipy.sparse.linalg as spla

from .filters import breaking_mask, highorder_smooth, savgol_smooth
from .grid import depth_profile, lagrange_weights, sigma_levels
from .operators import SigmaLaplace, gmres_solve
from .path import PathChoice, choose_path
from .relaxation import RelaxationZone, ramp_factor, ramp_square_integral

__all__ = ["FarField", "bernoulli_constant"]

_SOLVERS = ("auto", "direct", "gmres", "linear", "nonlinear")


def bernoulli_constant(wave, g: float = 9.81, nx: int = 64, nt: int = 16) -> float:
    """Earth-frame Bernoulli constant C (m²/s²) of a wave theory on its surface,
    C = Φ_t + g η + ½ (u² + w²) at z = η, averaged over one wavelength and period.

    The theories' potentials are periodic in time with zero mean level, so C is
    the time mean of ½|u|² on the surface, O((a ω)²) — for wave III of the
    paper C/g = 1.1 mm.  Eq. 2 takes C = 0, so the far field's target surface
    potential is Φ̃_theory − C t: without this term the relaxation zones pin a
    potential that the free-surface condition cannot follow, and the mismatch
    drives a slow slosh of the mean level of order C/g.  Exact to ~1e-9
    relative for the stream function; for the truncated Stokes expansions it
    is the mean of a slightly non-constant field.
    """
    L = float(wave.wavelength)
    T = float(wave.period)
    x = np.linspace(0.0, L, nx, endpoint=False)[:, None]
    t = np.linspace(0.0, T, nt, endpoint=False)[None, :]
    X, Tt = np.broadcast_arrays(x, t)
    e = wave.eta(X, Tt)
    eps = 1e-5 * T
    pt = (wave.potential(X, e, Tt + eps) - wave.potential(X, e, Tt - eps)) / (2 * eps)
    u, w = wave.velocity(X, e, Tt)
    return float(np.mean(pt + g * e + 0.5 * (u * u + w * w)))


_WAVE_ARRAYS = ("frequencies", "amplitudes", "phases")


def wave_spec(wave) -> dict | None:
    """The :func:`wavecouple.services.waves.make_wave` arguments that rebuild ``wave`` (plain
    numbers and strings), or None for a wave that make_wave did not build."""
    name = str(getattr(wave, "name", "")).lower()
    from wavecouple.services.waves import THEORIES
    if name not in THEORIES:
        return None
    spec: dict[str, Any] = dict(theory=name, height=float(wave.height), period=float(wave.period),
                                depth=float(wave.depth), g=float(wave.g),
                                current=float(wave.current), direction=int(wave.direction))
    if name == "stream":
        spec["n_fourier"] = int(wave.n_fourier)
    if name == "jonswap":
        f = np.asarray(wave.frequencies, float)
        if f.size < 2:
            return None
        df = float(f[1] - f[0])
        tp = float(wave.tp)
        f_range = [float(f"{(f[0] - 0.5 * df) * tp:.10g}"), float(f"{(f[-1] + 0.5 * df) * tp:.10g}")]
        spec.update(seed=int(wave.seed), gamma=float(wave.gamma), n_components=int(f.size),
                    f_range=np.array(f_range), order=int(getattr(wave, "order", 1)))
    return spec


def _wave_from_group(group):
    """The wave of a checkpoint group, rebuilt by make_wave from its parameters."""
    from wavecouple.services.waves import THEORIES, make_wave
    a = group.attrs
    if "wave_theory" not in a:
        # an older checkpoint (its ``wave_pickle`` is never read) or a custom wave
        spec = json.loads(a["wave"])
        if str(spec.get("name", "")).lower() not in THEORIES or str(spec["name"]).lower() == "jonswap":
            raise ValueError("checkpoint has no wave parameters: pass wave= to load_checkpoint")
        return make_wave(theory=spec["name"], height=spec["height"], period=spec["period"],
                         depth=spec["depth"])
    kw: dict[str, Any] = dict(theory=str(a["wave_theory"]), height=float(a["wave_height"]),
                              period=float(a["wave_period"]), depth=float(a["wave_depth"]),
                              g=float(a["wave_g"]), current=float(a["wave_current"]),
                              direction=int(a["wave_direction"]))
    if "wave_n_fourier" in a:
        kw["n_fourier"] = int(a["wave_n_fourier"])
    if "wave_seed" in a:
        kw.update(seed=int(a["wave_seed"]), gamma=float(a["wave_gamma"]),
                  n_components=int(a["wave_n_components"]),
                  f_range=tuple(float(v) for v in a["wave_f_range"]), order=int(a.get("wave_order", 1)))
    wave = make_wave(**kw)
    for k in _WAVE_ARRAYS:
        if "wave_" + k in group:
            if not np.array_equal(np.asarray(getattr(wave, k), float), group["wave_" + k][...]):
                raise ValueError(f"rebuilt wave's {k} differ from the checkpoint's: pass wave=")
    return wave


class FarField:
    """The far-field flume: see the module docstring.

    Parameters (SI units)
    ---------------------
    length : flume length (m); the grid spans [0, length].
    dx : grid spacing (m) (adjusted to divide ``length``).
    depth, bathymetry : flat still-water depth (m), or piecewise linear
        [[x, depth], ...] (m).
    levels : number of σ levels (bed and surface included).
    order : finite-difference order, 2, 4 or 6.
    dt : time step (s).
    wave : incident wave (an object of :mod:`wavecouple.services.waves`), the target of
        the generation zone; ``ramp`` its start-up ramp (s).
    generation, absorption : (x0, x1) relaxation zones (m), or None.
    smoothing : smoothing of η, Φ̃ every ``smoothing_every`` steps, by
        ``smoothing_filter`` "savgol" (Savitzky–Golay, ``smoothing_window``
        points, degree ``smoothing_degree``) or "highorder" (the explicit
        filter 1 − sin^(2p)(k dx/2), window 2p + 1, :func:`.filters.highorder_smooth`).
    breaking_filter : local smoothing of breaking crests (:mod:`.filters`).
    g : gravity (m/s²).
    solver : "auto", "direct", "gmres" (= "nonlinear") or "linear"; "auto" decides
        by :func:`.path.choose_path` at the shallowest depth of the grid
        (``self.path`` holds the choice and its figures).
    walls : True: reflecting end walls; False: periodic in x (period ``length``).
    stretching : σ levels, "sine" (surface clustered) or "uniform".
    gmres_rtol : relative residual of the GMRES solves.
    relaxation_shape : "exp" (Engsig-Karup) or "poly" (paper eq. 5).
    initial : "still" (still water, the waves come in from the generation zone,
        ramped) or "wave" (hot start: the wave theory at t = 0 everywhere, faded
        out across the absorption zone; the ramp is then ignored).  A cold start
        sends a wave front carrying the wave's mass transport into still water;
        the bump of mean level it carries is partly reflected by the zones as a
        long wave (period ≈ 20 s in the 50 m flume) that modulates the mean
        level and the wave height at the gauges for many tens of seconds.
    generation_target : "theory" (default: the zones relax toward ``wave``
        itself) or "stream": for a truncated Stokes wave (stokes2/3/5), relax
        toward Fenton's stream-function wave of the same H, T, d, g, current
        and direction instead — the steady solution of the fully nonlinear
        equations that the Stokes expansion approximates (``wave`` stays the
        reference of ``self.wave``).  A Stokes-2 target is not a steady
        solution (wave II: wavelength 0.27 % shorter than the stream
        function's), and the zone then emits a wave 0.3 % too high
        (RESULTS_farfield.md).  Other theories are used as they are.
        ``self.target`` is the wave actually relaxed toward.
    """

    def __init__(self, *, length: float, dx: float, depth: float | None = None, bathymetry=None,
                 levels: int = 10, order: int = 6, dt: float, wave=None, ramp: float = 0.0,
                 generation=None, absorption=None, smoothing: bool = False,
                 breaking_filter: bool = False, g: float = 9.81, solver: str = "auto",
                 walls: bool = True, stretching: str = "sine", gmres_rtol: float = 1e-8,
                 relaxation_shape: str = "exp", smoothing_every: int = 1,
                 smoothing_window: int = 13, smoothing_degree: int = 6, precond_order: int = 2,
                 wall_closure: str = "mirror", initial: str = "still",
                 generation_target: str = "theory", smoothing_filter: str = "savgol"):
        if order not in (2, 4, 6):
            raise ValueError("order must be 2, 4 or 6")
        if smoothing_filter not in ("savgol", "highorder"):
            raise ValueError("smoothing_filter must be 'savgol' or 'highorder'")
        if solver not in _SOLVERS:
            raise ValueError(f"solver must be one of {_SOLVERS}")
        if dt <= 0 or dx <= 0 or length <= 0:
            raise ValueError("need positive length, dx, dt")
        self.config: dict[str, Any] = dict(
            length=float(length), dx=float(dx), depth=None if depth is None else float(depth),
            bathymetry=None if bathymetry is None else [[float(a), float(b)] for a, b in bathymetry],
            levels=int(levels), order=int(order), dt=float(dt), ramp=float(ramp),
            generation=None if generation is None else [float(v) for v in generation],
            absorption=None if absorption is None else [float(v) for v in absorption],
            smoothing=bool(smoothing), breaking_filter=bool(breaking_filter), g=float(g),
            solver=solver, walls=bool(walls), stretching=stretching, gmres_rtol=float(gmres_rtol),
            relaxation_shape=relaxation_shape, smoothing_every=int(smoothing_every),
            smoothing_window=int(smoothing_window), smoothing_degree=int(smoothing_degree),
            precond_order=int(precond_order), wall_closure=wall_closure, initial=initial,
            generation_target=generation_target, smoothing_filter=smoothing_filter)
        self.length, self.dt, self.g = float(length), float(dt), float(g)
        self.order, self.walls, self.ramp = int(order), bool(walls), float(ramp)
        self.wave = wave
        self.target = self._generation_target(wave, generation_target)
        if walls:
            nx = max(int(round(length / dx)) + 1, order + 2)
            self.x = np.linspace(0.0, length, nx)
        else:
            nx = max(int(round(length / dx)), order + 2)
            self.x = np.arange(nx) * (length / nx)
        self.dx = float(self.x[1] - self.x[0])
        self.nx = nx
        self.h = depth_profile(self.x, depth, bathymetry)
        self.sigma = sigma_levels(int(levels), stretching)
        self.op = SigmaLaplace(self.x, self.sigma, self.h, self.order, periodic=not walls,
                               length=length, wall_closure=wall_closure)
        self.Dx = self.op.Dx
        self.path = self._pick_path(solver, wave, float(self.h.min()), g)
        self.linear = self.path.path == "linear"
        self.method = "linear" if self.linear else ("direct" if solver == "direct" else "gmres")
        self.config["method"] = self.method
        self._A0 = self.op.assemble(np.zeros(nx))
        # banded (σ-fastest) ordering: NATURAL gives the least fill (measured)
        self._lu0 = spla.splu(self._A0.tocsc(), permc_spec="NATURAL")
        # GMRES preconditioner: the factorised still-water operator of order
        # ``precond_order`` (OceanWave3D's choice: 2nd order, sparser factors)
        if self.method == "gmres" and precond_order != self.order:
            opp = SigmaLaplace(self.x, self.sigma, self.h, precond_order, periodic=not walls,
                               length=length, wall_closure=wall_closure)
            self._lup = spla.splu(opp.assemble(np.zeros(nx)).tocsc(), permc_spec="NATURAL")
        else:
            self._lup = self._lu0
        # Bernoulli constant of the target (nonlinear path), see bernoulli_constant()
        self.bernoulli = 0.0
        if wave is not None and not self.linear:
            if hasattr(self.target, "bernoulli"):      # an irregular sea: its own (second-order) constant
                self.bernoulli = float(self.target.bernoulli)
            elif hasattr(wave, "wavelength"):
                self.bernoulli = bernoulli_constant(self.target, self.g)
        self.zones: list[RelaxationZone] = []
        if generation is not None:
            if wave is None:
                raise ValueError("a generation zone needs a wave")
            self.zones.append(RelaxationZone(self.x, *generation, length, "generation", relaxation_shape))
        if absorption is not None:
            self.zones.append(RelaxationZone(self.x, *absorption, length, "absorption", relaxation_shape))
        # state
        self.eta = np.zeros(nx)
        self.phi = np.zeros(nx)
        if initial not in ("still", "wave"):
            raise ValueError("initial must be 'still' or 'wave'")
        if initial == "wave":
            if wave is None:
                raise ValueError("initial='wave' needs a wave")
            self.ramp = 0.0
            fade = np.ones(nx)
            for z in self.zones:
                if z.kind == "absorption":
                    fade[z.idx] = 1.0 - z.w
            self.eta = fade * self.target.eta(self.x, 0.0)
            if self.linear:
                self.phi = fade * self.target.potential(self.x, np.zeros(nx), 0.0)
            else:
                self.phi = fade * self.target.phi_surface(self.x, 0.0)
        self.t = 0.0
        self.step_index = 0
        self._phi_prev = np.zeros(self.op.n)     # last Laplace solution (GMRES first guess)
        self._cache: np.ndarray | None = None     # Laplace solution of the current state
        self.stats = dict(solves=0, gmres_iterations=0, filtered_points=0)

    # ------------------------------------------------------------------ setup
    @staticmethod
    def _pick_path(solver: str, wave, depth_min: float, g: float) -> PathChoice:
        scene_solver = {"direct": "nonlinear", "gmres": "nonlinear"}.get(solver, solver)
        return choose_path(solver=scene_solver, height=None if wave is None else float(wave.height),
                           period=None if wave is None else float(wave.period), depth_min=depth_min,
                           second_order=int(getattr(wave, "order", 1)) == 2, g=g)

    @staticmethod
    def _generation_target(wave, mode: str):
        """The wave the generation zone (and a hot start) relaxes toward."""
        if mode not in ("theory", "stream"):
            raise ValueError("generation_target must be 'theory' or 'stream'")
        name = str(getattr(wave, "name", "")).lower()
        if mode == "theory" or wave is None or name not in ("stokes2", "stokes3", "stokes5"):
            return wave
        from wavecouple.services.waves import make_wave
        return make_wave(theory="stream", height=wave.height, period=wave.period, depth=wave.depth,
                         g=wave.g, current=wave.current, direction=wave.direction)

    # ------------------------------------------------------------------ state
    def set_state(self, eta, phi, t: float | None = None) -> None:
        """Replace η (m) and Φ̃ (m²/s) on the whole grid (and optionally the time, s)."""
        self.eta = np.array(eta, dtype=float).reshape(self.nx)
        self.phi = np.array(phi, dtype=float).reshape(self.nx)
        if t is not None:
            self.t = float(t)
        self._cache = None

    def _solve(self, eta: np.ndarray, phis: np.ndarray) -> np.ndarray:
        """Solve the Laplace problem for surface (η, Φ̃); returns φ on the grid (n,)."""
        b = self.op.rhs(phis)
        if self.method == "linear":
            sol = self._lu0.solve(b)
        elif self.method == "direct":
            A = self.op.assemble(eta)
            sol = spla.splu(A.tocsc(), permc_spec="NATURAL").solve(b)
        else:
            sol, it = gmres_solve(self.op.applier(eta), b, self._phi_prev, self._lup.solve,
                                  self.config["gmres_rtol"])
            self.stats["gmres_iterations"] += it
        self.stats["solves"] += 1
        self._phi_prev = sol
        return sol

    def _current_solution(self) -> np.ndarray:
        if self._cache is None:
            self._cache = self._solve(self._geom_eta(self.eta), self.phi)
        return self._cache

    def _geom_eta(self, eta: np.ndarray) -> np.ndarray:
        """The surface that shapes the σ domain: η (nonlinear) or 0 (linear)."""
        return np.zeros_like(eta) if self.linear else eta

    def _rhs(self, eta: np.ndarray, phis: np.ndarray, sol: np.ndarray | None = None):
        """(η_t, Φ̃_t) of eqs. 1–2 (or their linearisation)."""
        geta = self._geom_eta(eta)
        if sol is None:
            sol = self._solve(geta, phis)
        d = self.h + geta
        w = self.op.w_surface(sol, d)
        if self.linear:
            return w, -self.g * eta
        ex = self.Dx @ eta
        px = self.Dx @ phis
        s = 1.0 + ex * ex
        return -ex * px + w * s, -self.g * eta - 0.5 * (px * px - w * w * s)

    def _relax(self, eta: np.ndarray, phis: np.ndarray, t: float) -> None:
        """Relaxation of η, Φ̃ (in place) at time t: generation toward the ramped
        theory, absorption toward still water; on the nonlinear path both targets
        of Φ̃ carry the uniform drift −C ∫r² dt of the Bernoulli constant C."""
        drift = -self.bernoulli * ramp_square_integral(t, self.ramp) if self.bernoulli else 0.0
        for z in self.zones:
            if z.kind == "generation":
                r = ramp_factor(t, self.ramp)
                if self.linear:
                    te = r * self.target.eta(z.x, t)
                    tp = r * self.target.potential(z.x, np.zeros_like(z.x), t)
                elif hasattr(self.target, "ramped"):    # an irregular sea: its bound waves ramp as r²
                    te, tp = self.target.ramped(z.x, t, r)
                    tp = tp + drift
                else:
                    te = r * self.target.eta(z.x, t)
                    tp = r * self.target.phi_surface(z.x, t) + drift
                z.apply(eta, te)
                z.apply(phis, tp)
            else:
                z.apply(eta, 0.0)
                z.apply(phis, drift)

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        """Advance one classical RK4 step of ``dt`` (relaxation after every stage)."""
        dt, t = self.dt, self.t
        e0, p0 = self.eta, self.phi
        k1e, k1p = self._rhs(e0, p0, self._current_solution())
        e = e0 + 0.5 * dt * k1e
        p = p0 + 0.5 * dt * k1p
        self._relax(e, p, t + 0.5 * dt)
        k2e, k2p = self._rhs(e, p)
        e = e0 + 0.5 * dt * k2e
        p = p0 + 0.5 * dt * k2p
        self._relax(e, p, t + 0.5 * dt)
        k3e, k3p = self._rhs(e, p)
        e = e0 + dt * k3e
        p = p0 + dt * k3p
        self._relax(e, p, t + dt)
        k4e, k4p = self._rhs(e, p)
        e = e0 + dt / 6.0 * (k1e + 2.0 * k2e + 2.0 * k3e + k4e)
        p = p0 + dt / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
        self.step_index += 1
        self.t = t + dt
        self._relax(e, p, self.t)
        self.eta, self.phi = e, p
        self._cache = None
        self._filters()
        if not (np.all(np.isfinite(self.eta)) and np.all(np.isfinite(self.phi))):
            raise FloatingPointError(f"far field blew up at t = {self.t:.4g} s")

    def _filters(self) -> None:
        c = self.config
        if c["smoothing"] and self.step_index % c["smoothing_every"] == 0:
            if c.get("smoothing_filter", "savgol") == "highorder":
                self.eta = highorder_smooth(self.eta, c["smoothing_window"], not self.walls)
                self.phi = highorder_smooth(self.phi, c["smoothing_window"], not self.walls)
            else:
                self.eta = savgol_smooth(self.eta, c["smoothing_window"], c["smoothing_degree"], not self.walls)
                self.phi = savgol_smooth(self.phi, c["smoothing_window"], c["smoothing_degree"], not self.walls)
            self._cache = None
        if c["breaking_filter"] and not self.linear:
            sol = self._current_solution()
            d = self.h + self.eta
            w = self.op.w_surface(sol, d)
            ex = self.Dx @ self.eta
            px = self.Dx @ self.phi
            u = (px - w * ex)            # Φ̃_x = u + w η_x at the surface
            cel = self.wave.celerity if self.wave is not None else np.sqrt(self.g * d)
            m = breaking_mask(u, cel, ex)
            if m.any():
                se = savgol_smooth(self.eta, 7, 2, not self.walls)
                spp = savgol_smooth(self.phi, 7, 2, not self.walls)
                self.eta = np.where(m, se, self.eta)
                self.phi = np.where(m, spp, self.phi)
                self.stats["filtered_points"] += int(m.sum())
                self._cache = None

    def run_until(self, t: float, callback=None) -> None:
        """Step until ``self.t`` reaches ``t`` (s) (to within dt/1000); ``callback(self)``
        after every step if given."""
        while self.t < t - 1e-3 * self.dt:
            self.step()
            if callback is not None:
                callback(self)

    # ------------------------------------------------------------------ sampling
    def _x_stencil(self, xq: np.ndarray, p: int):
        """Indices (M, p) and Lagrange weights (M, p) for interpolation in x."""
        xq = np.asarray(xq, float).ravel()
        base = np.floor(xq / self.dx).astype(int) - (p // 2 - 1)
        if self.walls:
            base = np.clip(base, 0, self.nx - p)
            idx = base[:, None] + np.arange(p)[None, :]
            nodes = self.x[idx]
        else:
            raw = base[:, None] + np.arange(p)[None, :]
            nodes = raw * self.dx
            idx = raw % self.nx
        return idx, lagrange_weights(xq, nodes)

    def _interp_p(self) -> int:
        return max(self.order, 4)

    def surface(self, x):
        """(η, Φ̃) at arbitrary x (m), Lagrange interpolation of degree max(order, 4) − 1."""
        xa = np.asarray(x, float)
        idx, w = self._x_stencil(xa, self._interp_p())
        eta = np.sum(w * self.eta[idx], axis=1).reshape(xa.shape)
        phi = np.sum(w * self.phi[idx], axis=1).reshape(xa.shape)
        return eta, phi

    def velocity(self, x, z):
        """Fluid velocity (u, w) (m/s) at points (x, z) (m) at the current time.

        Computed on the grid (u = φ_x + σ_x φ_σ, w = φ_σ/d) and interpolated
        (Lagrange, degree max(order, 4) − 1 in x and in σ).  Points above the
        local surface get the surface value, points below the bed the bed value.
        On the linear path the fluid domain is z ≤ 0 (surface value above).
        """
        xa, za = np.broadcast_arrays(np.asarray(x, float), np.asarray(z, float))
        shape = xa.shape
        xq, zq = xa.ravel(), za.ravel()
        sol = self._current_solution()
        geta = self._geom_eta(self.eta)
        U, W = self.op.velocity_field(sol, geta)
        p = self._interp_p()
        idx, wx = self._x_stencil(xq, p)
        eq = np.sum(wx * geta[idx], axis=1)
        hq = np.sum(wx * self.h[idx], axis=1)
        sq = np.clip((zq + hq) / (eq + hq), 0.0, 1.0)
        pz = min(p, self.sigma.size)
        j0 = np.clip(np.searchsorted(self.sigma, sq) - pz // 2, 0, self.sigma.size - pz)
        jdx = j0[:, None] + np.arange(pz)[None, :]
        ws = lagrange_weights(sq, self.sigma[jdx])
        # Σ_m Σ_n wx[m] ws[n] F[idx[m], jdx[n]]
        Fi = idx[:, :, None]
        Fj = jdx[:, None, :]
        wgt = wx[:, :, None] * ws[:, None, :]
        u = np.sum(wgt * U[Fi, Fj], axis=(1, 2)).reshape(shape)
        w = np.sum(wgt * W[Fi, Fj], axis=(1, 2)).reshape(shape)
        return u, w

    # ------------------------------------------------------------------ coupling
    def grid_points_in(self, x_lo: float, x_hi: float) -> np.ndarray:
        """Grid x (m) inside [x_lo, x_hi] (the coupling's x_req)."""
        tol = 1e-9 * self.dx
        return self.x[(self.x >= x_lo - tol) & (self.x <= x_hi + tol)].copy()

    def overwrite(self, x_lo: float, x_hi: float, x_pts, eta_vals, phi_vals=None) -> None:
        """Replace η (and Φ̃ unless ``phi_vals`` is None) at the grid points in
        [x_lo, x_hi] (m) with values given at ``x_pts`` (m): taken as they are where
        x_pts are those grid points, else interpolated (cubic spline, linear for
        fewer than 4 points)."""
        tol = 1e-9 * self.dx
        sel = np.flatnonzero((self.x >= x_lo - tol) & (self.x <= x_hi + tol))
        if sel.size == 0:
            return
        xp = np.asarray(x_pts, float).ravel()
        xg = self.x[sel]
        # the grid points themselves (what the broker sends): taken as they are (one max, not allclose)
        on_grid = xp.size == xg.size and float(np.abs(xp - xg).max()) <= tol

        def resample(v):
            v = np.asarray(v, float).ravel()
            if v.size != xp.size:
                raise ValueError("x_pts and values differ in length")
            if on_grid:
                return v
            order = np.argsort(xp)
            if xp.size >= 4:
                from scipy.interpolate import CubicSpline
                return CubicSpline(xp[order], v[order], extrapolate=True)(xg)
            return np.interp(xg, xp[order], v[order])

        self.eta = self.eta.copy()
        self.eta[sel] = resample(eta_vals)
        if phi_vals is not None:
            self.phi = self.phi.copy()
            self.phi[sel] = resample(phi_vals)
        self._cache = None

    def volume(self) -> float:
        """∫ η dx over the flume (m², per metre of width): trapezoidal rule
        (walls) or the periodic sum."""
        if self.walls:
            return float(np.trapezoid(self.eta, self.x))
        return float(np.sum(self.eta) * self.dx)

    # ------------------------------------------------------------------ checkpoint
    def save_checkpoint(self, group) -> None:
        """Write the full state into an h5py group (datasets + attributes).

        The wave is stored as the parameters of :func:`wavecouple.services.waves.make_wave`
        (attributes ``wave_theory``, ``wave_height``, ``wave_period``,
        ``wave_depth``, ``wave_g``, ``wave_current``, ``wave_direction``, and
        ``wave_n_fourier`` / ``wave_seed``, ``wave_gamma``, ``wave_n_components``,
        ``wave_f_range`` where they apply), never as a pickled object."""
        for name in ("eta", "phi", "phi_prev", "cache"):
            if name in group:
                del group[name]
        group.create_dataset("eta", data=self.eta)
        group.create_dataset("phi", data=self.phi)
        group.create_dataset("phi_prev", data=self._phi_prev)
        if self._cache is not None:
            group.create_dataset("cache", data=self._cache)
        group.attrs["t"] = self.t
        group.attrs["step_index"] = self.step_index
        group.attrs["config"] = json.dumps(self.config)
        group.attrs["stats"] = json.dumps(self.stats)
        group.attrs["units"] = "eta m, phi m2/s, t s"
        for k in [k for k in group.attrs if k.startswith("wave_")] + ["wave"]:
            if k in group.attrs:
                del group.attrs[k]
        for name in [n for n in group if n.startswith("wave_")]:
            del group[name]
        if self.wave is not None:
            group.attrs["wave"] = json.dumps({k: getattr(self.wave, k, None) for k in
                                              ("name", "height", "period", "depth")}, default=str)
            spec = wave_spec(self.wave)
            if spec is not None:
                for k, v in spec.items():
                    group.attrs["wave_" + k] = v
                # the random sea's components, to verify the rebuilt wave on load
                for k in _WAVE_ARRAYS:
                    if hasattr(self.wave, k):
                        group.create_dataset("wave_" + k, data=np.asarray(getattr(self.wave, k), float))

    @classmethod
    def load_checkpoint(cls, group, wave=None) -> "FarField":
        """Rebuild a FarField from :meth:`save_checkpoint` output; stepping the
        result continues bit-identically.  ``wave`` overrides the stored wave.

        The wave is rebuilt with :func:`wavecouple.services.waves.make_wave` from its stored
        parameters (plain attributes ``wave_theory``, ``wave_height``, ...); no
        code or pickled object is ever read from the file (a ``wave_pickle``
        attribute of an old checkpoint is ignored).  A JONSWAP sea is checked
        against its stored component frequencies, amplitudes and phases."""
        cfg = json.loads(group.attrs["config"])
        method = cfg.pop("method")
        if wave is None and "wave" in group.attrs:
            wave = _wave_from_group(group)
        solver = cfg.pop("solver")
        ff = cls(wave=wave, solver=solver if solver != "auto" else method, **cfg)
        ff.config["solver"] = solver
        ff.eta = np.array(group["eta"][...])
        ff.phi = np.array(group["phi"][...])
        ff._phi_prev = np.array(group["phi_prev"][...])
        ff._cache = np.array(group["cache"][...]) if "cache" in group else None
        ff.t = float(group.attrs["t"])
        ff.step_index = int(group.attrs["step_index"])
        ff.stats = json.loads(group.attrs["stats"])
        return ff
