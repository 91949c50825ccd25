"""Particle layouts of a near-field zone: fluid lattice, bed, end layers, bodies.

All functions are vectorised numpy (no Python loop over particles; the loops
here run over columns, layers or rings).  Coordinates: x along the flume, z up,
z = 0 the still-water level, bed at z = -depth(x).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

BODY_SHAPES = ("box", "circle", "cylinder-hemisphere")
BODY_DOFS = ("surge", "heave", "pitch")


def depth_function(depth=None, bathymetry=None):
    """Return d(x) (m, positive down): a flat ``depth`` or the piecewise-linear
    ``bathymetry`` [[x, depth], ...] (constant beyond its ends)."""
    if bathymetry is not None:
        tab = np.asarray(bathymetry, dtype=float)
        if tab.ndim != 2 or tab.shape[1] != 2 or tab.shape[0] < 1:
            raise ValueError(f"bathymetry must be [[x, depth], ...], got shape {tab.shape}")
        order = np.argsort(tab[:, 0], kind="stable")
        bx, bd = tab[order, 0], tab[order, 1]
        return lambda x: np.interp(np.asarray(x, dtype=float), bx, bd)
    if depth is None:
        raise ValueError("give depth or bathymetry")
    d = float(depth)
    if not d > 0:
        raise ValueError(f"depth must be > 0, got {depth}")
    return lambda x: np.full(np.shape(x), d, dtype=float)


def surface_function(surface=None):
    """Initial free surface eta0(x): 0 (still water) or piecewise linear [[x, eta], ...]."""
    if surface is None:
        return lambda x: np.zeros(np.shape(x), dtype=float)
    tab = np.asarray(surface, dtype=float)
    order = np.argsort(tab[:, 0], kind="stable")
    sx, se = tab[order, 0], tab[order, 1]
    return lambda x: np.interp(np.asarray(x, dtype=float), sx, se)


def fluid_lattice(x0, x1, dp, depth_fn, eta_fn, fill_x=None):
    """Fluid particles on a lattice of spacing dp: columns x_i = x0 + dp/2 + i dp
    (x_i <= x1 - dp/2), rows hanging from the column's surface,
    z = eta0(x_i) - dp/2 - k dp, kept while the particle's cell lies above the
    bed (z - dp/2 >= -d(x_i)).  With a flat still surface every column ends
    exactly at z = 0.  ``fill_x=(xa, xb)`` keeps only columns in [xa, xb]
    (dam-break column).  Returns x, z, eta0 of the column of each particle."""
    ncol = int(math.floor((x1 - x0) / dp + 1e-9))
    xc = x0 + dp * (0.5 + np.arange(ncol))
    if fill_x is not None:
        xc = xc[(xc >= fill_x[0] - 1e-9 * dp) & (xc <= fill_x[1] + 1e-9 * dp)]
    eta = eta_fn(xc)
    bed = -depth_fn(xc)
    nrow = np.floor((eta - bed) / dp + 1e-9).astype(np.int64)
    nrow = np.maximum(nrow, 0)
    tot = int(nrow.sum())
    col = np.repeat(np.arange(xc.size), nrow)
    start = np.concatenate(([0], np.cumsum(nrow)[:-1]))
    k = np.arange(tot) - np.repeat(start, nrow)
    x = xc[col]
    z = eta[col] - dp * (0.5 + k)
    return x, z, eta[col]


def bed_particles(xa, xb, x0, dp, depth_fn, nlayers):
    """Fixed bed: columns on the fluid lattice (x0 + dp/2 + i dp) from xa to xb,
    ``nlayers`` rows below the bed line, z = -d(x) - dp/2 - k dp."""
    i0 = int(math.floor((xa - x0) / dp))
    i1 = int(math.ceil((xb - x0) / dp))
    xc = x0 + dp * (0.5 + np.arange(i0, i1 + 1))
    bed = -depth_fn(xc)
    x = np.repeat(xc, nlayers)
    z = np.repeat(bed, nlayers) - dp * (0.5 + np.tile(np.arange(nlayers), xc.size))
    return x, z


def bed_ghost_vectors(x, z, depth_fn, dp):
    """mDBC ghost vectors of bed particles (boundaries.mdbc_density): each particle's
    mirror image across the bed line z = -d(x), along its local normal
    n = (d'(x), 1)/sqrt(1 + d'^2) (d' by central difference over dp); the
    distance to the line along n is (-d(x) - z) cos(slope).  Returns gx, gz (m)."""
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    slope = (depth_fn(x + 0.5 * dp) - depth_fn(x - 0.5 * dp)) / dp
    norm = np.sqrt(1.0 + slope * slope)
    s = (-depth_fn(x) - z) / norm
    return 2.0 * s * slope / norm, 2.0 * s / norm


def layer_centres(z_lowest, z_top, dp):
    """Layer centres from the lowest fluid row up, one dp apart, until the top
    layer's upper face reaches z_top."""
    n = int(math.ceil((z_top - z_lowest) / dp + 0.5 - 1e-9))
    n = max(n, 1)
    return z_lowest + dp * np.arange(n)


def layer_particles(side, x_face, zc, dp, ncols):
    """Particles of a stack of layers: each layer a row of ``ncols`` particles
    outside the fluid (left: x < x_face, right: x > x_face), the first at dp/2
    from the face.  Returns x, z, layer index (0-based within the side)."""
    sgn = -1.0 if side == "left" else 1.0
    cx = x_face + sgn * dp * (0.5 + np.arange(ncols))
    x = np.tile(cx, zc.size)
    z = np.repeat(zc, ncols)
    lay = np.repeat(np.arange(zc.size), ncols)
    return x, z, lay


# ---------------------------------------------------------------------------
# bodies
# ---------------------------------------------------------------------------
def _get(obj, key, default=None):
    if isinstance(obj, dict):
        return obj.get(key, default)
    return getattr(obj, key, default)


@dataclass
class BodySpec:
    """A rigid 2D section, per unit width.  ``z_bottom`` = -draft at rest.

    ``bilge_radius`` (m, box only): the two bottom corners rounded with that radius (0: sharp).
    ``kg`` (m): the centre of mass's height above the keel (the lowest point); None: the centroid of
    the whole section.  ``radius_of_gyration`` (m): about the centre of mass, for the rotation (pitch)
    inertia m k²; None: that of the uniform section about the centre of mass.  ``rotation`` (rad,
    counter-clockwise): the angle the body is built at, about its centre of mass (a roll or pitch
    decay's release; 0 at rest).  ``linear_damping``: dof -> a linear mechanical damper on that motion
    (a power take-off, a rig's friction), N s/m² (surge, heave) or N m s/m per rad (pitch), per unit width."""

    shape: str
    x: float
    width: float
    draft: float
    height: float
    dof: tuple
    mass: float | None = None
    extra: dict = field(default_factory=dict)
    bilge_radius: float = 0.0
    kg: float | None = None
    radius_of_gyration: float | None = None
    rotation: float = 0.0
    linear_damping: dict = field(default_factory=dict)

    @classmethod
    def from_any(cls, b):
        shape = _get(b, "shape")
        if shape not in BODY_SHAPES:
            raise ValueError(f"body shape {shape!r} is not one of {BODY_SHAPES}")
        width = float(_get(b, "width"))
        draft = float(_get(b, "draft"))
        height = _get(b, "height")
        if shape == "circle":
            height = width
        elif height is None:
            height = 2.0 * draft
        height = float(height)
        if shape == "cylinder-hemisphere":
            height = max(height, 0.5 * width)
        dof = tuple(_get(b, "dof", ("heave",)) or ())
        for d in dof:
            if d not in BODY_DOFS:
                raise ValueError(f"body dof {d!r} is not one of {BODY_DOFS}")
        mass = _get(b, "mass")
        r = float(_get(b, "bilge_radius", 0.0) or 0.0)
        if r < 0 or (r > 0 and shape != "box"):
            raise ValueError(f"body bilge_radius = {r} m: must be >= 0, and applies to shape 'box' only "
                             f"(got {shape!r}); set it to 0 or use a box")
        if r > min(0.5 * width, draft) + 1e-12:
            raise ValueError(f"body bilge_radius = {r} m exceeds half the width or the draft "
                             f"({min(0.5 * width, draft):g} m): lower it")
        kg = _get(b, "kg")
        if kg is not None and not 0.0 < float(kg) < height:
            raise ValueError(f"body kg = {kg} m (centre of mass above the keel) must lie inside the section, "
                             f"0 < kg < height = {height:g} m")
        rg = _get(b, "radius_of_gyration")
        if rg is not None and not float(rg) > 0.0:
            raise ValueError(f"body radius_of_gyration = {rg} m must be > 0 (or left out: the uniform section's)")
        damp = dict(_get(b, "linear_damping", None) or {})
        for d, v in damp.items():
            if d not in BODY_DOFS or not float(v) >= 0.0:
                raise ValueError(f"body linear_damping {d!r} = {v!r}: give a damping >= 0 for one of {BODY_DOFS}")
        return cls(shape=shape, x=float(_get(b, "x")), width=width, draft=draft,
                   height=height, dof=dof, mass=None if mass is None else float(mass), bilge_radius=r,
                   kg=None if kg is None else float(kg), radius_of_gyration=None if rg is None else float(rg),
                   rotation=float(_get(b, "rotation", 0.0) or 0.0),
                   linear_damping={d: float(v) for d, v in damp.items() if float(v) > 0.0})

    def to_dict(self):
        d = dict(shape=self.shape, x=self.x, width=self.width, draft=self.draft,
                 height=self.height, dof=list(self.dof), mass=self.mass)
        # the newer fields only when set: a default body's dict (and a checkpoint's kwargs) stays as it was
        for k, default in (("bilge_radius", 0.0), ("kg", None), ("radius_of_gyration", None), ("rotation", 0.0)):
            if getattr(self, k) != default:
                d[k] = getattr(self, k)
        if self.linear_damping:
            d["linear_damping"] = dict(self.linear_damping)
        return d

    def mass_properties(self, dp, rho0=1000.0):
        """(mass kg/m, centre of mass x, z m, rotation inertia about it kg m²/m) at rest: ``mass`` or the
        mass that floats the section at its draft (rho0 × submerged area); the centre of mass ``kg`` above
        the keel or the centroid; ``radius_of_gyration`` or the uniform section's, m (J/A + the centroid's
        offset from the centre of mass squared)."""
        area, cx, cz, jarea, sub = self.area_properties(dp)
        m = self.mass if self.mass is not None else rho0 * sub
        if self.kg is None:
            zg, inertia = cz, m * jarea / area
        else:
            zg = -self.draft + self.kg
            inertia = m * (jarea / area + (cz - zg) ** 2)   # parallel axes: the uniform section about zg
        if self.radius_of_gyration is not None:
            inertia = m * self.radius_of_gyration ** 2
        return m, cx, zg, inertia

    # shape in the rest frame: bottom at z = -draft, centred on x
    def inside(self, px, pz, grow=0.0):
        """Points inside the section grown by ``grow`` (rest frame)."""
        b = self
        R = 0.5 * b.width
        lx = px - b.x
        zb = -b.draft
        if b.shape == "box":
            box = (np.abs(lx) < R + grow) & (pz > zb - grow) & (pz < zb + b.height + grow)
            r = b.bilge_radius
            if r > 0.0:  # the bilge arcs: centres (+-(R - r), zb + r), radius r + grow (an offset curve)
                ax = np.abs(lx) - (R - r)
                az = pz - (zb + r)
                corner = (ax > 0.0) & (az < 0.0)
                box &= ~corner | (np.hypot(ax, az) < r + grow)
            return box
        if b.shape == "circle":
            return np.hypot(lx, pz - (zb + R)) < R + grow
        zh = zb + R  # hemisphere centre
        upper = (pz >= zh) & (np.abs(lx) < R + grow) & (pz < zb + b.height + grow)
        lower = (pz < zh) & (np.hypot(lx, pz - zh) < R + grow)
        return upper | lower

    def _shrunk(self, e):
        """The section with its outline moved ``e`` (m) inwards (rest frame)."""
        return BodySpec(shape=self.shape, x=self.x, width=self.width - 2 * e, draft=self.draft - e,
                        height=self.height - 2 * e, dof=self.dof,
                        bilge_radius=max(self.bilge_radius - e, 0.0) if self.bilge_radius > 0 else 0.0)

    def ghost_vectors(self, px, pz, dp, inset=0.5):
        """mDBC ghost vectors (boundaries.mdbc_density) of the particles at (px, pz)
        (rest frame) made by :meth:`particles` with the same ``inset``: the
        vector from each particle to its mirror image across the wall, the
        outline half a spacing outside the outer particle row, through the
        nearest point of that outline (a corner for a box's diagonal particles)."""
        b = self._shrunk((inset - 0.5) * dp)
        px = np.asarray(px, dtype=float)
        pz = np.asarray(pz, dtype=float)
        R = 0.5 * b.width
        zb = -b.draft
        top = zb + b.height
        lx = px - b.x
        tol = 1e-6 * dp

        def box_nearest(zlow):
            # nearest point on the sides x = +-R, the top and (zlow not None) the bottom
            dl, dr, dt = lx + R, R - lx, top - pz
            cands = [(dl, -R + 0 * lx, pz), (dr, R + 0 * lx, pz), (dt, lx, top + 0 * pz)]
            if zlow is not None:
                cands.append((pz - zlow, lx, zlow + 0 * pz))
            dist = np.stack([c[0] for c in cands])
            cx = np.stack([c[1] for c in cands])
            cz = np.stack([c[2] for c in cands])
            order = np.argsort(dist, axis=0, kind="stable")
            i0, i1 = order[0], order[1]
            col = np.arange(px.size)
            qx, qz = cx[i0, col], cz[i0, col]
            # two walls equally near: the corner between them
            corner = np.abs(dist[i1, col] - dist[i0, col]) < tol
            qx = np.where(corner, np.where(np.isin(i0, (0, 1)), cx[i0, col], cx[i1, col]), qx)
            qz = np.where(corner, np.where(np.isin(i0, (0, 1)), cz[i1, col], cz[i0, col]), qz)
            return qx, qz

        if b.shape == "box":
            qx, qz = box_nearest(zb)
            r = b.bilge_radius
            if r > 0.0:  # in a bilge corner's square the nearest wall point is on its arc
                sx = np.where(lx < 0.0, -1.0, 1.0)
                ax = np.abs(lx) - (R - r)
                az = pz - (zb + r)
                corner = (ax > 0.0) & (az < 0.0)
                rr = np.maximum(np.hypot(ax, az), 1e-12)
                qx = np.where(corner, sx * (R - r + ax * r / rr), qx)
                qz = np.where(corner, zb + r + az * r / rr, qz)
                # a particle on the bilge's diagonal inside the arc's centre, as near the bottom as the side: the
                # arc's mid-point (the sharp corner box_nearest gives is not on this outline)
                sharp = (np.abs(np.abs(qx) - R) < tol) & (np.abs(qz - zb) < tol)
                qx = np.where(sharp, sx * (R - r + r / math.sqrt(2.0)), qx)
                qz = np.where(sharp, zb + r - r / math.sqrt(2.0), qz)
        elif b.shape == "circle":
            cz = zb + R
            rr = np.maximum(np.hypot(lx, pz - cz), 1e-12)
            qx, qz = lx * R / rr, cz + (pz - cz) * R / rr
        else:  # cylinder with a hemispherical bottom
            zh = zb + R
            qx, qz = box_nearest(None)
            rr = np.maximum(np.hypot(lx, pz - zh), 1e-12)
            hx, hz = lx * R / rr, zh + (pz - zh) * R / rr
            low = pz < zh
            qx, qz = np.where(low, hx, qx), np.where(low, hz, qz)
        return 2.0 * (qx - lx), 2.0 * (qz - pz)

    def particles(self, dp, nshell, inset=0.5):
        """Boundary particles filling the section's outer shell (``nshell``
        particle rows, enough to cover the kernel support), rest frame.  The
        outer row lies ``inset`` dp inside the outline (0.5: the outline is
        half a spacing outside the particles, as for the fluid lattice)."""
        b = self
        e = (inset - 0.5) * dp
        if e != 0.0:
            return self._shrunk(e).particles(dp, nshell, 0.5)
        R = 0.5 * b.width
        zb = -b.draft
        if b.shape == "box" and b.bilge_radius > 0.0:
            return _rounded_box_rings(b.x, R, zb, zb + b.height, b.bilge_radius, dp, nshell)
        if b.shape == "box":
            nx = max(1, int(round(b.width / dp)))
            nz = max(1, int(round(b.height / dp)))
            sx, sz = b.width / nx, b.height / nz
            gx, gz = np.meshgrid(-R + sx * (0.5 + np.arange(nx)), zb + sz * (0.5 + np.arange(nz)))
            gx, gz = gx.ravel(), gz.ravel()
            ix, iz = np.meshgrid(np.arange(nx), np.arange(nz))
            ix, iz = ix.ravel(), iz.ravel()
            shell = np.minimum(np.minimum(ix, nx - 1 - ix), np.minimum(iz, nz - 1 - iz)) < nshell
            return b.x + gx[shell], gz[shell]
        xs, zs = [], []
        if b.shape == "circle":
            cz = zb + R
            for k in range(nshell):
                r = R - dp * (0.5 + k)
                if r < 0.25 * dp:
                    xs.append(np.array([0.0]))
                    zs.append(np.array([0.0]))
                    break
                n = max(3, int(round(2 * math.pi * r / dp)))
                th = 2 * math.pi * (np.arange(n) + 0.5) / n
                xs.append(r * np.cos(th))
                zs.append(r * np.sin(th))
            return b.x + np.concatenate(xs), cz + np.concatenate(zs)
        # cylinder with a hemispherical bottom
        zh = zb + R
        top = zb + b.height
        for k in range(nshell):
            r = R - dp * (0.5 + k)
            if r < 0.25 * dp:
                break
            n = max(2, int(round(math.pi * r / dp)))
            th = math.pi + math.pi * (np.arange(n) + 0.5) / n
            xs.append(r * np.cos(th))
            zs.append(zh + r * np.sin(th))
        nx = max(1, int(round(b.width / dp)))
        sx = b.width / nx
        nz = max(1, int(round((top - zh) / dp)))
        sz = (top - zh) / nz
        gx, gz = np.meshgrid(-R + sx * (0.5 + np.arange(nx)), zh + sz * (0.5 + np.arange(nz)))
        ix, iz = np.meshgrid(np.arange(nx), np.arange(nz))
        shell = (np.minimum(ix.ravel(), nx - 1 - ix.ravel()) < nshell) | (nz - 1 - iz.ravel() < nshell)
        xs.append(gx.ravel()[shell])
        zs.append(gz.ravel()[shell])
        return b.x + np.concatenate(xs), np.concatenate(zs)

    def area_properties(self, dp):
        """Area, centroid (x, z) and polar second moment of area about the
        centroid of the whole section, and its submerged area (z < 0) at rest,
        by fine sampling (spacing <= dp/8)."""
        b = self
        s = min(dp / 8.0, b.width / 200.0)
        R = 0.5 * b.width
        xs = b.x - R + s * (0.5 + np.arange(int(math.ceil(b.width / s))))
        zs = -b.draft + s * (0.5 + np.arange(int(math.ceil(b.height / s))))
        gx, gz = np.meshgrid(xs, zs)
        m = self.inside(gx, gz)
        gx, gz = gx[m], gz[m]
        area = gx.size * s * s
        cx, cz = gx.mean(), gz.mean()
        j = ((gx - cx) ** 2 + (gz - cz) ** 2).sum() * s * s
        sub = np.count_nonzero(gz < 0.0) * s * s
        if b.shape == "box" and b.bilge_radius > 0.0:  # exact values
            area, cz, j, sub = rounded_box_area(b.width, b.height, b.draft, b.bilge_radius)
            cx = b.x
        elif b.shape == "box":  # exact values
            area = b.width * b.height
            cx, cz = b.x, -b.draft + 0.5 * b.height
            j = area * (b.width ** 2 + b.height ** 2) / 12.0
            sub = b.width * min(b.draft, b.height)
        elif b.shape == "circle":
            area = math.pi * R * R
            cx, cz = b.x, -b.draft + R
            j = 0.5 * area * R * R
        return area, cx, cz, j, sub


def rounded_box_area(width, height, draft, r):
    """Exact area (m²), centroid height (m, z = 0 at the still-water level), polar second moment of area
    about the centroid (m⁴) and submerged area at rest (m²) of a box ``width`` × ``height`` whose keel is
    at z = -``draft`` and whose two bottom corners are rounded with radius ``r`` (≤ draft).  Each corner
    takes away an r × r square less a quarter disc of radius r (their moments in closed form)."""
    R, zb, zt = 0.5 * width, -draft, -draft + height
    # moments of the whole rectangle (x about the centreline): A, ∫z, ∫x², ∫z²
    A = width * height
    Sz = A * 0.5 * (zb + zt)
    Ixx = height * width ** 3 / 12.0
    Izz = width * (zt ** 3 - zb ** 3) / 3.0
    # one corner piece (right; the left one mirrors it, same moments): the square [R - r, R] × [zb, zb + r]
    # less the quarter disc centred at (cx, cz) = (R - r, zb + r) lying in x > cx, z < cz
    cx, cz = R - r, zb + r
    a_sq = r * r
    sz_sq = a_sq * (zb + 0.5 * r)
    ixx_sq = r * (R ** 3 - cx ** 3) / 3.0
    izz_sq = r * (cz ** 3 - zb ** 3) / 3.0
    a_q = 0.25 * math.pi * r * r
    m1 = r ** 3 / 3.0                     # ∫(x - cx) over the quarter disc (= -∫(z - cz))
    m2 = math.pi * r ** 4 / 16.0          # ∫(x - cx)² = ∫(z - cz)²
    sz_q = cz * a_q - m1
    ixx_q = m2 + 2.0 * cx * m1 + cx * cx * a_q
    izz_q = m2 - 2.0 * cz * m1 + cz * cz * a_q
    a_c, sz_c, ixx_c, izz_c = a_sq - a_q, sz_sq - sz_q, ixx_sq - ixx_q, izz_sq - izz_q
    area = A - 2.0 * a_c
    zc = (Sz - 2.0 * sz_c) / area
    j = (Ixx - 2.0 * ixx_c) + (Izz - 2.0 * izz_c) - area * zc * zc
    sub = width * min(draft, height) - 2.0 * a_c   # the bilge (r <= draft) lies under the still water
    return area, zc, j, sub


def _sample_path(segments, n):
    """``n`` points, equally spaced by arc length from the start (included) to the end (excluded), along
    a path of segments ("line", (x0, z0), (x1, z1)) and ("arc", (cx, cz), radius, angle0, angle1)."""
    lens = []
    for sg in segments:
        if sg[0] == "line":
            lens.append(math.hypot(sg[2][0] - sg[1][0], sg[2][1] - sg[1][1]))
        else:
            lens.append(abs(sg[4] - sg[3]) * sg[2])
    cum = np.concatenate(([0.0], np.cumsum(lens)))
    s = cum[-1] * np.arange(n) / n
    xs, zs = np.empty(n), np.empty(n)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(segments) - 1)
    for i, sg in enumerate(segments):
        m = k == i
        if not m.any():
            continue
        f = (s[m] - cum[i]) / lens[i] if lens[i] > 0 else 0.0 * s[m]
        if sg[0] == "line":
            xs[m] = sg[1][0] + f * (sg[2][0] - sg[1][0])
            zs[m] = sg[1][1] + f * (sg[2][1] - sg[1][1])
        else:
            a = sg[3] + f * (sg[4] - sg[3])
            xs[m] = sg[1][0] + sg[2] * np.cos(a)
            zs[m] = sg[1][1] + sg[2] * np.sin(a)
    return xs, zs


def _rounded_box_rings(x0, R, zb, zt, r, dp, nshell):
    """Boundary particles of a box with rounded bottom corners (half width R, keel zb, top zt, bilge
    radius r; the outline dp/2 outside the outer row): ``nshell`` rings, ring k on the outline moved
    (k + 1/2) dp inwards (its bilge radius r - (k + 1/2) dp, a sharp corner once that falls below dp/4),
    each piece between sharp corners sampled at the spacing nearest dp, so every row is dp from the
    next along the wall's normal, round the bilge too.  Returns x, z (rest frame)."""
    xs, zs = [], []
    for k in range(nshell):
        e = dp * (0.5 + k)
        Rk, zbk, ztk, rk = R - e, zb + e, zt - e, r - e
        if Rk < 0.25 * dp or ztk - zbk < -0.25 * dp:
            break
        if Rk < 0.75 * dp or ztk - zbk < 0.75 * dp:   # the core is a line of particles
            n = max(1, int(round(max(2 * Rk, ztk - zbk) / dp)) + 1)
            if 2 * Rk >= ztk - zbk:
                xs.append(np.linspace(-Rk, Rk, n)), zs.append(np.full(n, 0.5 * (zbk + ztk)))
            else:
                xs.append(np.zeros(n)), zs.append(np.linspace(zbk, ztk, n))
            break
        rk = rk if rk >= 0.25 * dp else 0.0
        tr, tl = (Rk, ztk), (-Rk, ztk)
        pieces = [[("line", tr, tl)]]
        if rk > 0.0:
            pieces.append([("line", tl, (-Rk, zbk + rk)),
                           ("arc", (-Rk + rk, zbk + rk), rk, math.pi, 1.5 * math.pi),
                           ("line", (-Rk + rk, zbk), (Rk - rk, zbk)),
                           ("arc", (Rk - rk, zbk + rk), rk, 1.5 * math.pi, 2.0 * math.pi),
                           ("line", (Rk, zbk + rk), tr)])
        else:
            bl, br = (-Rk, zbk), (Rk, zbk)
            pieces += [[("line", tl, bl)], [("line", bl, br)], [("line", br, tr)]]
        for segs in pieces:
            length = sum(math.hypot(sg[2][0] - sg[1][0], sg[2][1] - sg[1][1]) if sg[0] == "line"
                         else abs(sg[4] - sg[3]) * sg[2] for sg in segs)
            px, pz = _sample_path(segs, max(1, int(round(length / dp))))
            xs.append(px), zs.append(pz)
    return x0 + np.concatenate(xs), np.concatenate(zs)
