"""Neighbour search of the near-field SPH solver: the cell-linked counting
sort, the Verlet neighbour list and its drift check, and the 5 x 5 cell
window around a point.

A Verlet list (``build_list``) of the pairs within 2h + skin (skin 0.1 h by
default), gathered from the 5 x 5 cells of size cs = h + skin/2 around each
particle, built after a sort and kept while no particle can have drifted
skin/2 from where it was built (``list_drift``); both interaction passes of
every step read it (:func:`.interaction.interact_list`), so the sort and the
candidate test (~80 candidates per particle for ~30 neighbours) are paid once
per build instead of once and twice per step (timings: BENCHMARKS.md, near
field).  The counting sort keys fluid particles first (block [0, nfl)) and
boundary particles after them (block [nfl, nact)), each block sorted by cell
(column-major); lost particles go to the end.  So fluid-fluid,
fluid-boundary and boundary-fluid pairs are separate loops with no kind test
inside, and boundary-boundary pairs are never visited.
"""
from __future__ import annotations

import math

from numba import njit, prange

from .layout import (BLK, BODY, CELL, FLUID, GRP, KIND, LOST, NF_SORT, NI, NLANE, U, W, X, Z,
                     chunk_range, column_max, write_q)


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
        write_q(F, Q, i, rho0)
    return cell_start[ncell], cell_start[2 * ncell]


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
    nblk = (nact + BLK - 1) // BLK
    for lane in prange(NLANE):
        m = 0
        for blk in range(lane, nblk, NLANE):
            for i in range(blk * BLK, min(nact, (blk + 1) * BLK)):
                xi = x[i]
                zi = z[i]
                ref[0, i] = xi
                ref[1, i] = zi
                ix = cell[i] // ncz
                jx0, jx1, jz0, jz1 = cell_window(cell[i], ncx, ncz)
                fluid = i < nfl
                cnt = 0
                for jx in range(ix if fluid else jx0, jx1 + 1):
                    col = jx * ncz
                    j0 = cell_start[col + jz0]
                    if fluid and jx == ix:
                        j0 = i + 1
                    cnt = _gather(i, xi, zi, x, z, j0, cell_start[col + jz1 + 1], r2list, nbr, cnt)
                nnf[i] = cnt
                if fluid:
                    for jx in range(jx0, jx1 + 1):
                        col = ncell + jx * ncz
                        cnt = _gather(i, xi, zi, x, z, cell_start[col + jz0], cell_start[col + jz1 + 1],
                                      r2list, nbr, cnt)
                nn[i] = cnt
                if cnt > m:
                    m = cnt
        lmax[lane] = m
    m = 0
    for lane in range(NLANE):
        if lmax[lane] > m:
            m = lmax[lane]
    return m


@njit(cache=True, inline="always")
def _gather(i, xi, zi, x, z, j0, j1, r2list, nbr, cnt):
    """Row i of the list from entry ``cnt`` on: the particles j in [j0, j1) closer to (xi, zi)
    than sqrt(r2list).  Returns the new count, which goes on past the row's length (an overflow
    the caller reports)."""
    cap = nbr.shape[1]
    for j in range(j0, j1):
        dx = xi - x[j]
        dz = zi - z[j]
        if dx * dx + dz * dz < r2list:
            if cnt < cap:
                nbr[i, cnt] = j
            cnt += 1
    return cnt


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
        a0, a1 = chunk_range(nact, c, nch)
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
    return column_max(red, 0), column_max(red, 1) > 0.0


@njit(cache=True, inline="always")
def window5(px, pz, gx0, gz0, inv_cs, ncx, ncz):
    """The 5 x 5 cells around the point (px, pz), clipped to the grid, as column range
    [jx0, jx1] and row range [jz0, jz1]; an empty column range (1, 0) when the point is
    off the grid."""
    fx = (px - gx0) * inv_cs
    fz = (pz - gz0) * inv_cs
    if not (fx >= 0.0 and fz >= 0.0 and fx < ncx and fz < ncz):
        return 1, 0, 0, 0
    return _clip5(int(fx), int(fz), ncx, ncz)


@njit(cache=True, inline="always")
def cell_window(c, ncx, ncz):
    """The 5 x 5 cells around cell c (column-major, c = ix ncz + iz), clipped to the grid, as
    column range [jx0, jx1] and row range [jz0, jz1]."""
    ix = c // ncz
    return _clip5(ix, c - ix * ncz, ncx, ncz)


@njit(cache=True, inline="always")
def _clip5(ix, iz, ncx, ncz):
    """Columns ix - 2 .. ix + 2 and rows iz - 2 .. iz + 2, clipped to the grid."""
    jz0 = iz - 2 if iz > 1 else 0
    jz1 = iz + 2 if iz < ncz - 2 else ncz - 1
    jx0 = ix - 2 if ix > 1 else 0
    jx1 = ix + 2 if ix < ncx - 2 else ncx - 1
    return jx0, jx1, jz0, jz1
