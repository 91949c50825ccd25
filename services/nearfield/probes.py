"""Probes of the near-field SPH solver: the free-surface gauge and the
Shepard-normalised velocity at points, from the fluid of the last sort's
cells.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .equations import wendland_c2_w
from .layout import FLUID, KIND, RHO, U, W, X, Z
from .neighbours import window5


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
    jx0, jx1, jz0, jz1 = window5(px, pz, gx0, gz0, inv_cs, ncx, ncz)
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
