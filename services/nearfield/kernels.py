"""Numba kernels of the near-field WCSPH solver.

One small documented function per equation (PySPH style), then the fused
kernels of a sub-step and ``run_steps``, which runs the whole sub-step
sequence (sort, two interaction passes, predictor, corrector, body motion,
dt reduction) up to ``t_end`` in one compiled call: no Python per sub-step.
Every kernel is compiled with ``cache=True``.

State layout (structure of arrays, float64 master state):

``F`` (NF, N) float rows      ``I`` (NI, N) int64 rows
  X, Z    position (m)           KIND   particle kind (FLUID, FIXED, LAYER, BODY, LOST)
  U, W    velocity (m/s)         GRP    layer index (LAYER) or body index (BODY)
  RHO     density (kg/m^3)       PID    original particle id
  P, C    pressure (Pa), sound speed (m/s)          CELL   neighbour cell (size h)
  IR      1/rho
  RX, RZ  reference coordinates: rest position (LAYER), body-frame offset (BODY)
  GX, GZ  boundary particles: the vector to the particle's ghost node, its mirror image
          across the wall (body frame for BODY); used by mDBC (``mdbc_density``)
  X0 .. RHO0  Symplectic start-of-step copies (not permuted by the sort)

``Q`` (N, NQ) float32: the pair loop's copy of each particle's u, w,
rho - rho0, 1/rho, p, c (one contiguous 32-byte record per neighbour;
positions are read from F in float64 so that r_ij is exact before it is
rounded to float32).  Written by the sort, the predictor (for the second
pass) and the corrector (for the next step's first pass).

``A`` (4, N): AX, AZ (m/s^2), DRHO (kg/m^3/s), VISC (max h-free viscous dt term, 1/s).

Neighbour search: a Verlet list (``build_list``) of the pairs within
2h + skin (skin 0.1 h by default), gathered from the 5 x 5 cells of size
cs = h + skin/2 around each particle, built after a sort and kept while no
particle can have drifted skin/2 from where it was built (``list_drift``);
both interaction passes of every step read it (``interact_list``), so the
sort and the candidate test (~80 candidates per particle for ~30
neighbours) are paid once per build instead of once and twice per step.
Measured (bench/nearfield_speed.py, 1 thread, 54 556 particles, CPU time):
54 ms/step for the 5 x 5 cell gather in both passes; 44 ms/step with the
list built at the start of every 10-step advance; 42 ms/step with the list
carried over and the masked distance test.  A piston-driven wave (4 m
flume, depth 0.5 m, dp 0.02 m, |u| up to 0.9 m/s) rebuilt every 23 steps.
The counting sort keys fluid particles first (block [0, nfl)) and boundary
particles after them (block [nfl, nact)), each block sorted by cell
(column-major); lost particles go to the end.  So fluid-fluid,
fluid-boundary and boundary-fluid pairs are separate loops with no kind
test inside, and boundary-boundary pairs are never visited.

The list is a half list: each fluid-fluid pair once (j > i), its terms
added to both particles (``interact_list``, race-free by two phases of
alternating two-column chunks, no atomics, every sum in one fixed order, so
1 and 2 threads agree bit for bit).  Measured against the full list (both
sides of every pair), in one process, 1 thread, 54 556 particles, CPU time
of one pass on a shared 2-core machine: 19.1-21.8 ms -> 14.0-15.9 ms
(half list, column-major cells; the scatter's viscous-dt max written as a
select, not a branch: 20.9 ms with the branch); 13.3 ms with list rows of
48 entries instead of 64; list build 11.3 -> 7.6 ms.

Units are SI; the model is 2D x-z with gravity along -z, so masses are per
unit width (kg/m) and densities kg/m^3.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# rows of F
X, Z, U, W, RHO, P, C, IR, RX, RZ, GX, GZ, X0, Z0, U0, W0, RHO0 = range(17)
NF = 17
NF_SORT = 12  # rows X..GZ travel with the counting sort
# rows of I
KIND, GRP, PID, CELL = range(4)
NI = 4
# columns of Q (float32 pair-loop copy)
QU, QW, QRD, QIR, QP, QC = range(6)
NQ = 8  # padded to 32 bytes
# rows of A
AX, AZ, DRHO, VISC = range(4)
# particle kinds
FLUID, FIXED, LAYER, BODY, LOST = 0, 1, 2, 3, 4
# fast-math flags without nnan/ninf (the corrector tests rho for nan)
FM = {'nsz', 'arcp', 'contract', 'afn', 'reassoc'}
# load balance: the list build and the boundary rows run NLANE interleaved lanes of
# BLK-particle blocks, the fluid rows NLANE lanes of interleaved two-column chunks
# (static prange over lanes), so each thread gets fluid and boundary alike
NLANE = 32
BLK = 64


# ---------------------------------------------------------------------------
# equations (one function each)
# ---------------------------------------------------------------------------
@njit(cache=True, fastmath=True)
def wendland_c2_w(r2, h):
    """Wendland C2 kernel in 2D (Wendland 1995; Dehnen & Aly 2012, table 1):

    W(q) = 7/(4 pi h^2) (1 - q/2)^4 (2q + 1),  q = r/h in [0, 2], support 2h.

    DualSPHysics' default kernel.  Guidance: h = 1.2*sqrt(2)*dp in 2D
    (coefh = 1.2) gives ~36 neighbours; fewer than ~20 makes it noisy.
    """
    q = math.sqrt(r2) / h
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    return 7.0 / (4.0 * math.pi * h * h) * t * t * t * t * (2.0 * q + 1.0)


@njit(cache=True, fastmath=True)
def wendland_c2_fac(r2, h):
    """Gradient factor F with grad_i W_ij = F * (r_i - r_j) for Wendland C2 2D:

    dW/dr = -5 q (1 - q/2)^3 * 7/(4 pi h^3)  =>  F = (dW/dr)/r = -35/(4 pi h^4) (1 - q/2)^3.
    """
    q = math.sqrt(r2) / h
    t = 1.0 - 0.5 * q
    return -35.0 / (4.0 * math.pi * h * h * h * h) * t * t * t


@njit(cache=True, fastmath=True)
def tait_pressure(rho, rho0, b, gamma):
    """Tait equation of state (Monaghan 1994; Batchelor 1967):

    P = B [ (rho/rho0)^gamma - 1 ],  B = c0^2 rho0 / gamma.

    gamma = 7 for water.  Guidance: choose c0 about 10x the largest expected
    flow speed (DualSPHysics: c0 = coefsound * sqrt(g * d_max), coefsound 10-20),
    which keeps density fluctuations below ~1 %.
    """
    r = rho / rho0
    if gamma == 7.0:
        r2 = r * r
        return b * (r2 * r2 * r2 * r - 1.0)
    return b * (r ** gamma - 1.0)


@njit(cache=True, fastmath=True)
def sound_speed(rho, rho0, c0, gamma):
    """Local sound speed of the Tait EOS: c = sqrt(dP/drho) = c0 (rho/rho0)^((gamma-1)/2)."""
    r = rho / rho0
    if gamma == 7.0:
        return c0 * r * r * r
    return c0 * r ** (0.5 * (gamma - 1.0))


@njit(cache=True, fastmath=True)
def monaghan_viscosity(dot_vr, r2, eta2, h, alpha, cbar, rhobar):
    """Artificial viscosity Pi_ij (Monaghan 1992, eq. 4.1; DualSPHysics eq. 5):

    Pi_ij = -alpha cbar mu_ij / rhobar  if v_ij . r_ij < 0, else 0,
    mu_ij = h v_ij . r_ij / (r_ij^2 + eta^2),  eta^2 = 0.01 h^2.

    alpha = 0.01 is DualSPHysics' wave-propagation default (0.1 for violent flows).
    """
    if dot_vr >= 0.0:
        return 0.0
    mu = h * dot_vr / (r2 + eta2)
    return -alpha * cbar * mu / rhobar


@njit(cache=True, fastmath=True)
def hydrostatic_density_difference(dz, ddtgz, rho0, inv_gamma):
    """rho^H_j - rho^H_i for dz = z_i - z_j (Fourtakas et al. 2019, eq. 13):

    rho^H_ij = rho0 [ (1 + rho0 g dz / B)^(1/gamma) - 1 ],  ddtgz = rho0 g / B.

    Evaluated as its 2nd-order Taylor series in x = ddtgz*dz (|x| < 1e-3 within
    a kernel support for coefsound >= 10, so the error is < 1e-10 rho0).
    """
    x = ddtgz * dz
    return rho0 * (inv_gamma * x + 0.5 * inv_gamma * (inv_gamma - 1.0) * x * x)


@njit(cache=True, fastmath=True)
def fourtakas_diffusion(rho_i, rho_j, drho_h, r2, eta2, dot_rgrad, vol_j, ddt_coef):
    """Density diffusion term D_i, one pair (Fourtakas et al. 2019, eq. 12):

    D_i = delta 2h c0 sum_j psi_ij (r_ji . grad_i W_ij) / (r^2 + eta^2) V_j,
    psi_ij = (rho_j - rho_i) - rho^H_ij   (dynamic density difference).

    ``ddt_coef`` = delta * 2h * c0 (DualSPHysics DDTkh*cs0; delta = 0.1).
    ``dot_rgrad`` = r_ij . grad_i W_ij (negative), so r_ji . grad_i W = -dot_rgrad.
    Fluid-fluid pairs only (DualSPHysics DensityDT=2).
    """
    return ddt_coef * ((rho_j - rho_i) - drho_h) * (-dot_rgrad) / (r2 + eta2) * vol_j


@njit(cache=True, fastmath=True)
def pressure_term(p_i, p_j, rho_i, rho_j):
    """Symmetric pressure gradient factor (DualSPHysics eq. 3, momentum):

    dv_i/dt = -sum_j m_j ((P_i + P_j)/(rho_i rho_j) + Pi_ij) grad_i W_ij + g.
    """
    return (p_i + p_j) / (rho_i * rho_j)


# ---------------------------------------------------------------------------
# cell-linked list: counting sort, physical reorder
# ---------------------------------------------------------------------------
@njit(parallel=True, cache=True)
def sort_by_cell(F, I, Q, gx0, gz0, inv_cs, ncx, ncz, rho0, cell_start, cursor, dest, fscr, iscr):
    """Cell of every particle (column-major, z fastest: c = ix ncz + iz), a
    stable counting sort on the key cell (fluid) / ncell + cell (boundary) /
    2 ncell (outside the grid or LOST), the physical reorder of rows X..RZ
    and KIND..CELL (X..GZ), and the float32 pair-loop copy ``Q``.  So fluid particles
    occupy [0, nfl) and boundary particles [nfl, nact), each by cell, and
    each column of five neighbouring cells is one contiguous index range of
    each block (in a flume, longer than deep, a short one: a fluid particle's
    neighbours lie within a few hundred indices of it).  Fluid outside the grid becomes LOST.  ``fscr`` (NF_SORT, N)
    and ``iscr`` (NI, N) are preallocated scratch.  Returns (nfl, nact)."""
    n = F.shape[1]
    ncell = ncx * ncz
    nkey = 2 * ncell + 1
    x = F[X]
    z = F[Z]
    kind = I[KIND]
    cell = I[CELL]
    for i in prange(n):
        c = ncell
        k = kind[i]
        if k != LOST:
            fx = (x[i] - gx0) * inv_cs
            fz = (z[i] - gz0) * inv_cs
            if fx >= 0.0 and fz >= 0.0 and fx < ncx and fz < ncz:
                c = int(fx) * ncz + int(fz)
            elif k == FLUID:
                kind[i] = LOST
        cell[i] = c
    for c in range(nkey + 1):
        cell_start[c] = 0
    for i in range(n):
        c = cell[i]
        if c == ncell:
            key = 2 * ncell
        elif kind[i] == FLUID:
            key = c
        else:
            key = ncell + c
        dest[i] = key
        cell_start[key + 1] += 1
    for c in range(nkey):
        cell_start[c + 1] += cell_start[c]
    for c in range(nkey + 1):
        cursor[c] = cell_start[c]
    for i in range(n):
        key = dest[i]
        dest[i] = cursor[key]
        cursor[key] += 1
    for i in prange(n):
        d = dest[i]
        for r in range(NF_SORT):
            fscr[r, d] = F[r, i]
        for r in range(NI):
            iscr[r, d] = I[r, i]
    for i in prange(n):
        for r in range(NF_SORT):
            F[r, i] = fscr[r, i]
        for r in range(NI):
            I[r, i] = iscr[r, i]
        _write_q(F, Q, i, rho0)
    return cell_start[ncell], cell_start[2 * ncell]


@njit(cache=True, inline="always")
def _write_q(F, Q, i, rho0):
    Q[i, QU] = F[U, i]
    Q[i, QW] = F[W, i]
    Q[i, QRD] = F[RHO, i] - rho0
    Q[i, QIR] = F[IR, i]
    Q[i, QP] = F[P, i]
    Q[i, QC] = F[C, i]


# ---------------------------------------------------------------------------
# the fused interaction pass: pair terms, neighbour list, the passes
# ---------------------------------------------------------------------------
@njit(cache=True, fastmath=True, inline="always")
def _pair_consts(h, alpha, ddtgz, rho0, inv_gamma, alpha_bound, ddt_coef):
    """float32 constants of the pair terms: eta^2, 1, 1/(2h), the Wendland C2 2D
    gradient factor, the two rho^H Taylor coefficients, alpha h (fluid-fluid and
    fluid-boundary), 2 rho0, 0, delta 2h c0."""
    f4 = np.float32
    return (f4(0.01 * h * h), f4(1.0), f4(0.5 / h), f4(-35.0 / (4.0 * math.pi * h * h * h * h)),
            f4(ddtgz * rho0 * inv_gamma), f4(0.5 * ddtgz * ddtgz * rho0 * inv_gamma * (inv_gamma - 1.0)),
            f4(alpha * h), f4(alpha_bound * h), f4(2.0 * rho0), f4(0.0), f4(ddt_coef))


@njit(cache=True, fastmath=True, inline="always")
def _pair_ff(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, uj, wj, rdj, irj, pj, cj, k, inside):
    """Fluid i, fluid j (r_ij = (dxd, dzd) in float64, r2d = |r_ij|^2):
    (m-free) contributions to drho_i/dt (continuity), D_i (Fourtakas diffusion,
    sign included), v_ij.r_ij/(r^2+eta^2) (viscous dt) and -dv_i/dt (the pressure
    and viscosity factor times r_ij), float32; ``k`` = :func:`_pair_consts`.
    Not ``inside`` (r2d outside [1e-18, 4h^2)): all contributions 0 (a select,
    not a branch: in the list pass ~10 % of the entries lie in the skin, at
    random, and the masked loop measured 19.1 against 20.0 ms for the branch)."""
    eta2, one, half_inv_h, kfac, ddt_a, ddt_b, alpha_h, _ab, rho0x2, zero, _ddt = k
    dx = np.float32(dxd)
    dz = np.float32(dzd)
    r2 = np.float32(r2d)
    t = one - half_inv_h * math.sqrt(r2)
    fac = kfac * t * t * t
    fac = fac if inside else zero
    dot_vr = (ui - uj) * dx + (wi - wj) * dz
    inv_r2e = one / (r2 + eta2)
    drh = (ddt_a + ddt_b * dz) * dz
    dd = ((rdj - rdi) - drh) * fac * r2 * inv_r2e * irj
    dvr = dot_vr * inv_r2e
    dvr = dvr if inside else zero
    pv = (pi + pj) * iri * irj
    if dot_vr < zero:
        pv -= alpha_h * (ci + cj) * dvr / (rho0x2 + rdi + rdj)
    pf = pv * fac
    return fac * dot_vr, dd, dvr, pf * dx, pf * dz


@njit(cache=True, fastmath=True, inline="always")
def _pair_fb(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, uj, wj, rdj, irj, pj, cj, k, inside):
    """Fluid i, boundary j: as :func:`_pair_ff` without diffusion and with
    alpha_bound."""
    eta2, one, half_inv_h, kfac, _a, _b, _ah, alpha_bh, rho0x2, zero, _ddt = k
    dx = np.float32(dxd)
    dz = np.float32(dzd)
    r2 = np.float32(r2d)
    t = one - half_inv_h * math.sqrt(r2)
    fac = kfac * t * t * t
    fac = fac if inside else zero
    dot_vr = (ui - uj) * dx + (wi - wj) * dz
    inv_r2e = one / (r2 + eta2)
    dvr = dot_vr * inv_r2e
    dvr = dvr if inside else zero
    pv = (pi + pj) * iri * irj
    if dot_vr < zero:
        pv -= alpha_bh * (ci + cj) * dvr / (rho0x2 + rdi + rdj)
    pf = pv * fac
    return fac * dot_vr, pf * dx, pf * dz, dvr


@njit(cache=True, fastmath=True, inline="always")
def _pair_bf(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, uj, wj, rdj, irj, pj, cj, k, body):
    """Boundary i, fluid j: continuity; for a BODY particle also the momentum
    terms (its share of the fluid's force), else 0."""
    eta2, one, half_inv_h, kfac, _a, _b, _ah, alpha_bh, rho0x2, zero, _ddt = k
    dx = np.float32(dxd)
    dz = np.float32(dzd)
    r2 = np.float32(r2d)
    t = one - half_inv_h * math.sqrt(r2)
    fac = kfac * t * t * t
    dot_vr = (ui - uj) * dx + (wi - wj) * dz
    pfx = zero
    pfz = zero
    if body:
        pv = (pi + pj) * iri * irj
        if dot_vr < zero:
            inv_r2e = one / (r2 + eta2)
            pv -= alpha_bh * (ci + cj) * dot_vr * inv_r2e / (rho0x2 + rdi + rdj)
        pf = pv * fac
        pfx = pf * dx
        pfz = pf * dz
    return fac * dot_vr, pfx, pfz


@njit(parallel=True, fastmath=True, cache=True, boundscheck=False, error_model="numpy")
def interact(F, I, Q, A, cell_start, ncx, ncz, nfl, nact, h, mass, alpha, ddt_coef, ddtgz,
             rho0, inv_gamma, gravity, alpha_bound):
    """One gather pass over the 5x5 neighbouring cells for every particle:
    continuity (DualSPHysics eq. 6, drho_i/dt = sum_j m_j v_ij .
    grad_i W_ij), density diffusion (Fourtakas 2019, fluid-fluid pairs),
    momentum with the symmetric pressure term and Monaghan viscosity, and
    the viscous time-step term max_j v_ij.r_ij/(r^2+eta^2).  Fluid particles
    interact with fluid and boundary particles; boundary particles (DBC,
    Crespo et al. 2007) only with fluid: their density evolves by continuity,
    and BODY particles also collect the fluid's force (for the rigid-body
    sum).  Fluid-boundary pairs use ``alpha_bound`` = alpha x DualSPHysics'
    ViscoBoundFactor in place of alpha.  Writes A; allocates nothing.

    The equations are those of the small functions above, written out with
    1/rho precomputed (:func:`_pair_ff`, :func:`_pair_fb`, :func:`_pair_bf`);
    r_ij is formed in float64 from F and rounded to float32, the pair terms
    are float32 (``Q``), and each particle's sums are accumulated in float64.
    Measured (still-water tank, 2 s): float32 accumulators let the density
    drift (deep pressure error 2.3 % against 1.6 % in float64); float64
    accumulators give the float64 result (1.6 %) at 10 % more time than
    float32 ones and 2.5x less than all-float64.

    The stepping uses :func:`interact_list` (the same pair terms over the half
    neighbour list, each fluid-fluid pair once); this cell pass, which
    evaluates every pair from both sides, is its fallback for a second pass
    whose positions have drifted beyond the list's skin (so it agrees with
    the list pass to float32 rounding, not bit for bit)."""
    x = F[X]
    z = F[Z]
    kind = I[KIND]
    cell = I[CELL]
    ncell = ncx * ncz
    h2x4 = 4.0 * h * h
    k = _pair_consts(h, alpha, ddtgz, rho0, inv_gamma, alpha_bound, ddt_coef)
    nblk = (nact + BLK - 1) // BLK
    for lane in prange(NLANE):
        for blk in range(lane, nblk, NLANE):
            for i in range(blk * BLK, min(nact, (blk + 1) * BLK)):
                ki = kind[i]
                xi = x[i]
                zi = z[i]
                ui = Q[i, QU]
                wi = Q[i, QW]
                rdi = Q[i, QRD]
                iri = Q[i, QIR]
                pi = Q[i, QP]
                ci = Q[i, QC]
                axi = 0.0
                azi = 0.0
                dri = 0.0
                ddi = 0.0
                visc = np.float32(0.0)
                ci_cell = cell[i]
                ix = ci_cell // ncz
                iz = ci_cell - ix * ncz
                jz0 = iz - 2 if iz > 1 else 0
                jz1 = iz + 2 if iz < ncz - 2 else ncz - 1
                jx0 = ix - 2 if ix > 1 else 0
                jx1 = ix + 2 if ix < ncx - 2 else ncx - 1
                if ki == FLUID:
                    for jx in range(jx0, jx1 + 1):
                        col = jx * ncz
                        for j in range(cell_start[col + jz0], cell_start[col + jz1 + 1]):
                            dxd = xi - x[j]
                            dzd = zi - z[j]
                            r2d = dxd * dxd + dzd * dzd
                            if r2d >= h2x4 or r2d < 1e-18:
                                continue
                            a, b, c, px, pz = _pair_ff(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, Q[j, QU], Q[j, QW],
                                                       Q[j, QRD], Q[j, QIR], Q[j, QP], Q[j, QC], k, True)
                            dri += a
                            ddi -= b
                            if c > visc:
                                visc = c
                            axi -= px
                            azi -= pz
                    for jx in range(jx0, jx1 + 1):
                        col = ncell + jx * ncz
                        for j in range(cell_start[col + jz0], cell_start[col + jz1 + 1]):
                            dxd = xi - x[j]
                            dzd = zi - z[j]
                            r2d = dxd * dxd + dzd * dzd
                            if r2d >= h2x4 or r2d < 1e-18:
                                continue
                            a, px, pz, c = _pair_fb(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, Q[j, QU], Q[j, QW],
                                                    Q[j, QRD], Q[j, QIR], Q[j, QP], Q[j, QC], k, True)
                            dri += a
                            if c > visc:
                                visc = c
                            axi -= px
                            azi -= pz
                else:
                    body = ki == BODY
                    for jx in range(jx0, jx1 + 1):
                        col = jx * ncz
                        for j in range(cell_start[col + jz0], cell_start[col + jz1 + 1]):
                            dxd = xi - x[j]
                            dzd = zi - z[j]
                            r2d = dxd * dxd + dzd * dzd
                            if r2d >= h2x4 or r2d < 1e-18:
                                continue
                            a, px, pz = _pair_bf(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, Q[j, QU], Q[j, QW],
                                                 Q[j, QRD], Q[j, QIR], Q[j, QP], Q[j, QC], k, body)
                            dri += a
                            axi -= px
                            azi -= pz
                A[AX, i] = mass * axi
                A[AZ, i] = mass * azi - (gravity if ki == FLUID else 0.0)
                A[DRHO, i] = mass * (dri + ddt_coef * ddi)
                A[VISC, i] = visc


# ---------------------------------------------------------------------------
# Verlet neighbour list (radius 2 cs = 2h + skin), reused while the drift allows
# ---------------------------------------------------------------------------
@njit(parallel=True, fastmath=True, cache=True, boundscheck=False)
def build_list(x, z, I, cell_start, ncx, ncz, nfl, nact, r2list, nbr, nnf, nn, ref, lmax):
    """Half neighbour list of every active particle at positions (x, z) from the
    5x5 cells of size cs (just after :func:`sort_by_cell`; a restored checkpoint
    rebuilds it from ``ref``), pairs within 2 cs (``r2list`` = (2 cs)^2), for
    the symmetric pass :func:`interact_list`: a fluid particle i (i < nfl) lists
    the fluid j > i (nbr[i, :nnf[i]]; in column-major cells they lie in its own
    column after it and the two columns to its right) and then every boundary
    neighbour (nbr[i, nnf[i]:nn[i]]); a boundary particle lists every fluid
    neighbour (nbr[i, :nnf[i]], nn[i] = nnf[i]).  So each fluid-fluid pair is
    listed once, each fluid-boundary pair from both sides, and no
    boundary-boundary pair.  ``ref`` (2, N) keeps the positions the list was
    built at.  A row holds nbr.shape[1] entries; the counts are the true ones,
    so the caller sees an overflow as a count beyond that.  ``lmax`` (NLANE,)
    is scratch.  Returns the largest count."""
    cell = I[CELL]
    ncell = ncx * ncz
    cap = nbr.shape[1]
    nblk = (nact + BLK - 1) // BLK
    for lane in prange(NLANE):
        m = 0
        for blk in range(lane, nblk, NLANE):
            for i in range(blk * BLK, min(nact, (blk + 1) * BLK)):
                xi = x[i]
                zi = z[i]
                ref[0, i] = xi
                ref[1, i] = zi
                ci_cell = cell[i]
                ix = ci_cell // ncz
                iz = ci_cell - ix * ncz
                jz0 = iz - 2 if iz > 1 else 0
                jz1 = iz + 2 if iz < ncz - 2 else ncz - 1
                jx0 = ix - 2 if ix > 1 else 0
                jx1 = ix + 2 if ix < ncx - 2 else ncx - 1
                fluid = i < nfl
                cnt = 0
                for jx in range(ix if fluid else jx0, jx1 + 1):
                    col = jx * ncz
                    j0 = cell_start[col + jz0]
                    if fluid and jx == ix:
                        j0 = i + 1
                    for j in range(j0, cell_start[col + jz1 + 1]):
                        dx = xi - x[j]
                        dz = zi - z[j]
                        if dx * dx + dz * dz < r2list:
                            if cnt < cap:
                                nbr[i, cnt] = j
                            cnt += 1
                nnf[i] = cnt
                if fluid:
                    for jx in range(jx0, jx1 + 1):
                        col = ncell + jx * ncz
                        for j in range(cell_start[col + jz0], cell_start[col + jz1 + 1]):
                            dx = xi - x[j]
                            dz = zi - z[j]
                            if dx * dx + dz * dz < r2list:
                                if cnt < cap:
                                    nbr[i, cnt] = j
                                cnt += 1
                nn[i] = cnt
                if cnt > m:
                    m = cnt
        lmax[lane] = m
    m = 0
    for lane in range(NLANE):
        if lmax[lane] > m:
            m = lmax[lane]
    return m


@njit(parallel=True, cache=True)
def refresh_q(F, Q, nact, rho0):
    """The float32 pair-loop copy ``Q`` of rows 0..nact (a call that starts on
    a valid neighbour list does not sort; the caller may have moved boundaries)."""
    for i in prange(nact):
        _write_q(F, Q, i, rho0)


@njit(cache=True, fastmath=True, inline="always")
def _pair_ff_sym(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, uj, wj, rdj, irj, pj, cj, k, inside):
    """Fluid i, fluid j, both sides of :func:`_pair_ff` at once (r_ji = -r_ij):
    the (m-free) density rates of i and of j (continuity plus delta 2h c0 times
    the diffusion term; the continuity and pressure-viscosity terms are
    symmetric, the diffusion term is not: rho^H_ji = -rho^H_ij + 2 ddt_b dz^2
    in the Taylor form), v_ij.r_ij/(r^2+eta^2) (the same for both) and the
    pressure-viscosity force times r_ij (-dv_i/dt, +dv_j/dt), float32."""
    eta2, one, half_inv_h, kfac, ddt_a, ddt_b, alpha_h, _ab, rho0x2, zero, ddt = k
    dx = np.float32(dxd)
    dz = np.float32(dzd)
    r2 = np.float32(r2d)
    t = one - half_inv_h * math.sqrt(r2)
    fac = kfac * t * t * t
    fac = fac if inside else zero
    dot_vr = (ui - uj) * dx + (wi - wj) * dz
    inv_r2e = one / (r2 + eta2)
    con = fac * dot_vr
    s = (rdj - rdi) - ddt_a * dz
    q = ddt_b * dz * dz
    gd = ddt * fac * r2 * inv_r2e
    dri = con - (s - q) * gd * irj
    drj = con + (s + q) * gd * iri
    dvr = dot_vr * inv_r2e
    dvr = dvr if inside else zero
    pv = (pi + pj) * iri * irj
    if dot_vr < zero:
        pv -= alpha_h * (ci + cj) * dvr / (rho0x2 + rdi + rdj)
    pf = pv * fac
    return dri, drj, dvr, pf * dx, pf * dz


@njit(cache=True, inline="always")
def _lane_first(lane):
    """The first task of a lane: the lane's bit-reversed number (NLANE a power
    of two), so that the lanes with one task more than the others (the first
    ntask mod NLANE of them) fall on every thread alike (static prange)."""
    r = 0
    b = 1
    while b < NLANE:
        r = 2 * r + (1 if lane & b else 0)
        b *= 2
    return r


@njit(cache=True, inline="always")
def _chunk(cell_start, g, ncx, ncz):
    """Fluid index range [lo, hi) of chunk g: the fluid in cell columns 2g, 2g + 1
    (empty for g < 0 or beyond the grid)."""
    if g < 0:
        return 0, 0
    c0 = min(2 * g, ncx) * ncz
    c1 = min(2 * g + 2, ncx) * ncz
    return cell_start[c0], cell_start[c1]


@njit(cache=True, fastmath=True, inline="always", boundscheck=False)
def _fluid_row(i, x, z, Q, A, nbr, nnf, nn, h2x4, k):
    """The pairs of fluid particle i in the half list: each fluid j > i once,
    its share added to A[:, j] at once (AX, AZ: the force times r_ij, DRHO: the
    density rate, VISC: the max), i's own sums added to A[:, i] after its row;
    the fluid-boundary pairs (i's side only: the boundary particle gathers its
    own in :func:`_boundary_row`).  A holds m-free sums until :func:`_finish`."""
    xi = x[i]
    zi = z[i]
    ui = Q[i, QU]
    wi = Q[i, QW]
    rdi = Q[i, QRD]
    iri = Q[i, QIR]
    pi = Q[i, QP]
    ci = Q[i, QC]
    axi = 0.0
    azi = 0.0
    dri = 0.0
    visc = np.float32(0.0)
    n1 = nnf[i]
    for q in range(n1):
        j = nbr[i, q]
        dxd = xi - x[j]
        dzd = zi - z[j]
        r2d = dxd * dxd + dzd * dzd
        inside = r2d < h2x4 and r2d >= 1e-18
        a, b, c, px, pz = _pair_ff_sym(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, Q[j, QU], Q[j, QW],
                                       Q[j, QRD], Q[j, QIR], Q[j, QP], Q[j, QC], k, inside)
        dri += a
        visc = c if c > visc else visc
        axi -= px
        azi -= pz
        A[AX, j] += px
        A[AZ, j] += pz
        A[DRHO, j] += b
        vj = A[VISC, j]
        A[VISC, j] = c if c > vj else vj
    for q in range(n1, nn[i]):
        j = nbr[i, q]
        dxd = xi - x[j]
        dzd = zi - z[j]
        r2d = dxd * dxd + dzd * dzd
        inside = r2d < h2x4 and r2d >= 1e-18
        a, px, pz, c = _pair_fb(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, Q[j, QU], Q[j, QW],
                                Q[j, QRD], Q[j, QIR], Q[j, QP], Q[j, QC], k, inside)
        dri += a
        visc = c if c > visc else visc
        axi -= px
        azi -= pz
    A[AX, i] += axi
    A[AZ, i] += azi
    A[DRHO, i] += dri
    if visc > A[VISC, i]:
        A[VISC, i] = visc


@njit(cache=True, fastmath=True, inline="always", boundscheck=False)
def _boundary_row(i, ki, x, z, Q, A, nbr, nnf, mass, h2x4, k):
    """Boundary particle i gathers its pairs with its fluid neighbours
    (:func:`_pair_bf`) and writes A[:, i]."""
    xi = x[i]
    zi = z[i]
    ui = Q[i, QU]
    wi = Q[i, QW]
    rdi = Q[i, QRD]
    iri = Q[i, QIR]
    pi = Q[i, QP]
    ci = Q[i, QC]
    axi = 0.0
    azi = 0.0
    dri = 0.0
    body = ki == BODY
    for q in range(nnf[i]):
        j = nbr[i, q]
        dxd = xi - x[j]
        dzd = zi - z[j]
        r2d = dxd * dxd + dzd * dzd
        if r2d >= h2x4 or r2d < 1e-18:
            continue
        a, px, pz = _pair_bf(dxd, dzd, r2d, ui, wi, rdi, iri, pi, ci, Q[j, QU], Q[j, QW],
                             Q[j, QRD], Q[j, QIR], Q[j, QP], Q[j, QC], k, body)
        dri += a
        axi -= px
        azi -= pz
    A[AX, i] = mass * axi
    A[AZ, i] = mass * azi
    A[DRHO, i] = mass * dri
    A[VISC, i] = 0.0


@njit(parallel=True, fastmath=True, cache=True, boundscheck=False, error_model="numpy")
def interact_list(F, I, Q, A, cell_start, ncx, ncz, nbr, nnf, nn, nfl, nact, h, mass, alpha,
                  ddt_coef, ddtgz, rho0, inv_gamma, gravity, alpha_bound):
    """:func:`interact` over the half neighbour list of :func:`build_list`, each
    fluid-fluid pair evaluated once and added to both particles (the same pair
    terms; valid while no particle has moved more than skin/2 from where the
    list was built, every pair within 2h is then in the list).

    Race-free scatter without atomics: the fluid block is cut into chunks of
    two cell columns (:func:`_chunk`); the pairs of a chunk's particles write
    only to that chunk and the next (j > i lies at most two columns to the
    right).  Phase 0 runs the even chunks (each first zeroes A over itself
    and the next), phase 1 the odd ones (each then scales its chunk and the
    next, now complete, by m and adds gravity: :func:`_finish`); the chunks
    of a phase write disjoint particles, so every particle's sum is taken in
    one fixed order whatever the thread count.  Boundary particles gather
    (:func:`_boundary_row`) in phase 0.  Chunks go to NLANE lanes
    (:func:`_lane_first`), a static prange over lanes.

    Measured: see the module docstring."""
    x = F[X]
    z = F[Z]
    kind = I[KIND]
    h2x4 = 4.0 * h * h
    k = _pair_consts(h, alpha, ddtgz, rho0, inv_gamma, alpha_bound, ddt_coef)
    nch = (ncx + 1) // 2
    nt0 = (nch + 1) // 2
    nt1 = nch // 2 + 1
    nbblk = (nact - nfl + BLK - 1) // BLK
    for lane in prange(NLANE):
        for m in range(_lane_first(lane), nt0, NLANE):
            lo, mid = _chunk(cell_start, 2 * m, ncx, ncz)
            _mid, hi = _chunk(cell_start, 2 * m + 1, ncx, ncz)
            for r in range(4):
                for i in range(lo, hi):
                    A[r, i] = 0.0
            for i in range(lo, mid):
                _fluid_row(i, x, z, Q, A, nbr, nnf, nn, h2x4, k)
        for blk in range(_lane_first(lane), nbblk, NLANE):
            for i in range(nfl + blk * BLK, min(nact, nfl + (blk + 1) * BLK)):
                _boundary_row(i, kind[i], x, z, Q, A, nbr, nnf, mass, h2x4, k)
    for lane in prange(NLANE):
        for m in range(_lane_first(lane), nt1, NLANE):
            lo, mid = _chunk(cell_start, 2 * m - 1, ncx, ncz)
            _mid, hi = _chunk(cell_start, 2 * m, ncx, ncz)
            for i in range(lo, mid):
                _fluid_row(i, x, z, Q, A, nbr, nnf, nn, h2x4, k)
            _finish(A, lo, hi, mass, gravity)


@njit(cache=True, inline="always")
def _finish(A, lo, hi, mass, gravity):
    """Fluid rows [lo, hi) of A from m-free sums to rates: times m, gravity."""
    for i in range(lo, hi):
        A[AX, i] = mass * A[AX, i]
        A[AZ, i] = mass * A[AZ, i] - gravity
        A[DRHO, i] = mass * A[DRHO, i]


@njit(parallel=True, cache=True)
def list_drift(F, I, ref, nfl, nact, hdt, gx0, gz0, inv_cs, ncx, ncz, bpos, bvel, red):
    """How far the list of :func:`build_list` is from going stale: the largest
    |r_i - ref_i| + 1.5 hdt s_i over active particles (m), s_i a bound on the
    speed of its coming half step (|v_i| for fluid and layers, |V| + |Omega|
    |r_i - X| for a body particle); 1.5 is margin (the predictor checks the half
    step exactly).  Flag (1) when some fluid particle is LOST (the corrector
    marks it; the next sort moves it out) or outside the grid (the sort makes
    it LOST): both need a sort.  Parallel over fixed chunks, then serial (max
    is exact: independent of the thread count).  ``red`` (nchunk, 3) scratch."""
    nch = red.shape[0]
    x = F[X]
    z = F[Z]
    u = F[U]
    w = F[W]
    kind = I[KIND]
    grp = I[GRP]
    for c in prange(nch):
        a0 = (nact * c) // nch
        a1 = (nact * (c + 1)) // nch
        emax = 0.0
        flag = 0.0
        for i in range(a0, a1):
            k = kind[i]
            dx = x[i] - ref[0, i]
            dz = z[i] - ref[1, i]
            if k == BODY:
                g = grp[i]
                s = (math.sqrt(bvel[g, 0] * bvel[g, 0] + bvel[g, 1] * bvel[g, 1])
                     + abs(bvel[g, 2]) * math.sqrt((x[i] - bpos[g, 0]) ** 2 + (z[i] - bpos[g, 1]) ** 2))
            else:
                s = math.sqrt(u[i] * u[i] + w[i] * w[i])
            e = math.sqrt(dx * dx + dz * dz) + 1.5 * hdt * s
            if e > emax:
                emax = e
            if i < nfl:
                if k == LOST:
                    flag = 1.0
                else:
                    fx = (x[i] - gx0) * inv_cs
                    fz = (z[i] - gz0) * inv_cs
                    if not (fx >= 0.0 and fz >= 0.0 and fx < ncx and fz < ncz):
                        flag = 1.0
        red[c, 0] = emax
        red[c, 1] = flag
    emax = 0.0
    flag = 0.0
    for c in range(nch):
        emax = max(emax, red[c, 0])
        flag = max(flag, red[c, 1])
    return emax, flag > 0.0


@njit(parallel=True, cache=True)
def reduce_step(F, I, A, nfl, nact, mass, bpos, bforce, red):
    """Reductions after an interaction pass: the largest fluid acceleration,
    viscous term and sound speed for the time-step (parallel over fixed
    chunks, then serial: max is exact, so the result does not depend on the
    thread count), and each body's force and moment, summed serially in
    particle order over the boundary block (floating formulation, Monaghan et
    al. 2003; Canelas et al. 2015): F_b = sum_k m_k a_k,
    M_b = sum_k (x_k - X)(m_k a_zk) - (z_k - Z)(m_k a_xk)
    (moment counter-clockwise positive in the x-right, z-up view).
    ``red`` (nchunk, 3) is scratch."""
    nch = red.shape[0]
    kind = I[KIND]
    for c in prange(nch):
        a0 = (nfl * c) // nch
        a1 = (nfl * (c + 1)) // nch
        amax2 = 0.0
        vmax = 0.0
        cmax = 0.0
        for i in range(a0, a1):
            if kind[i] == FLUID:
                a2 = A[AX, i] * A[AX, i] + A[AZ, i] * A[AZ, i]
                if a2 > amax2:
                    amax2 = a2
                if A[VISC, i] > vmax:
                    vmax = A[VISC, i]
                if F[C, i] > cmax:
                    cmax = F[C, i]
        red[c, 0] = amax2
        red[c, 1] = vmax
        red[c, 2] = cmax
    amax2 = 0.0
    vmax = 0.0
    cmax = 0.0
    for c in range(nch):
        amax2 = max(amax2, red[c, 0])
        vmax = max(vmax, red[c, 1])
        cmax = max(cmax, red[c, 2])
    nb = bforce.shape[0]
    if nb > 0:
        for b in range(nb):
            bforce[b, 0] = 0.0
            bforce[b, 1] = 0.0
            bforce[b, 2] = 0.0
        grp = I[GRP]
        for i in range(nfl, nact):
            if kind[i] == BODY:
                b = grp[i]
                fx = mass * A[AX, i]
                fz = mass * A[AZ, i]
                bforce[b, 0] += fx
                bforce[b, 1] += fz
                bforce[b, 2] += (F[X, i] - bpos[b, 0]) * fz - (F[Z, i] - bpos[b, 1]) * fx
    return math.sqrt(amax2), vmax, cmax


@njit(cache=True, fastmath=FM)
def _boundary_kinematics(F, i, k, g, layer_d, layer_v, bpos, bvel):
    """Prescribed motion of boundary particles: a LAYER particle sits at its
    rest position shifted by its layer's displacement and moves with the
    layer's velocity; a BODY particle follows its rigid body,
    x = X + R(theta) r_ref, v = V + Omega e_y' x (x - X)."""
    if k == LAYER:
        F[X, i] = F[RX, i] + layer_d[g]
        F[Z, i] = F[RZ, i]
        F[U, i] = layer_v[g]
        F[W, i] = 0.0
    elif k == BODY:
        ct = math.cos(bpos[g, 2])
        st = math.sin(bpos[g, 2])
        ox = ct * F[RX, i] - st * F[RZ, i]
        oz = st * F[RX, i] + ct * F[RZ, i]
        F[X, i] = bpos[g, 0] + ox
        F[Z, i] = bpos[g, 1] + oz
        F[U, i] = bvel[g, 0] - bvel[g, 2] * oz
        F[W, i] = bvel[g, 1] + bvel[g, 2] * ox


@njit(cache=True, fastmath=FM, inline="always")
def _eos_row(F, i, rho0, b, c0, gamma):
    F[P, i] = tait_pressure(F[RHO, i], rho0, b, gamma)
    F[C, i] = sound_speed(F[RHO, i], rho0, c0, gamma)
    F[IR, i] = 1.0 / F[RHO, i]


@njit(parallel=True, fastmath=FM, cache=True)
def eos(F, I, n, rho0, b, c0, gamma):
    """Pressure and sound speed of every particle from its density (Tait)."""
    for i in prange(n):
        _eos_row(F, i, rho0, b, c0, gamma)


@njit(parallel=True, fastmath=FM, cache=True)
def predictor(F, I, A, Q, nact, dt, rho0, b, c0, gamma, layer_d, layer_v, bpos, bvel, mdbc):
    """Symplectic predictor (DualSPHysics eq. 24; Leimkuhler 1996):
    r^{n+1/2} = r^n + dt/2 v^n,  v^{n+1/2} = v^n + dt/2 a^n,
    rho^{n+1/2} = rho^n + dt/2 (drho/dt)^n; boundary densities by the same
    update, floored at rho0 (DualSPHysics keeps boundary rho >= rho0), and
    boundary positions/velocities from their prescribed motion at t+dt/2
    (with ``mdbc`` the boundary densities are left alone: :func:`mdbc_density`
    sets them before each pass).  Refreshes ``Q`` for the second interaction pass."""
    hdt = 0.5 * dt
    kind = I[KIND]
    grp = I[GRP]
    for i in prange(nact):
        k = kind[i]
        F[RHO0, i] = F[RHO, i]
        if k == FLUID:
            F[X0, i] = F[X, i]
            F[Z0, i] = F[Z, i]
            F[U0, i] = F[U, i]
            F[W0, i] = F[W, i]
            F[X, i] += hdt * F[U, i]
            F[Z, i] += hdt * F[W, i]
            F[U, i] += hdt * A[AX, i]
            F[W, i] += hdt * A[AZ, i]
            F[RHO, i] += hdt * A[DRHO, i]
        elif k != LOST:
            if not mdbc:
                r = F[RHO, i] + hdt * A[DRHO, i]
                F[RHO, i] = r if r > rho0 else rho0
            _boundary_kinematics(F, i, k, grp[i], layer_d, layer_v, bpos, bvel)
        _eos_row(F, i, rho0, b, c0, gamma)
        _write_q(F, Q, i, rho0)


# relaxation toward a target velocity field: rows of ``rlx`` (one per zone end)
R_ON, R_XIN, R_XEDGE, R_RATE, R_GX0, R_GDX, R_GZ0, R_GDZ = range(8)
NRLX = 8


@njit(fastmath=FM, cache=True)
def _grid_bilinear(G, r, s, gx0, gdx, gz0, gdz, px, pz):
    """Bilinear (u, w) at (px, pz) of target grid r, linear in time between G[r, 0:2] (start)
    and G[r, 2:4] (end) at fraction s; clamped to the grid."""
    nz = G.shape[2]
    nx = G.shape[3]
    fx = (px - gx0) / gdx
    fz = (pz - gz0) / gdz
    if fx < 0.0:
        fx = 0.0
    if fx > nx - 1.0:
        fx = nx - 1.0
    if fz < 0.0:
        fz = 0.0
    if fz > nz - 1.0:
        fz = nz - 1.0
    ix = int(fx)
    iz = int(fz)
    if ix > nx - 2:
        ix = nx - 2
    if iz > nz - 2:
        iz = nz - 2
    ax = fx - ix
    az = fz - iz
    out_u = 0.0
    out_w = 0.0
    for c in range(4):  # u start, w start, u end, w end
        wk = (1.0 - s) if c < 2 else s
        v = wk * ((1.0 - az) * ((1.0 - ax) * G[r, c, iz, ix] + ax * G[r, c, iz, ix + 1])
                  + az * ((1.0 - ax) * G[r, c, iz + 1, ix] + ax * G[r, c, iz + 1, ix + 1]))
        if c % 2 == 0:
            out_u += v
        else:
            out_w += v
    return out_u, out_w


@njit(parallel=True, fastmath=FM, cache=True)
def corrector(F, I, A, Q, nact, dt, rho0, b, c0, gamma, layer_d, layer_v, bpos, bvel,
              damping, rho_min, rho_max, rlx, rgrid, s_rel, mdbc):
    """Symplectic corrector (DualSPHysics eqs. 25-26):
    v^{n+1} = v^n + dt a^{n+1/2},  r^{n+1} = r^n + dt (v^n + v^{n+1})/2,
    rho^{n+1} = rho^n (2 - eps)/(2 + eps),  eps = -(drho/dt / rho)^{n+1/2} dt.

    Damping zones (rows of ``damping``: x_start, x_end, redumax 1/s), after
    DualSPHysics' damping: inside a zone the new velocity is multiplied by
    1 - dt redumax f^2, f = (x - x_start)/(x_end - x_start) in [0, 1] (x_end may
    be smaller than x_start: the damping then grows towards smaller x).
    Fluid with rho outside [rho_min, rho_max] becomes LOST (DualSPHysics RhopOut).

    Relaxation zones (rows of ``rlx``, targets in ``rgrid``; :meth:`NearField.advance`):
    between x_in and x_edge the new velocity is pulled toward the target field,
    v <- v + min(1, dt rate f^2) (v_target - v), f = (x - x_in)/(x_edge - x_in) in [0, 1],
    v_target bilinear in (x, z) on the grid and linear in time (``s_rel`` = the fraction of
    the coupling interval at the end of this sub-step).  Refreshes ``Q`` for the
    next step's first pass (a step that reuses the neighbour list does not sort)."""
    hdt = 0.5 * dt
    kind = I[KIND]
    grp = I[GRP]
    nd = damping.shape[0]
    nr = rlx.shape[0]
    for i in prange(nact):
        k = kind[i]
        if k == FLUID:
            eps = -A[DRHO, i] / F[RHO, i] * dt
            rn = F[RHO0, i] * (2.0 - eps) / (2.0 + eps)
            un = F[U0, i] + dt * A[AX, i]
            wn = F[W0, i] + dt * A[AZ, i]
            for d in range(nd):
                xa = damping[d, 0]
                xb = damping[d, 1]
                f = (F[X, i] - xa) / (xb - xa)
                if f > 0.0:
                    if f > 1.0:
                        f = 1.0
                    red = 1.0 - dt * damping[d, 2] * f * f
                    if red < 0.0:
                        red = 0.0
                    un *= red
                    wn *= red
            for r in range(nr):
                if rlx[r, R_ON] == 0.0:
                    continue
                f = (F[X, i] - rlx[r, R_XIN]) / (rlx[r, R_XEDGE] - rlx[r, R_XIN])
                if f > 0.0:
                    if f > 1.0:
                        f = 1.0
                    cr = dt * rlx[r, R_RATE] * f * f
                    if cr > 1.0:
                        cr = 1.0
                    ut, wt = _grid_bilinear(rgrid, r, s_rel, rlx[r, R_GX0], rlx[r, R_GDX], rlx[r, R_GZ0],
                                            rlx[r, R_GDZ], F[X, i], F[Z, i])
                    un += cr * (ut - un)
                    wn += cr * (wt - wn)
            F[X, i] = F[X0, i] + hdt * (un + F[U0, i])
            F[Z, i] = F[Z0, i] + hdt * (wn + F[W0, i])
            F[U, i] = un
            F[W, i] = wn
            F[RHO, i] = rn
            if rn < rho_min or rn > rho_max or rn != rn:
                kind[i] = LOST
                F[U, i] = 0.0
                F[W, i] = 0.0
                F[RHO, i] = rho0
        elif k != LOST:
            if not mdbc:
                r = F[RHO0, i] + dt * A[DRHO, i]
                F[RHO, i] = r if r > rho0 else rho0
            _boundary_kinematics(F, i, k, grp[i], layer_d, layer_v, bpos, bvel)
        _eos_row(F, i, rho0, b, c0, gamma)
        _write_q(F, Q, i, rho0)


@njit(parallel=True, cache=True)
def set_boundaries(F, I, n, layer_d, layer_v, bpos, bvel):
    """Place every LAYER and BODY particle on its prescribed motion."""
    kind = I[KIND]
    grp = I[GRP]
    for i in prange(n):
        k = kind[i]
        if k == LAYER or k == BODY:
            _boundary_kinematics(F, i, k, grp[i], layer_d, layer_v, bpos, bvel)


@njit(cache=True, inline="always")
def _window5(px, pz, gx0, gz0, inv_cs, ncx, ncz):
    """The 5 x 5 cells around the point (px, pz), clipped to the grid, as column range
    [jx0, jx1] and row range [jz0, jz1]; an empty column range (1, 0) when the point is
    off the grid."""
    fx = (px - gx0) * inv_cs
    fz = (pz - gz0) * inv_cs
    if not (fx >= 0.0 and fz >= 0.0 and fx < ncx and fz < ncz):
        return 1, 0, 0, 0
    ix = int(fx)
    iz = int(fz)
    jz0 = iz - 2 if iz > 1 else 0
    jz1 = iz + 2 if iz < ncz - 2 else ncz - 1
    jx0 = ix - 2 if ix > 1 else 0
    jx1 = ix + 2 if ix < ncx - 2 else ncx - 1
    return jx0, jx1, jz0, jz1


# determinant below which the ghost node's corrected interpolation falls back to Shepard
MDBC_DET_MIN = 1e-3


@njit(parallel=True, fastmath=FM, cache=True)
def mdbc_density(F, I, Q, cell_start, ncx, ncz, nfl, nact, par, bpos, nnf, skip_dry):
    """Modified dynamic boundary conditions (mDBC; English et al. 2022, Comput.
    Part. Mech. 9, 1-15; DualSPHysics 5): the density of each boundary
    particle b is extrapolated from the fluid at its ghost node g = x_b + G_b,
    its mirror image across the wall (rows GX, GZ; body frame for BODY),
    instead of evolving by continuity as in DBC.

    At g, the first-order corrected SPH interpolation (Liu & Liu 2006) fits
    rho_j = rho_g + (x_j - x_g) . grad rho_g over the fluid neighbours j:
    sum_j V_j [W, grad W]^T [1, (x_j - x_g)^T] [rho_g, grad rho_g] = sum_j V_j rho_j [W, grad W],
    V_j = m / rho_j; then rho_b = rho_g + (x_b - x_g) . grad rho_g.  Where the
    3 x 3 moment matrix is near singular (|det| < MDBC_DET_MIN, a truncated
    support: the free surface, a corner) rho_b = Shepard's rho_g; with no fluid
    within 2h of g, rho_b = rho0.  As for DBC, rho_b is kept >= rho0 (no
    suction from a wall), and p, c, 1/rho and ``Q`` follow from it.

    Guidance: the wall then holds the fluid at the interface, dp/2 beyond its
    outer particles, at the pressure the fluid has there (DBC's gap of ~1.5 dp
    and its pressure noise go); the fluid's neighbours are gathered from the
    5 x 5 cells of the last sort, which cover 2h around g while no particle has
    drifted skin/2 (the neighbour list's own rule).  With ``skip_dry`` (the
    neighbour list is valid) a boundary particle with no fluid in its list row
    (``nnf``: none within 2h + skin when the list was built, so none within 2h
    now) is not interpolated: it touches no fluid, and gets rho0."""
    h = par[P_H]
    mass = par[P_MASS]
    rho0 = par[P_RHO0]
    bb = par[P_B]
    c0 = par[P_C0]
    gamma = par[P_GAMMA]
    gx0 = par[P_GX0]
    gz0 = par[P_GZ0]
    inv_cs = par[P_INVCS]
    h2x4 = 4.0 * h * h
    kind = I[KIND]
    grp = I[GRP]
    for i in prange(nfl, nact):
        k = kind[i]
        if k == LOST or k == FLUID:
            continue
        if skip_dry and nnf[i] == 0:
            F[RHO, i] = rho0
            _eos_row(F, i, rho0, bb, c0, gamma)
            _write_q(F, Q, i, rho0)
            continue
        vx = F[GX, i]
        vz = F[GZ, i]
        if k == BODY:
            ct = math.cos(bpos[grp[i], 2])
            st = math.sin(bpos[grp[i], 2])
            vx, vz = ct * vx - st * vz, st * vx + ct * vz
        xg = F[X, i] + vx
        zg = F[Z, i] + vz
        m00 = m01 = m02 = m10 = m11 = m12 = m20 = m21 = m22 = 0.0
        r0 = r1 = r2s = 0.0
        jx0, jx1, jz0, jz1 = _window5(xg, zg, gx0, gz0, inv_cs, ncx, ncz)
        for jx in range(jx0, jx1 + 1):
            for j in range(cell_start[jx * ncz + jz0], cell_start[jx * ncz + jz1 + 1]):
                if kind[j] != FLUID:
                    continue
                dx = F[X, j] - xg
                dz = F[Z, j] - zg
                rr = dx * dx + dz * dz
                if rr >= h2x4:
                    continue
                v = mass / F[RHO, j]
                w = v * wendland_c2_w(rr, h)
                gf = -v * wendland_c2_fac(rr, h)  # grad_g W = -fac (x_j - x_g): this is its negative
                ax = gf * dx
                az = gf * dz
                rj = F[RHO, j]
                m00 += w
                m01 += dx * w
                m02 += dz * w
                m10 += ax
                m11 += dx * ax
                m12 += dz * ax
                m20 += az
                m21 += dx * az
                m22 += dz * az
                r0 += rj * w
                r1 += rj * ax
                r2s += rj * az
        rb = rho0
        if m00 > 0.0:
            det = (m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20)
                   + m02 * (m10 * m21 - m11 * m20))
            if abs(det) >= MDBC_DET_MIN:
                # Cramer's rule for [rho_g, d rho/dx, d rho/dz]
                rg = (r0 * (m11 * m22 - m12 * m21) - m01 * (r1 * m22 - m12 * r2s)
                      + m02 * (r1 * m21 - m11 * r2s)) / det
                gxr = (m00 * (r1 * m22 - m12 * r2s) - r0 * (m10 * m22 - m12 * m20)
                       + m02 * (m10 * r2s - r1 * m20)) / det
                gzr = (m00 * (m11 * r2s - r1 * m21) - m01 * (m10 * r2s - r1 * m20)
                       + r0 * (m10 * m21 - m11 * m20)) / det
                rb = rg - vx * gxr - vz * gzr
            else:
                rb = r0 / m00
        F[RHO, i] = rb if rb > rho0 else rho0
        _eos_row(F, i, rho0, bb, c0, gamma)
        _write_q(F, Q, i, rho0)


# ---------------------------------------------------------------------------
# the whole sub-step loop
# ---------------------------------------------------------------------------
# par: the physical constants, in this order (P_SKIN: the neighbour list's skin, m)
(P_H, P_MASS, P_ALPHA, P_DDT, P_DDTGZ, P_RHO0, P_INVG, P_G, P_B, P_C0, P_GAMMA, P_CFL,
 P_RHOMIN, P_RHOMAX, P_GX0, P_GZ0, P_INVCS, P_ALPHAB, P_SKIN, P_MDBC) = range(20)
NPAR = 20
# tt: times, in and out; counters out: list builds (each with a sort), second
# passes that fell back to the cell pass, the list row length an overflow needs;
# T_LIST, in and out: 1 while the neighbour list fits the particle order and the
# last list_drift (0: build one with a sort at the next step)
T_START, T_NOW, T_END, T_DTNEXT, T_DTLAST, T_NBUILD, T_NFALL, T_NEED, T_LIST = range(9)
NTT = 9


@njit(cache=True)
def _interact_dt(F, I, Q, A, cell_start, ncx, ncz, nbr, nnf, nn, use_list, nfl, nact, par,
                 bpos, bforce, red):
    """Interaction pass (over the neighbour list, or the cells when not
    ``use_list``), reductions and the DualSPHysics DtVariable step
    CFL min(dt_f, dt_cv), dt_f = sqrt(h/|a|max), dt_cv = h/(c_max + h visc_max)."""
    h = par[P_H]
    if use_list:
        interact_list(F, I, Q, A, cell_start, ncx, ncz, nbr, nnf, nn, nfl, nact, h, par[P_MASS],
                      par[P_ALPHA], par[P_DDT], par[P_DDTGZ], par[P_RHO0], par[P_INVG], par[P_G], par[P_ALPHAB])
    else:
        interact(F, I, Q, A, cell_start, ncx, ncz, nfl, nact, h, par[P_MASS], par[P_ALPHA],
                 par[P_DDT], par[P_DDTGZ], par[P_RHO0], par[P_INVG], par[P_G], par[P_ALPHAB])
    amax, vmax, cmax = reduce_step(F, I, A, nfl, nact, par[P_MASS], bpos, bforce, red)
    dtf = math.sqrt(h / amax) if amax > 0 else math.inf
    cmax = max(cmax, par[P_C0])
    dtcv = h / (cmax + h * vmax)
    return par[P_CFL] * min(dtf, dtcv)


@njit(cache=True)
def _body_acc(bforce, bmass, binertia, bdof, g, acc):
    """Rigid-body accelerations (surge, heave, pitch) from the fluid force
    plus gravity, restricted to each body's dof: a = F/M + g, alpha = M_y/I."""
    for b in range(bforce.shape[0]):
        acc[b, 0] = bforce[b, 0] / bmass[b] * bdof[b, 0]
        acc[b, 1] = (bforce[b, 1] / bmass[b] - g) * bdof[b, 1]
        acc[b, 2] = bforce[b, 2] / binertia[b] * bdof[b, 2]


@njit(cache=True)
def run_steps(F, I, A, Q, cell_start, cursor, dest, fscr, iscr, red, ncx, ncz, par, tt,
              d0, d1, lv, ld, ldh, bpos, bvel, bforce, bpos0, bvel0, bacc, bmass, binertia,
              bdof, damping, rlx, rgrid, nbr, nnf, nn, ref, lmax, nfl_in, nact_in):
    """Symplectic sub-steps (DualSPHysics ComputeStep_Sym) from tt[T_NOW] to
    exactly tt[T_END], with variable dt: a step never exceeds the remaining
    time, one longer than half of it is halved, the last one lands on t_end.
    Layer l sits at d0[l] + lv[l] (t - tt[T_START]) (``ld`` holds the
    displacement of the last corrector, ``ldh`` is scratch).  Rigid bodies
    follow the same predictor-corrector on their summed force.

    Neighbours: a Verlet list (:func:`build_list`, radius 2 cs = 2h + skin,
    cells of size cs = h + skin/2) built after a sort when tt[T_LIST] is 0 and
    whenever a step would let some particle drift more than skin/2 from where
    the list was built (:func:`list_drift`, which also asks for a sort when
    fluid is LOST or leaves the grid; it measures the drift from the list's own
    positions, so it also sees what the caller moved between calls); both
    passes of every step use it, and it carries over to the next call.  The
    predictor's half-step positions are checked exactly:
    beyond skin/2 (not seen in the tests; the check's 1.5 margin is there to
    avoid it) the second pass falls back to the cell pass and the next step
    rebuilds.  A list row too short for some particle stops the call at the
    start of that step with tt[T_NEED] = the length needed (the caller grows
    the list and calls again; the state is that of an ordinary step start).

    ``nfl_in``, ``nact_in``: the blocks of the last sort (used while the list
    carries over).  Updates tt (T_NOW, T_DTNEXT, T_DTLAST, T_LIST, and adds to
    the counters); returns (sub-steps, nfl, nact)."""
    t0 = tt[T_START]
    t = tt[T_NOW]
    t_end = tt[T_END]
    dt_next = tt[T_DTNEXT]
    dt_last = tt[T_DTLAST]
    rho0 = par[P_RHO0]
    bb = par[P_B]
    c0 = par[P_C0]
    gamma = par[P_GAMMA]
    g = par[P_G]
    gx0 = par[P_GX0]
    gz0 = par[P_GZ0]
    inv_cs = par[P_INVCS]
    r2list = 4.0 / (inv_cs * inv_cs)
    half_skin = 0.5 * par[P_SKIN]
    mdbc = par[P_MDBC] != 0.0
    nb = bpos.shape[0]
    nl = ld.shape[0]
    tol = 1e-12 * max(1.0, abs(t_end))
    n = 0
    nfl = 0
    nact = 0
    nbuild = 0
    nfall = 0
    tt[T_NEED] = 0.0
    fresh = tt[T_LIST] == 0.0
    if not fresh:
        refresh_q(F, Q, nact_in, rho0)
        nfl = nfl_in
        nact = nact_in
    while True:
        rem = t_end - t
        if rem <= tol:
            break
        dt = dt_next
        last = False
        if dt >= rem:
            dt = rem
            last = True
        elif dt > 0.5 * rem:
            dt = 0.5 * rem
        th = t + 0.5 * dt
        for l in range(nl):
            ldh[l] = d0[l] + lv[l] * (th - t0)
        if not fresh:
            e, flag = list_drift(F, I, ref, nfl, nact, 0.5 * dt, gx0, gz0, inv_cs, ncx, ncz,
                                 bpos, bvel, red)
            fresh = flag or e >= half_skin
        if fresh:
            nfl, nact = sort_by_cell(F, I, Q, gx0, gz0, inv_cs, ncx, ncz, rho0,
                                     cell_start, cursor, dest, fscr, iscr)
            m = build_list(F[X], F[Z], I, cell_start, ncx, ncz, nfl, nact, r2list, nbr, nnf, nn,
                           ref, lmax)
            nbuild += 1
            if m > nbr.shape[1]:
                tt[T_NEED] = m
                break
            fresh = False
        if mdbc:
            mdbc_density(F, I, Q, cell_start, ncx, ncz, nfl, nact, par, bpos, nnf, True)
        dtp = _interact_dt(F, I, Q, A, cell_start, ncx, ncz, nbr, nnf, nn, True, nfl, nact, par,
                           bpos, bforce, red)
        if nb > 0:
            _body_acc(bforce, bmass, binertia, bdof, g, bacc)
            for b in range(nb):
                for k in range(3):
                    bpos0[b, k] = bpos[b, k]
                    bvel0[b, k] = bvel[b, k]
                    bpos[b, k] += 0.5 * dt * bvel[b, k]
                    bvel[b, k] += 0.5 * dt * bacc[b, k]
        predictor(F, I, A, Q, nact, dt, rho0, bb, c0, gamma, ldh, lv, bpos, bvel, mdbc)
        e, flag = list_drift(F, I, ref, nfl, nact, 0.0, gx0, gz0, inv_cs, ncx, ncz, bpos, bvel, red)
        use_list = e < half_skin
        if not use_list:
            nfall += 1
            fresh = True
        if mdbc:
            mdbc_density(F, I, Q, cell_start, ncx, ncz, nfl, nact, par, bpos, nnf, use_list)
        dtc = _interact_dt(F, I, Q, A, cell_start, ncx, ncz, nbr, nnf, nn, use_list, nfl, nact,
                           par, bpos, bforce, red)
        if nb > 0:
            _body_acc(bforce, bmass, binertia, bdof, g, bacc)
            for b in range(nb):
                for k in range(3):
                    vnew = bvel0[b, k] + dt * bacc[b, k]
                    bpos[b, k] = bpos0[b, k] + 0.5 * dt * (bvel0[b, k] + vnew)
                    bvel[b, k] = vnew
        for l in range(nl):
            ld[l] = d1[l] if last else d0[l] + lv[l] * (t + dt - t0)
        span = t_end - t0
        s_rel = (t + dt - t0) / span if span > 0.0 else 1.0
        corrector(F, I, A, Q, nact, dt, rho0, bb, c0, gamma, ld, lv, bpos, bvel, damping,
                  par[P_RHOMIN], par[P_RHOMAX], rlx, rgrid, 1.0 if last else s_rel, mdbc)
        dt_next = min(dtp, dtc)
        dt_last = dt
        t = t_end if last else t + dt
        n += 1
    tt[T_NOW] = t
    tt[T_DTNEXT] = dt_next
    tt[T_DTLAST] = dt_last
    tt[T_NBUILD] += nbuild
    tt[T_NFALL] += nfall
    tt[T_LIST] = 0.0 if fresh else 1.0
    return n, nfl, nact


# ---------------------------------------------------------------------------
# probes
# ---------------------------------------------------------------------------
@njit(cache=True, fastmath=True)
def _sum_at(F, I, cell_start, gx0, gz0, inv_cs, ncx, ncz, h, px, pz, mode):
    """Kernel sums at a point over fluid particles (the fluid block of the
    5x5 cells around it).  mode 0: sum_j W_j (times dp^2 m / dp^2 by the
    caller: the kernel-weighted mass); mode 1: Shepard sums (sum V_j W,
    sum V_j u_j W, sum V_j w_j W)."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    h2x4 = 4.0 * h * h
    jx0, jx1, jz0, jz1 = _window5(px, pz, gx0, gz0, inv_cs, ncx, ncz)
    for jx in range(jx0, jx1 + 1):
        for j in range(cell_start[jx * ncz + jz0], cell_start[jx * ncz + jz1 + 1]):
            if I[KIND, j] != FLUID:
                continue
            dx = px - F[X, j]
            dz = pz - F[Z, j]
            r2 = dx * dx + dz * dz
            if r2 >= h2x4:
                continue
            wk = wendland_c2_w(r2, h)
            if mode == 0:
                s0 += wk
            else:
                v = wk / F[RHO, j]
                s0 += v
                s1 += v * F[U, j]
                s2 += v * F[W, j]
    return s0, s1, s2


@njit(parallel=True, fastmath=True, cache=True)
def gauge_swl(F, I, cell_start, gx0, gz0, inv_cs, ncx, ncz, h, xs, zstart, zstop, dzs,
              limit, out):
    """Free-surface gauge after DualSPHysics' GaugeSwl: walk up the vertical
    at each x from zstart in steps dzs; the kernel-weighted mass
    M(z) = dp^2 sum_j m_j W(r - r_j) (~ m in the bulk, ~ m/2 at a flat
    surface) is tested against ``limit`` (in units of dp^-2 * W sums, the
    caller passes limit*m/(m dp^2) = limit/dp^2); the surface is the linear
    interpolation between the last point above and the first below.
    ``out`` gets nan where the first point is already below the limit."""
    for k in prange(xs.shape[0]):
        px = xs[k]
        zprev = zstart[k]
        mprev, _a, _b = _sum_at(F, I, cell_start, gx0, gz0, inv_cs, ncx, ncz, h, px, zprev, 0)
        res = np.nan
        if mprev >= limit:
            zc = zprev
            while zc < zstop:
                zc = zprev + dzs
                mc, _a, _b = _sum_at(F, I, cell_start, gx0, gz0, inv_cs, ncx, ncz, h, px, zc, 0)
                if mc < limit:
                    res = zprev + (mprev - limit) / (mprev - mc) * dzs
                    break
                zprev = zc
                mprev = mc
        out[k] = res


@njit(parallel=True, fastmath=True, cache=True)
def shepard_velocity(F, I, cell_start, gx0, gz0, inv_cs, ncx, ncz, h, xs, zs, out_u, out_w):
    """Shepard-normalised fluid velocity at points:
    u(r) = sum_j V_j u_j W(r - r_j) / sum_j V_j W(r - r_j), V_j = m_j/rho_j
    (nan where no fluid particle is within 2h)."""
    for k in prange(xs.shape[0]):
        s0, s1, s2 = _sum_at(F, I, cell_start, gx0, gz0, inv_cs, ncx, ncz, h, xs[k], zs[k], 1)
        if s0 > 0.0:
            out_u[k] = s1 / s0
            out_w[k] = s2 / s0
        else:
            out_u[k] = np.nan
            out_w[k] = np.nan

