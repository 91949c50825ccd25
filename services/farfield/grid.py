"""Grids and finite-difference stencils of the far field.

* Uniform x grid (m) over ``[0, length]``; closed (walls at both ends, the
  end points are grid points) or periodic (``walls=False``: N points, the
  point x = length is the image of x = 0).
* Surface-clustered σ levels, σ = (z + h)/(η + h) ∈ [0, 1], by the
  sinusoidal stretching σ_j = sin(π/2 · j/(Nz−1)) used by OceanWave3D
  (Engsig-Karup, Bingham & Lindberg 2009, J. Comput. Phys. 228, 2100–2118, §4):
  the spacing is finest at the free surface where the vertical structure of
  the potential (cosh profile) varies most.
* Flexible-order finite-difference weights on arbitrary nodes by Fornberg's
  algorithm (B. Fornberg 1988, Math. Comp. 51, 699–706).  A stencil of
  order + 1 points is used for both the first and the second derivative
  (centred where possible, one-sided near boundaries), as OceanWave3D does,
  so that every derivative matrix shares one sparsity pattern.
* Bathymetry h(x) (m): flat or piecewise linear through [[x, depth], ...].
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["fornberg_weights", "fd_matrix_1d", "sigma_levels", "depth_profile",
           "lagrange_weights", "stencil_starts"]


def fornberg_weights(x0: float, nodes: np.ndarray, m: int) -> np.ndarray:
    """Finite-difference weights for derivatives 0..m at ``x0`` on ``nodes``.

    Returns an array ``c`` of shape (m+1, len(nodes)) with ``c[k] @ f(nodes)``
    approximating the k-th derivative at x0 (Fornberg 1988).
    """
    nodes = np.asarray(nodes, dtype=float)
    n = nodes.size
    c = np.zeros((m + 1, n))
    c1 = 1.0
    c4 = nodes[0] - x0
    c[0, 0] = 1.0
    for i in range(1, n):
        mn = min(i, m)
        c2 = 1.0
        c5 = c4
        c4 = nodes[i] - x0
        for j in range(i):
            c3 = nodes[i] - nodes[j]
            c2 *= c3
            if j == i - 1:
                for k in range(mn, 0, -1):
                    c[k, i] = c1 * (k * c[k - 1, i - 1] - c5 * c[k, i - 1]) / c2
                c[0, i] = -c1 * c5 * c[0, i - 1] / c2
            for k in range(mn, 0, -1):
                c[k, j] = (c4 * c[k, j] - k * c[k - 1, j]) / c3
            c[0, j] = c4 * c[0, j] / c3
        c1 = c2
    return c


def stencil_starts(n: int, width: int) -> np.ndarray:
    """First index of the ``width``-point stencil of every node of an n-point
    non-periodic grid: centred where it fits, shifted to one side near the ends."""
    half = width // 2
    return np.clip(np.arange(n) - half, 0, max(n - width, 0))


def fd_matrix_1d(nodes: np.ndarray, deriv: int, order: int, periodic: bool = False,
                 period: float | None = None, mirror: bool = False) -> sp.csr_matrix:
    """Sparse (n × n) matrix of the ``deriv``-th derivative on ``nodes``.

    The stencil has ``order + 1`` points (``order`` ∈ {2, 4, 6}): centred in the
    interior (formal order ``order`` for first and second derivatives), one-sided
    near non-periodic ends (formal order ``order`` for the first derivative and
    ``order − 1`` for the second).  For uniform ``nodes`` the weights are
    computed once per distinct stencil offset (no loop over grid points); for
    non-uniform nodes (σ levels, a few tens of points) once per node.
    ``periodic=True`` needs uniform nodes and ``period`` (m).
    ``mirror=True`` (uniform nodes): centred stencils everywhere, the points
    beyond an end taken from the even (mirror-image) extension of the field
    about that end — the symmetric ghost-point form of a homogeneous Neumann
    condition, exact for the image solution at a vertical wall.
    """
    nodes = np.asarray(nodes, dtype=float)
    n = nodes.size
    width = min(order + 1, n)
    if periodic:
        h = period / n
        half = width // 2
        offs = np.arange(-half, width - half)
        w = fornberg_weights(0.0, offs * h, deriv)[deriv]
        rows = np.repeat(np.arange(n), width)
        cols = (rows.reshape(n, width) + offs[None, :]) % n
        vals = np.tile(w, n)
        return sp.csr_matrix((vals, (rows, cols.ravel())), shape=(n, n))
    if mirror:
        h = nodes[1] - nodes[0]
        half = width // 2
        if n <= half:
            raise ValueError("grid too short for the stencil")
        offs = np.arange(-half, width - half)
        w = fornberg_weights(0.0, offs * h, deriv)[deriv]
        rows = np.repeat(np.arange(n), width)
        cols = np.arange(n)[:, None] + offs[None, :]
        cols = np.where(cols < 0, -cols, cols)
        cols = np.where(cols > n - 1, 2 * (n - 1) - cols, cols)
        vals = np.tile(w, n)
        return sp.csr_matrix((vals, (rows, cols.ravel())), shape=(n, n))
    starts = stencil_starts(n, width)
    cols = starts[:, None] + np.arange(width)[None, :]
    spacing = np.diff(nodes)
    uniform = np.allclose(spacing, spacing[0], rtol=1e-12, atol=0.0)
    vals = np.empty((n, width))
    if uniform:
        # distinct stencils: by offset of the node inside its stencil
        pos = np.arange(n) - starts
        h = spacing[0]
        for p in np.unique(pos):
            w = fornberg_weights(float(p) * h, np.arange(width) * h, deriv)[deriv]
            vals[pos == p] = w
    else:
        for i in range(n):
            vals[i] = fornberg_weights(nodes[i], nodes[cols[i]], deriv)[deriv]
    rows = np.repeat(np.arange(n), width)
    return sp.csr_matrix((vals.ravel(), (rows, cols.ravel())), shape=(n, n))


def sigma_levels(levels: int, stretching: str = "sine") -> np.ndarray:
    """σ levels from 0 (bed) to 1 (surface), ``levels`` points.

    ``"sine"``: σ_j = sin(π/2 · j/(levels−1)), clustered at the surface
    (Engsig-Karup et al. 2009); ``"uniform"``: equispaced.
    """
    if levels < 3:
        raise ValueError("need at least 3 σ levels")
    s = np.linspace(0.0, 1.0, levels)
    if stretching == "sine":
        out = np.sin(0.5 * np.pi * s)
        out[-1] = 1.0
        return out
    if stretching == "uniform":
        return s
    raise ValueError(f"unknown σ stretching {stretching!r}")


def depth_profile(x: np.ndarray, depth: float | None, bathymetry) -> np.ndarray:
    """Still-water depth h(x) (m) at ``x``: flat ``depth`` or the piecewise linear
    ``bathymetry`` [[x, depth], ...] (held constant beyond its end points)."""
    x = np.asarray(x, dtype=float)
    if bathymetry is not None:
        b = np.asarray(bathymetry, dtype=float)
        if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 2:
            raise ValueError("bathymetry must be [[x, depth], ...] with at least two points")
        if np.any(np.diff(b[:, 0]) <= 0):
            raise ValueError("bathymetry x must increase strictly")
        if np.any(b[:, 1] <= 0):
            raise ValueError("bathymetry depths must be > 0")
        return np.interp(x, b[:, 0], b[:, 1])
    if depth is None or depth <= 0:
        raise ValueError("give a positive depth or a bathymetry")
    return np.full_like(x, float(depth))


def lagrange_weights(xq: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Lagrange interpolation weights, vectorised over query points.

    ``xq`` shape (M,), ``nodes`` shape (M, p) (each query's own p nodes);
    returns (M, p) weights with Σ_m w[:, m] f(nodes[:, m]) ≈ f(xq), exact for
    polynomials of degree p − 1.
    """
    xq = np.asarray(xq, dtype=float)[:, None]
    p = nodes.shape[1]
    w = np.ones_like(nodes)
    for m in range(p):
        for n in range(p):
            if n != m:
                w[:, m] *= (xq[:, 0] - nodes[:, n]) / (nodes[:, m] - nodes[:, n])
    return w
