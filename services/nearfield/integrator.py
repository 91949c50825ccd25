"""Time integration of the near-field SPH solver: the Symplectic predictor
and corrector (with damping and velocity-relaxation zones), the reductions
that give the time step and the bodies' forces, and ``run_steps``, the whole
sub-step sequence (sort, list, two interaction passes, predictor, corrector,
body motion, dt) up to ``t_end`` in one compiled call: no Python per sub-step.
"""
from __future__ import annotations

import math

from numba import njit, prange

from .boundaries import boundary_kinematics, mdbc_density
from .equations import eos_row
from .interaction import interact, interact_list
from .layout import (AX, AZ, BODY, C, DRHO, FLUID, FM, GRP, KIND, LOST, P_ALPHA, P_ALPHAB, P_B,
                     P_C0, P_CFL, P_DDT, P_DDTGZ, P_G, P_GAMMA, P_GX0, P_GZ0, P_H, P_INVCS, P_INVG,
                     P_MASS, P_MDBC, P_RHO0, P_RHOMAX, P_RHOMIN, P_SKIN, R_GDX, R_GDZ, R_GX0, R_GZ0,
                     R_ON, R_RATE, R_XEDGE, R_XIN, RHO, RHO0, T_DTLAST, T_DTNEXT, T_END, T_LIST,
                     T_NBUILD, T_NEED, T_NFALL, T_NOW, T_START, U, U0, VISC, W, W0, X, X0, Z, Z0,
                     chunk_range, column_max, refresh_q, write_q)
from .neighbours import build_list, list_drift, sort_by_cell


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
        a0, a1 = chunk_range(nfl, c, nch)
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
    amax2 = column_max(red, 0)
    vmax = column_max(red, 1)
    cmax = column_max(red, 2)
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


@njit(cache=True, inline="always")
def _boundary_update(F, i, k, g, rho_start, step, drho, rho0, mdbc, layer_d, layer_v, bpos, bvel):
    """A boundary particle's sub-step: with DBC its density by continuity from ``rho_start``,
    floored at rho0 (DualSPHysics keeps boundary rho >= rho0; with ``mdbc`` it is left to
    :func:`.boundaries.mdbc_density`), then its prescribed motion."""
    if not mdbc:
        r = rho_start + step * drho
        F[RHO, i] = r if r > rho0 else rho0
    boundary_kinematics(F, i, k, g, layer_d, layer_v, bpos, bvel)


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
            _boundary_update(F, i, k, grp[i], F[RHO, i], hdt, A[DRHO, i], rho0, mdbc, layer_d, layer_v,
                             bpos, bvel)
        eos_row(F, i, rho0, b, c0, gamma)
        write_q(F, Q, i, rho0)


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
            _boundary_update(F, i, k, grp[i], F[RHO0, i], dt, A[DRHO, i], rho0, mdbc, layer_d, layer_v,
                             bpos, bvel)
        eos_row(F, i, rho0, b, c0, gamma)
        write_q(F, Q, i, rho0)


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
def _body_acc(bforce, bvel, bmass, binertia, bdof, bdamp, g, acc):
    """Rigid-body accelerations (surge, heave, pitch) from the fluid force,
    gravity and the body's linear dampers (``bdamp``, at the stage's
    velocity), restricted to each body's dof: a = (F - c v)/M + g,
    alpha = (M_y - c_5 omega)/I."""
    for b in range(bforce.shape[0]):
        acc[b, 0] = (bforce[b, 0] - bdamp[b, 0] * bvel[b, 0]) / bmass[b] * bdof[b, 0]
        acc[b, 1] = ((bforce[b, 1] - bdamp[b, 1] * bvel[b, 1]) / bmass[b] - g) * bdof[b, 1]
        acc[b, 2] = (bforce[b, 2] - bdamp[b, 2] * bvel[b, 2]) / binertia[b] * bdof[b, 2]


@njit(cache=True)
def run_steps(F, I, A, Q, cell_start, cursor, dest, fscr, iscr, red, ncx, ncz, par, tt,
              d0, d1, lv, ld, ldh, bpos, bvel, bforce, bpos0, bvel0, bacc, bmass, binertia,
              bdof, bdamp, damping, rlx, rgrid, nbr, nnf, nn, ref, lmax, nfl_in, nact_in):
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
            _body_acc(bforce, bvel, bmass, binertia, bdof, bdamp, g, bacc)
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
            _body_acc(bforce, bvel, bmass, binertia, bdof, bdamp, g, bacc)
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
