"""Interface maths of the coupling step (docs/architecture.md): pure functions on numpy arrays.

Everything computed between the far field (FNPF) and a near-field SPH zone, with no
transport and no state:

* :func:`update_layers` – moving-layer (piston block) positions from the far-field
  velocities, eq. 3 of the method paper (Euler) or 2nd-order Adams–Bashforth;
* :func:`relax_weights`, :func:`relax_surface` – the relaxation function eq. 5,
  f = ((x − x_edge)/L)^3.5, at the head and tail of the returned surface;
* :func:`savgol_surface` – Savitzky–Golay filtering of SPH-surface features
  shorter than the smoothing length h = 1.2·√2·dp;
* :func:`surface_potential` – the surface potential Φ̃ from ∫(u + w η_x) dx
  (eq. 4, u = ∂φ/∂x, extended to the surface potential, see below);
* :func:`feedback_surface` – filter then relax: the η sent back to the far field.

Units: SI throughout (x, η, positions in m; t, dt in s; u, w in m/s; Φ̃ in m²/s).
Equation numbers refer to the method paper in ``shared/seed/000_8a3762302ab6ac5c.txt``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import savgol_filter

__all__ = ["smoothing_length", "relax_weights", "relax_surface", "savgol_window", "savgol_surface",
           "surface_potential", "update_layers", "feedback_surface", "LAYER_METHODS", "RELAX_EXPONENT"]

RELAX_EXPONENT = 3.5  # eq. 5
LAYER_METHODS = ("euler", "ab2")


def smoothing_length(dp: float) -> float:
    """SPH smoothing length in 2D, h = 1.2·√2·dp (m), dp the particle spacing (m)."""
    return 1.2 * np.sqrt(2.0) * float(dp)


# --------------------------------------------------------------------------- relaxation, eq. 5


def relax_weights(x, x0: float, x1: float, L: float) -> np.ndarray:
    """Relaxation weight w(x) of the SPH surface inside the zone [x0, x1] (dimensionless).

    Eq. 5 of the paper, f = ((x − x_edge)/L)^3.5, measured inward from each edge
    over the relaxation length L (m):

        w(x) = s_head^3.5 · s_tail^3.5,  s_head = clip((x − x0)/L, 0, 1),
                                          s_tail = clip((x1 − x)/L, 0, 1),

    so w = 0 at (and outside) a zone edge, where the returned surface equals the
    far-field one, and w = 1 further than L inside either edge, where it is the SPH
    surface.  For L ≤ (x1 − x0)/2 (enforced by the scene) the two factors never
    overlap and the product equals the single edge's f.  L = 0 means no relaxation:
    w = 1 on [x0, x1], 0 outside.  w is C² at the inner ends (3.5 > 3) and its
    slope is 0 at the edge, so the blend joins the far field smoothly.
    """
    x = np.asarray(x, dtype=float)
    if not x1 > x0:
        raise ValueError(f"relax_weights: need x0 < x1, got x0={x0}, x1={x1}")
    if L < 0:
        raise ValueError(f"relax_weights: relaxation length L must be >= 0 m, got {L}")
    inside = (x >= x0) & (x <= x1)
    if L == 0:
        return inside.astype(float)
    s_head = np.clip((x - x0) / L, 0.0, 1.0)
    s_tail = np.clip((x1 - x) / L, 0.0, 1.0)
    return np.where(inside, (s_head * s_tail) ** RELAX_EXPONENT, 0.0)


def relax_surface(x_req, x0: float, x1: float, L: float, eta_sph, eta_ff) -> np.ndarray:
    """Blend of the SPH and far-field surfaces, η = w·η_SPH + (1 − w)·η_FF (m).

    ``x_req`` (m) the far-field grid points inside the zone, ``eta_sph`` and ``eta_ff``
    (m) the two surfaces there (same shape as ``x_req``, or broadcastable: a leading
    time axis is allowed), w from :func:`relax_weights` (eq. 5).
    """
    w = relax_weights(x_req, x0, x1, L)
    eta_sph = np.asarray(eta_sph, dtype=float)
    eta_ff = np.asarray(eta_ff, dtype=float)
    return w * eta_sph + (1.0 - w) * eta_ff


# --------------------------------------------------------------------------- Savitzky–Golay filter


def _uniform_spacing(x: np.ndarray, who: str) -> float:
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"{who}: x_req must be a 1-D array of at least 2 points, got shape {x.shape}")
    d = np.diff(x)
    dx = float(np.mean(d))
    if not np.all(d > 0):
        raise ValueError(f"{who}: x_req must increase strictly")
    if np.max(np.abs(d - dx)) > 1e-6 * abs(dx):
        raise ValueError(f"{who}: x_req must be uniformly spaced (far-field grid), spacing varies "
                         f"from {d.min():.6g} to {d.max():.6g} m")
    return dx


def savgol_window(dx: float, h: float, polyorder: int = 2) -> int:
    """Savitzky–Golay window length (points, odd) for grid spacing dx and smoothing length h (m).

    The window covers the SPH kernel's support around each point, x ± h, i.e.
    m = floor(h/dx) points each side and 2m + 1 in all, raised to the smallest odd
    number ≥ polyorder + 2 (a least-squares fit needs more points than coefficients).
    Returns 1 (no filtering) when dx > h: then no grid-resolved feature is shorter
    than h — the shortest, the 2·dx zigzag, is already longer than 2h — and there is
    nothing for the filter to remove.

    Why ±h rather than a window of total length h: a polyorder-2 Savitzky–Golay
    filter of N points halves an amplitude at a wavelength ≈ 0.8·N·dx, so a window
    of length 2h cuts at ≈ 1.6 h and features shorter than h fall in the stop band
    (amplitude × ≤ 0.25 anywhere there, × ≈ 1.5/N for the grid-scale zigzag), while
    a wave of length λ ≫ h passes with a relative change of order (2πh/λ)^4.
    """
    if not (dx > 0 and h >= 0):
        raise ValueError(f"savgol_window: need dx > 0 and h >= 0, got dx={dx}, h={h}")
    m = int(np.floor(h / dx * (1.0 + 1e-12)))
    if m < 1:
        return 1
    n = 2 * m + 1
    nmin = polyorder + 2
    nmin += (nmin + 1) % 2  # odd
    return max(n, nmin)


def savgol_surface(x_req, eta, h: float, polyorder: int = 2) -> np.ndarray:
    """Savitzky–Golay filtered surface η_f (m) on the uniform grid ``x_req`` (m).

    Removes the irregularities shorter than the smoothing length h (m, use
    :func:`smoothing_length`) that the SPH surface interpolation leaves (paper,
    section II).  The window is :func:`savgol_window` (x ± h, at least
    polyorder + 2 points); scipy's ``mode="interp"`` fits the last window at each
    end, so the ends are smoothed by a one-sided fit (they lie in the relaxation
    zones, where the far field takes over).  No-op (a copy is returned) when the
    grid spacing exceeds h — with the far-field grid dx = 0.1 m this holds for
    every dp < 0.059 m, e.g. all of the paper's Table II — or when the zone has
    fewer points than the window needs.  ``eta`` may have a leading time axis; the
    filter acts along the last (x) axis.
    """
    eta = np.asarray(eta, dtype=float)
    S = savgol_operator(x_req, h, polyorder)
    if eta.shape[-1] != S.shape[0]:
        raise ValueError(f"savgol_surface: eta has {eta.shape[-1]} points along x, x_req has {S.shape[0]}")
    return eta @ S.T


def savgol_operator(x_req, h: float, polyorder: int = 2) -> np.ndarray:
    """The filter of :func:`savgol_surface` on the grid ``x_req`` as a matrix S (η_f = S·η; read-only,
    cached per grid; the identity where the filter is a no-op)."""
    x = np.asarray(x_req, dtype=float)
    dx = _uniform_spacing(x, "savgol_surface")
    n = savgol_window(dx, h, polyorder)
    if n > x.size:  # zone too short for the whole window: the largest odd window that fits
        n = x.size - (x.size + 1) % 2
    if n < polyorder + 2:
        return _identity(x.size)
    return _savgol_matrix(x.size, n, polyorder)


@lru_cache(maxsize=64)
def _identity(n: int) -> np.ndarray:
    m = np.eye(n)
    m.setflags(write=False)
    return m


@lru_cache(maxsize=64)
def _savgol_matrix(npts: int, window: int, polyorder: int) -> np.ndarray:
    """The filter of :func:`savgol_surface` as a matrix (it is linear in η): scipy's ``savgol_filter``
    (``mode="interp"``) of the identity, built once per grid; a product costs ~µs where the call
    costs ~0.8 ms per step (its end fits are least-squares solves)."""
    m = savgol_filter(np.eye(npts), window, polyorder, axis=0, mode="interp")
    m.setflags(write=False)
    return m


# --------------------------------------------------------------------------- surface potential, eq. 4


def surface_potential(x_req, u_s, w_s, eta, phi_upstream: float) -> np.ndarray:
    """Surface potential Φ̃(x) = Φ(x, η(x)) (m²/s) from the surface velocities.

    Eq. 4 of the paper (u = ∂φ/∂x, irrotational flow) integrated along the free
    surface: by the chain rule dΦ̃/dx = φ_x + φ_z η_x = u + w η_x at z = η, so

        Φ̃(x) = Φ̃(x_req[0]) + ∫_{x_req[0]}^{x} (u_s + w_s η_x) dx',

    starting from the far-field value ``phi_upstream`` (m²/s) at the zone's
    upstream edge x_req[0].  ``x_req`` (m, strictly increasing, need not be uniform),
    ``u_s``, ``w_s`` (m/s) the SPH velocities at the surface, ``eta`` (m) the surface.

    Scheme: η_x from the derivative of a not-a-knot cubic spline of η, then the
    integrand is interpolated by a not-a-knot cubic spline and integrated exactly
    (its antiderivative).  This is 4th order in dx (measured: error ratio ≈ 2^4.2
    per halving for Airy and Stokes-2 waves; relative error ≈ 7e-7 of the Φ̃
    amplitude at dx = 0.1 m for wave II of Table II, against 2e-3 for the
    trapezoid rule with central-difference η_x), works on non-uniform points and
    needs no odd point count (Simpson does).  Noise in η is not amplified any more
    than by a finite difference, but it is the filtered surface that should be
    passed in.  With fewer than 4 points the spline degrades to the trapezoid rule.
    """
    x = np.asarray(x_req, dtype=float)
    u = np.asarray(u_s, dtype=float)
    w = np.asarray(w_s, dtype=float)
    e = np.asarray(eta, dtype=float)
    if not (x.ndim == 1 and u.shape == w.shape == e.shape == x.shape):
        raise ValueError(f"surface_potential: x_req, u_s, w_s, eta must be 1-D of one length; got shapes "
                         f"{x.shape}, {u.shape}, {w.shape}, {e.shape}")
    if x.size < 2:
        return np.full(x.shape, float(phi_upstream))
    if not np.all(np.diff(x) > 0):
        raise ValueError("surface_potential: x_req must increase strictly (upstream edge first)")
    if x.size < 4:
        eta_x = np.gradient(e, x)
        f = u + w * eta_x
        inc = np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(x))))
        return float(phi_upstream) + inc
    D, Q = potential_operators(x)
    f = u + w * (D @ e)
    return float(phi_upstream) + Q @ f


def potential_operators(x_req) -> tuple[np.ndarray, np.ndarray]:
    """(D, Q) of :func:`surface_potential` on ``x_req`` (≥ 4 strictly increasing points; cached per
    grid): η_x = D·η at the nodes, and Φ̃ = Φ̃(x_req[0]) + Q·(u_s + w_s η_x)."""
    x = np.asarray(x_req, dtype=float)
    return _spline_operators(x.tobytes())


@lru_cache(maxsize=64)
def _spline_operators(x_bytes: bytes) -> tuple[np.ndarray, np.ndarray]:
    """The two linear maps of :func:`surface_potential` on the nodes ``x`` (cached per grid).

    A not-a-knot cubic spline is linear in its data, so its derivative at the nodes is
    η_x = D·η and the integral of the spline interpolant of f from x[0] to each node is Q·f.
    Both are built once per x_req by splining the identity's columns; a coupling step then
    costs two small mat-vecs instead of two spline constructions (≈1 ms → ≈10 µs for 51 points).
    """
    x = np.frombuffer(x_bytes, dtype=float)
    eye = np.eye(x.size)
    D = CubicSpline(x, eye, axis=0, bc_type="not-a-knot").derivative()(x)
    F = CubicSpline(x, eye, axis=0, bc_type="not-a-knot").antiderivative()
    Q = F(x) - F(x[0])[None, :]
    D.setflags(write=False)
    Q.setflags(write=False)
    return D, Q


# --------------------------------------------------------------------------- layer positions, eq. 3


def update_layers(x_n, u_n, dt: float, *, u_prev=None, method: str = "ab2",
                  restoring_s: float | None = None) -> np.ndarray:
    """Layer (piston-block) displacements at t_{n+1} = t_n + dt (m).

    ``x_n`` (m) the layers' displacements from rest at t_n, ``u_n`` (m/s) the far-field
    horizontal velocity at time t_n at those current positions (one value per
    layer: the far field samples its state at the start of the coupling step, at
    the positions the broker sent), ``dt`` the coupling step Δt_c (s), ``u_prev``
    the velocity of the previous step, u_{n−1} = u(x_{n−1}, t_{n−1}) (m/s).

    * ``"euler"``: eq. 3, x_{n+1} = x_n + u_n·dt — 1st order.
    * ``"ab2"``: 2nd-order Adams–Bashforth, x_{n+1} = x_n + dt·(3u_n − u_{n−1})/2;
      Euler when ``u_prev`` is None (the first step: its O(dt²) local error keeps
      the method globally 2nd order).  It needs one velocity sample per layer per
      step, as the far field supplies, and is 2nd order also when u depends on the
      layer position (u(x, t) sampled at the current positions: a Lagrangian
      trajectory dx/dt = u(x, t)).  A Heun / RK2 update would need a second sample
      at predicted positions each step, i.e. a second far-field round trip.

    The caller keeps u_n to pass as ``u_prev`` next step (restart: store it in the
    checkpoint; without it the first step after a resume is Euler).

    ``restoring_s`` (s, optional) adds a weak pull back to rest, dx/dt = u − x/τ, applied
    exactly over the step as x_{n+1} ← x_{n+1}·exp(−dt/τ).  Layers that follow u at
    their current positions move on Lagrangian paths and so carry the waves' Stokes
    drift, ≈ a²ωk·cosh 2k(z+d) / (2 sinh² kd) (Dean & Dalrymple §7.4): a few cm/s for
    the paper's wave III, which walks the layers off their bed extension within a
    minute.  For τ ≫ T the wave motion is barely touched (phase lead ≈ 1/(ωτ) rad,
    amplitude factor 1/√(1 + (ωτ)⁻²)) while the mean drift is bounded to ≈ u_drift·τ.
    """
    x_n = np.asarray(x_n, dtype=float)
    u_n = np.asarray(u_n, dtype=float)
    if method not in LAYER_METHODS:
        raise ValueError(f"update_layers: method {method!r} is not one of {LAYER_METHODS} "
                         "('ab2' is the 2nd-order update that needs one far-field sample per step)")
    if not dt > 0:
        raise ValueError(f"update_layers: dt must be > 0 s, got {dt}")
    if u_n.shape != x_n.shape:
        raise ValueError(f"update_layers: u_n shape {u_n.shape} differs from x_n shape {x_n.shape}")
    if restoring_s is not None and not restoring_s > 0:
        raise ValueError(f"update_layers: restoring_s must be > 0 s (or None for none), got {restoring_s}")
    if method == "euler" or u_prev is None:
        x_next = x_n + dt * u_n
    else:
        u_prev = np.asarray(u_prev, dtype=float)
        if u_prev.shape != x_n.shape:
            raise ValueError(f"update_layers: u_prev shape {u_prev.shape} differs from x_n shape {x_n.shape}")
        x_next = x_n + dt * (1.5 * u_n - 0.5 * u_prev)
    if restoring_s is not None:
        x_next = x_next * np.exp(-dt / restoring_s)
    return x_next


# --------------------------------------------------------------------------- the returned surface


def feedback_surface(x_req, eta_sph, eta_ff, x0: float, x1: float, L: float, h: float, *,
                     filter: bool = True, polyorder: int = 2) -> np.ndarray:
    """The surface sent back to the far field, η_{f,r} (m): filter, then relax.

    Savitzky–Golay filtering (:func:`savgol_surface`, smoothing length h in m) of
    η_SPH first, then the eq. 5 blend with η_FF (:func:`relax_surface`).  In this
    order the zone edges return exactly the far-field value (w = 0 there); filtering
    after the blend would shift the edge values by the one-sided end fit.
    """
    eta_f = savgol_surface(x_req, eta_sph, h, polyorder) if filter else np.asarray(eta_sph, dtype=float)
    return relax_surface(x_req, x0, x1, L, eta_f, eta_ff)
