"""The σ-transformed Laplace problem of the far field and its sparse operator.

With σ = (z + h(x))/(η(x) + h(x)) and d = η + h (m), Laplace's equation for
the potential φ(x, σ) (m²/s) reads (Engsig-Karup, Bingham & Lindberg 2009,
J. Comput. Phys. 228, eq. 13 in 2D)

    φ_xx + 2 σ_x φ_xσ + (σ_x² + σ_z²) φ_σσ + σ_xx φ_σ = 0,

    σ_x  = (h_x − σ d_x)/d,   σ_z = 1/d,   σ_xx = (h_xx − σ d_xx − 2 σ_x d_x)/d,

with φ = Φ̃ at σ = 1, the sloping-bed condition h_x φ_X + φ_Z = 0 at σ = 0,
i.e. h_x φ_x + (1 + h_x²)/d · φ_σ = 0, and φ_X = 0 at the end walls (X, Z
physical derivatives).  Two wall closures: ``"mirror"`` (default) keeps the
Laplace equation at the wall nodes with centred stencils on the even image
extension (symmetric ghost points: φ_x = 0 and η_x = 0 hold by symmetry,
exact at a vertical wall over a bed that is flat near it); ``"onesided"``
replaces the wall column by φ_x + σ_x φ_σ = 0 with one-sided stencils.  The
one-sided closure was measured to give an O(1) relative error of w̃ at the
wall node at 12 points per wavelength (order 2: 19, order 4: −1.2) and
spoils the standing-wave convergence of order 2; the mirror closure keeps
the interior order up to the wall.  The surface vertical velocity is
w̃ = φ_σ/d at σ = 1; inside, u = φ_x + σ_x φ_σ and w = φ_σ/d.

Assembly without loops over grid points: every row of the operator is a
row-scaled combination of six constant Kronecker matrices (identity, D_x,
D_xx, D_σ, D_σσ, D_x⊗D_σ) that all live on one common sparsity pattern
(the mixed stencil contains the others because each 1D stencil contains its
centre).  Their values on that pattern are stored once, so assembling the
operator for a new η is ``data = Σ_k c_k[row] · K_k`` — a few vector
operations over the non-zeros.  Unknowns are ordered σ fastest
(index = i·Nz + j), which keeps the bandwidth ~ order·Nz.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .grid import fd_matrix_1d

__all__ = ["SigmaLaplace"]


class SigmaLaplace:
    """Sparse σ-transformed Laplace operator on an (Nx × Nz) grid.

    Parameters
    ----------
    x : (Nx,) grid x (m), uniform.
    sigma : (Nz,) σ levels, 0 (bed) … 1 (surface).
    h : (Nx,) still-water depth at x (m).
    order : finite-difference order (2, 4, 6).
    periodic : periodic in x (no walls); ``length`` is then the period (m).
    """

    def __init__(self, x: np.ndarray, sigma: np.ndarray, h: np.ndarray, order: int,
                 periodic: bool = False, length: float | None = None, wall_closure: str = "mirror"):
        self.x = np.asarray(x, float)
        self.sigma = np.asarray(sigma, float)
        self.h = np.asarray(h, float)
        self.nx, self.nz = self.x.size, self.sigma.size
        self.n = self.nx * self.nz
        self.order = order
        self.periodic = periodic
        if wall_closure not in ("mirror", "onesided"):
            raise ValueError("wall_closure must be 'mirror' or 'onesided'")
        self.wall_closure = wall_closure
        mirror = (not periodic) and wall_closure == "mirror"
        kw = dict(periodic=periodic, period=length, mirror=mirror)
        self.Dx = fd_matrix_1d(self.x, 1, order, **kw)
        self.Dxx = fd_matrix_1d(self.x, 2, order, **kw)
        self.Ds = fd_matrix_1d(self.sigma, 1, order)
        self.Dss = fd_matrix_1d(self.sigma, 2, order)
        self.Ds_top = self.Ds[-1].toarray().ravel()       # φ_σ at σ = 1
        self.DsT = self.Ds.T.tocsr()
        self._DsT_dense = self.Ds.T.toarray()
        self._Dx_walls = self.Dx[[0, self.nx - 1]].toarray()
        self._DssT_dense = self.Dss.T.toarray()
        self.hx = self.Dx @ self.h
        self.hxx = self.Dxx @ self.h

        Ix = sp.identity(self.nx, format="csr")
        Iz = sp.identity(self.nz, format="csr")
        mats = [sp.identity(self.n, format="csr"),
                sp.kron(self.Dx, Iz, format="csr"),
                sp.kron(self.Dxx, Iz, format="csr"),
                sp.kron(Ix, self.Ds, format="csr"),
                sp.kron(Ix, self.Dss, format="csr"),
                sp.kron(self.Dx, self.Ds, format="csr")]
        self.Kx, self.Ks = mats[1], mats[3]
        pat = sum(abs(m) for m in mats).tocsr()
        pat.sum_duplicates()
        pat.sort_indices()
        self._indptr = pat.indptr.copy()
        self._indices = pat.indices.copy()
        nnz = self._indices.size
        self._prow = np.repeat(np.arange(self.n), np.diff(self._indptr))
        keys = self._prow.astype(np.int64) * self.n + self._indices
        self._K = np.zeros((len(mats), nnz))
        for k, m in enumerate(mats):
            mc = m.tocoo()
            mk = mc.row.astype(np.int64) * self.n + mc.col
            pos = np.searchsorted(keys, mk)
            np.add.at(self._K[k], pos, mc.data)
        # row classes
        I, J = np.meshgrid(np.arange(self.nx), np.arange(self.nz), indexing="ij")
        surf = J == self.nz - 1
        if periodic or mirror:      # mirror: Laplace holds at the wall, Neumann by symmetry
            wall = np.zeros_like(surf)
        else:
            wall = ((I == 0) | (I == self.nx - 1)) & ~surf
        bed = (J == 0) & ~wall & ~surf
        interior = ~(surf | wall | bed)
        self.m_surf, self.m_wall, self.m_bed, self.m_int = (
            m.ravel().astype(float) for m in (surf, wall, bed, interior))
        self.surf_rows = np.flatnonzero(surf.ravel())
        self.S = np.broadcast_to(self.sigma[None, :], (self.nx, self.nz))

    # ------------------------------------------------------------------
    def geometry(self, eta: np.ndarray):
        """σ-mapping coefficients for surface ``eta`` (m): d, σ_x, σ_xx (Nx, Nz) arrays."""
        d = self.h + eta
        if np.any(d <= 0):
            raise FloatingPointError("far field: the surface touched the bed (η + h ≤ 0)")
        dx = self.hx + self.Dx @ eta
        dxx = self.hxx + self.Dxx @ eta
        S = self.S
        sx = (self.hx[:, None] - S * dx[:, None]) / d[:, None]
        sxx = (self.hxx[:, None] - S * dxx[:, None] - 2.0 * sx * dx[:, None]) / d[:, None]
        return d, sx, sxx

    def assemble(self, eta: np.ndarray) -> sp.csr_matrix:
        """The operator for surface ``eta`` (m) as CSR (rows: interior Laplace,
        bed Neumann, wall Neumann, surface Dirichlet identity)."""
        d, sx, sxx = self.geometry(eta)
        dd = np.broadcast_to(d[:, None], (self.nx, self.nz))
        hx = np.broadcast_to(self.hx[:, None], (self.nx, self.nz))
        sx, sxx, dd, hx = sx.ravel(), sxx.ravel(), dd.ravel(), hx.ravel()
        mi, mb, mw = self.m_int, self.m_bed, self.m_wall
        coef = [self.m_surf,
                mb * hx + mw,
                mi,
                mi * sxx + mb * (1.0 + hx * hx) / dd + mw * sx,
                mi * (sx * sx + 1.0 / (dd * dd)),
                mi * 2.0 * sx]
        pr = self._prow
        data = coef[0][pr] * self._K[0]
        for c, K in zip(coef[1:], self._K[1:]):
            data += c[pr] * K
        return sp.csr_matrix((data, self._indices, self._indptr), shape=(self.n, self.n))

    def applier(self, eta: np.ndarray):
        """Matrix-free x ↦ A(η) x (the same operator as :meth:`assemble`), built
        from the 1D derivative matrices: ~5 sparse (Nx × Nx)·(Nx × Nz) products."""
        d, sx, sxx = self.geometry(eta)
        nx, nz = self.nx, self.nz
        DsT = self._DsT_dense
        DssT = self._DssT_dense
        cpp = sx * sx + 1.0 / (d * d)[:, None]
        c2 = 2.0 * sx
        bed_c = (1.0 + self.hx * self.hx) / d
        hx = self.hx
        has_walls = bool(self.m_wall.any())
        Dx, Dxx = self.Dx, self.Dxx
        Dxw = self._Dx_walls

        def apply(v):
            P = v.reshape(nx, nz)
            Ps = P @ DsT
            out = Dxx @ P
            out += c2 * (Dx @ Ps)
            out += cpp * (P @ DssT)
            out += sxx * Ps
            Px0 = Dx @ P[:, 0]
            out[:, 0] = hx * Px0 + bed_c * Ps[:, 0]
            if has_walls:
                Pxw = Dxw @ P
                out[0, :] = Pxw[0] + sx[0] * Ps[0]
                out[-1, :] = Pxw[1] + sx[-1] * Ps[-1]
            out[:, -1] = P[:, -1]
            return out.ravel()

        return apply

    def rhs(self, phi_s: np.ndarray) -> np.ndarray:
        """Right-hand side: Φ̃ (m²/s) on the surface rows, zero elsewhere."""
        b = np.zeros(self.n)
        b[self.surf_rows] = phi_s
        return b

    # ------------------------------------------------------------------
    def w_surface(self, phi: np.ndarray, d: np.ndarray) -> np.ndarray:
        """w̃ = φ_σ/d at σ = 1 (m/s) from the solution ``phi`` (n,) and depth d (Nx,)."""
        return (phi.reshape(self.nx, self.nz) @ self.Ds_top) / d

    def velocity_field(self, phi: np.ndarray, eta: np.ndarray):
        """u = φ_x + σ_x φ_σ and w = φ_σ/d (m/s) at every grid node, (Nx, Nz) each."""
        P = phi.reshape(self.nx, self.nz)
        d, sx, _ = self.geometry(eta)
        Ps = np.asarray(P @ self.DsT)  # φ_σ[i, j] = Σ_j' Ds[j, j'] φ[i, j']
        Px = self.Dx @ P
        return Px + sx * Ps, Ps / d[:, None]


def gmres_solve(apply_A, b, x0, apply_M, rtol: float, maxiter: int = 40):
    """Right-preconditioned GMRES (Saad & Schultz 1986) without restart.

    Solves A x = b for ``apply_A`` (callable, x ↦ A x) with the preconditioner
    ``apply_M`` (callable, v ↦ M⁻¹ v) from the first guess ``x0``; stops when
    ‖b − A x‖ ≤ rtol·‖b‖ (the residual is exact: right preconditioning) or
    after ``maxiter`` iterations (then raises).  Modified Gram–Schmidt with
    Givens rotations.  Returns (x, iterations).
    """
    bnorm = np.linalg.norm(b)
    if bnorm == 0.0:
        return np.zeros_like(b), 0
    tol = rtol * bnorm
    r = b - apply_A(x0)
    beta = np.linalg.norm(r)
    if beta <= tol:
        return x0.copy(), 0
    m = maxiter
    V = np.empty((m + 1, b.size))
    Z = np.empty((m, b.size))
    H = np.zeros((m + 1, m))
    cs = np.zeros(m)
    sn = np.zeros(m)
    gvec = np.zeros(m + 1)
    gvec[0] = beta
    V[0] = r / beta
    for j in range(m):
        Z[j] = apply_M(V[j])
        w = apply_A(Z[j])
        for i in range(j + 1):
            H[i, j] = np.dot(w, V[i])
            w -= H[i, j] * V[i]
        H[j + 1, j] = np.linalg.norm(w)
        if H[j + 1, j] > 0:
            V[j + 1] = w / H[j + 1, j]
        for i in range(j):
            a, c = H[i, j], H[i + 1, j]
            H[i, j] = cs[i] * a + sn[i] * c
            H[i + 1, j] = -sn[i] * a + cs[i] * c
        a, c = H[j, j], H[j + 1, j]
        den = np.hypot(a, c)
        cs[j], sn[j] = a / den, c / den
        H[j, j] = den
        H[j + 1, j] = 0.0
        gvec[j + 1] = -sn[j] * gvec[j]
        gvec[j] = cs[j] * gvec[j]
        if abs(gvec[j + 1]) <= tol or H[j + 1, j] == 0.0 and j == m - 1:
            k = j + 1
            y = np.linalg.solve(np.triu(H[:k, :k]), gvec[:k])
            return x0 + y @ Z[:k], k
    raise RuntimeError(f"GMRES did not reach rtol={rtol:g} in {maxiter} iterations "
                       f"(residual {abs(gvec[m]) / bnorm:.2e})")
