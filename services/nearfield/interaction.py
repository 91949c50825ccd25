"""The interaction passes of the near-field SPH solver: the fused pair terms
(continuity, density diffusion, momentum with pressure and viscosity, the
viscous time-step term) and the two passes that sum them.

:func:`interact_list` runs every step over the half neighbour list of
:func:`.neighbours.build_list`: each fluid-fluid pair once (j > i), its terms
added to both particles, race-free by two phases of alternating two-column
chunks, no atomics, every sum in one fixed order, so 1 and 2 threads agree
bit for bit.  :func:`interact` is the cell pass (every pair from both sides,
from the 5 x 5 cells), the fallback for a second pass whose positions have
drifted beyond the list's skin.  Timings of both: BENCHMARKS.md, near field.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .layout import AX, AZ, BLK, BODY, CELL, DRHO, FLUID, KIND, NLANE, QC, QIR, QP, QRD, QU, QW, VISC, X, Z
from .neighbours import cell_window


@njit(cache=True, inline="always")
def _q_row(Q, i):
    """Particle i's float32 pair-loop record: u, w, rho - rho0, 1/rho, p, c."""
    return Q[i, QU], Q[i, QW], Q[i, QRD], Q[i, QIR], Q[i, QP], Q[i, QC]


@njit(cache=True, inline="always")
def _geometry(xi, zi, x, z, j, h2x4):
    """r_ij = r_i - r_j and |r_ij|^2, in float64, and whether j lies inside 2h (and is not i)."""
    dxd = xi - x[j]
    dzd = zi - z[j]
    r2d = dxd * dxd + dzd * dzd
    return dxd, dzd, r2d, r2d < h2x4 and r2d >= 1e-18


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
def _pair_kin(dxd, dzd, r2d, qi, qj, k):
    """r_ij rounded to float32 (dx, dz, r^2), the Wendland C2 2D gradient factor
    F (grad_i W_ij = F r_ij, :func:`.equations.wendland_c2_fac`) and v_ij . r_ij."""
    one, half_inv_h, kfac = k[1], k[2], k[3]
    dx = np.float32(dxd)
    dz = np.float32(dzd)
    r2 = np.float32(r2d)
    t = one - half_inv_h * math.sqrt(r2)
    return dx, dz, r2, kfac * t * t * t, (qi[0] - qj[0]) * dx + (qi[1] - qj[1]) * dz


@njit(cache=True, fastmath=True, inline="always")
def _pressure_viscosity(dot_vr, inv_r2e, fac, alpha_h, qi, qj, k, inside):
    """v_ij.r_ij/(r^2+eta^2) (0 when not ``inside``) and the momentum factor
    ((P_i + P_j)/(rho_i rho_j) + Pi_ij) F (:func:`.equations.pressure_term`,
    :func:`.equations.monaghan_viscosity` with cbar = (c_i + c_j)/2, rhobar =
    rho0 + (rd_i + rd_j)/2, rd = rho - rho0; ``alpha_h`` = alpha h)."""
    _ui, _wi, rdi, iri, pi, ci = qi
    _uj, _wj, rdj, irj, pj, cj = qj
    rho0x2, zero = k[8], k[9]
    dvr = dot_vr * inv_r2e
    dvr = dvr if inside else zero
    pv = (pi + pj) * iri * irj
    if dot_vr < zero:
        pv -= alpha_h * (ci + cj) * dvr / (rho0x2 + rdi + rdj)
    return dvr, pv * fac


@njit(cache=True, fastmath=True, inline="always")
def _pair_ff(dxd, dzd, r2d, qi, qj, k, inside):
    """Fluid i, fluid j (r_ij = (dxd, dzd) in float64, r2d = |r_ij|^2):
    (m-free) contributions to drho_i/dt (continuity), D_i (Fourtakas diffusion,
    sign included), v_ij.r_ij/(r^2+eta^2) (viscous dt) and -dv_i/dt (the pressure
    and viscosity factor times r_ij), float32; ``k`` = :func:`_pair_consts`.
    Not ``inside`` (r2d outside [1e-18, 4h^2)): all contributions 0 (a select,
    not a branch: in the list pass ~10 % of the entries lie in the skin, at
    random, and the select is the faster: BENCHMARKS.md, near field)."""
    rdi, rdj, irj = qi[2], qj[2], qj[3]
    eta2, one, _hi, _kf, ddt_a, ddt_b, alpha_h, _ab, _r2, zero, _ddt = k
    dx, dz, r2, fac, dot_vr = _pair_kin(dxd, dzd, r2d, qi, qj, k)
    fac = fac if inside else zero
    inv_r2e = one / (r2 + eta2)
    drh = (ddt_a + ddt_b * dz) * dz
    dd = ((rdj - rdi) - drh) * fac * r2 * inv_r2e * irj
    dvr, pf = _pressure_viscosity(dot_vr, inv_r2e, fac, alpha_h, qi, qj, k, inside)
    return fac * dot_vr, dd, dvr, pf * dx, pf * dz


@njit(cache=True, fastmath=True, inline="always")
def _pair_fb(dxd, dzd, r2d, qi, qj, k, inside):
    """Fluid i, boundary j: as :func:`_pair_ff` without diffusion and with
    alpha_bound."""
    eta2, one, _hi, _kf, _a, _b, _ah, alpha_bh, _r2, zero, _ddt = k
    dx, dz, r2, fac, dot_vr = _pair_kin(dxd, dzd, r2d, qi, qj, k)
    fac = fac if inside else zero
    inv_r2e = one / (r2 + eta2)
    dvr, pf = _pressure_viscosity(dot_vr, inv_r2e, fac, alpha_bh, qi, qj, k, inside)
    return fac * dot_vr, pf * dx, pf * dz, dvr


@njit(cache=True, fastmath=True, inline="always")
def _pair_bf(dxd, dzd, r2d, qi, qj, k, body):
    """Boundary i, fluid j: continuity; for a BODY particle also the momentum
    terms (its share of the fluid's force), else 0."""
    _ui, _wi, rdi, iri, pi, ci = qi
    _uj, _wj, rdj, irj, pj, cj = qj
    eta2, one, _hi, _kf, _a, _b, _ah, alpha_bh, rho0x2, zero, _ddt = k
    dx, dz, r2, fac, dot_vr = _pair_kin(dxd, dzd, r2d, qi, qj, k)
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
                xi, zi, qi = x[i], z[i], _q_row(Q, i)
                axi = azi = dri = 0.0
                ddi = 0.0
                visc = np.float32(0.0)
                jx0, jx1, jz0, jz1 = cell_window(cell[i], ncx, ncz)
                # fluid i: its fluid then its boundary neighbours; boundary i: its fluid neighbours
                for part in range(2 if ki == FLUID else 1):
                    for jx in range(jx0, jx1 + 1):
                        col = part * ncell + jx * ncz
                        for j in range(cell_start[col + jz0], cell_start[col + jz1 + 1]):
                            dxd, dzd, r2d, inside = _geometry(xi, zi, x, z, j, h2x4)
                            if not inside:
                                continue
                            if ki != FLUID:
                                a, px, pz = _pair_bf(dxd, dzd, r2d, qi, _q_row(Q, j), k, ki == BODY)
                            elif part == 0:
                                a, b, c, px, pz = _pair_ff(dxd, dzd, r2d, qi, _q_row(Q, j), k, True)
                                ddi -= b
                                visc = c if c > visc else visc
                            else:
                                a, px, pz, c = _pair_fb(dxd, dzd, r2d, qi, _q_row(Q, j), k, True)
                                visc = c if c > visc else visc
                            dri += a
                            axi -= px
                            azi -= pz
                A[AX, i] = mass * axi
                A[AZ, i] = mass * azi - (gravity if ki == FLUID else 0.0)
                A[DRHO, i] = mass * (dri + ddt_coef * ddi)
                A[VISC, i] = visc


@njit(cache=True, fastmath=True, inline="always")
def _pair_ff_sym(dxd, dzd, r2d, qi, qj, k, inside):
    """Fluid i, fluid j, both sides of :func:`_pair_ff` at once (r_ji = -r_ij):
    the (m-free) density rates of i and of j (continuity plus delta 2h c0 times
    the diffusion term; the continuity and pressure-viscosity terms are
    symmetric, the diffusion term is not: rho^H_ji = -rho^H_ij + 2 ddt_b dz^2
    in the Taylor form), v_ij.r_ij/(r^2+eta^2) (the same for both) and the
    pressure-viscosity force times r_ij (-dv_i/dt, +dv_j/dt), float32."""
    rdi, iri, rdj, irj = qi[2], qi[3], qj[2], qj[3]
    eta2, one, _hi, _kf, ddt_a, ddt_b, alpha_h, _ab, _r2, zero, ddt = k
    dx, dz, r2, fac, dot_vr = _pair_kin(dxd, dzd, r2d, qi, qj, k)
    fac = fac if inside else zero
    inv_r2e = one / (r2 + eta2)
    con = fac * dot_vr
    s = (rdj - rdi) - ddt_a * dz
    q = ddt_b * dz * dz
    gd = ddt * fac * r2 * inv_r2e
    dri = con - (s - q) * gd * irj
    drj = con + (s + q) * gd * iri
    dvr, pf = _pressure_viscosity(dot_vr, inv_r2e, fac, alpha_h, qi, qj, k, inside)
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
def _neighbour(i, q, nbr, xi, zi, x, z, h2x4):
    """Neighbour q of particle i: its index j, r_ij, |r_ij|^2 and whether it lies inside 2h (and is not i)."""
    j = nbr[i, q]
    dxd, dzd, r2d, inside = _geometry(xi, zi, x, z, j, h2x4)
    return j, dxd, dzd, r2d, inside


@njit(cache=True, fastmath=True, inline="always", boundscheck=False)
def _fluid_row(i, x, z, Q, A, nbr, nnf, nn, h2x4, k):
    """The pairs of fluid particle i in the half list: each fluid j > i once,
    its share added to A[:, j] at once (AX, AZ: the force times r_ij, DRHO: the
    density rate, VISC: the max), i's own sums added to A[:, i] after its row;
    the fluid-boundary pairs (i's side only: the boundary particle gathers its
    own in :func:`_boundary_row`).  A holds m-free sums until :func:`_finish`."""
    xi, zi, qi = x[i], z[i], _q_row(Q, i)
    axi = azi = dri = 0.0
    visc = np.float32(0.0)
    n1 = nnf[i]
    for q in range(n1):
        j, dxd, dzd, r2d, inside = _neighbour(i, q, nbr, xi, zi, x, z, h2x4)
        a, b, c, px, pz = _pair_ff_sym(dxd, dzd, r2d, qi, _q_row(Q, j), k, inside)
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
        j, dxd, dzd, r2d, inside = _neighbour(i, q, nbr, xi, zi, x, z, h2x4)
        a, px, pz, c = _pair_fb(dxd, dzd, r2d, qi, _q_row(Q, j), k, inside)
        dri += a
        visc = c if c > visc else visc
        axi -= px
        azi -= pz
    if visc > A[VISC, i]:
        A[VISC, i] = visc
    A[AX, i] += axi
    A[AZ, i] += azi
    A[DRHO, i] += dri


@njit(cache=True, fastmath=True, inline="always", boundscheck=False)
def _boundary_row(i, ki, x, z, Q, A, nbr, nnf, mass, h2x4, k):
    """Boundary particle i gathers its pairs with its fluid neighbours
    (:func:`_pair_bf`) and writes A[:, i]."""
    xi, zi, qi = x[i], z[i], _q_row(Q, i)
    axi = azi = dri = 0.0
    body = ki == BODY
    for q in range(nnf[i]):
        j, dxd, dzd, r2d, inside = _neighbour(i, q, nbr, xi, zi, x, z, h2x4)
        if not inside:
            continue
        a, px, pz = _pair_bf(dxd, dzd, r2d, qi, _q_row(Q, j), k, body)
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
