"""Linear heave of a floating 2D section in finite depth: a radiation–diffraction reference.

The WEC case compares two SPH models of one buoy; this module gives what linear potential
flow says of the same section, independently of SPH: added mass a, radiation damping b and the
heave excitation force F per unit width, hence the heave response amplitude operator

    ξ / A = F / (C − ω² (m + a) − i ω b),      C = ρ g W  (W the waterplane width),

the undamped natural period T_n = 2π √((m + a(ω_n)) / C) and the radiation damping ratio
ζ = b / (2 (m + a) ω_n) to set beside a free-decay test.  Viscosity, flow separation and the
wave's nonlinearity are left out: near resonance they lower the response.

Method.  Time factor e^{−iωt}; Φ = Re{φ e^{−iωt}}, η = Re{A e^{i(kx−ωt)}} for the incident wave,
φ_I = −(i g A / ω) cosh k(z+d) / cosh kd · e^{ikx}.  The fluid between x = −L and +L is bounded by
the free surface (∂φ/∂n = ω²/g φ), the bed (∂φ/∂n = 0), the wetted hull and two vertical ends
where ∂φ/∂n = i k φ (exact for the outgoing progressive mode; the ends are far enough that the
evanescent modes, decaying as e^{−k_1 |x|} with k_1 d > π/2, have died out).  Green's third identity
with the free-space source G = −ln r / 2π is collocated at the midpoints of straight panels
(constant φ and ∂φ/∂n per panel, both panel integrals in closed form):

    ½ φ_i = Σ_j [ G_ij ∂φ/∂n_j − H_ij φ_j ].

On the hull ∂φ/∂n = n_z (heave at unit velocity, n out of the fluid) for the radiation problem and
∂φ_S/∂n = −∂φ_I/∂n for the scattered wave.  The pressure is p = iωρφ; it pushes on the hull along n
(out of the fluid, into the body), so the heave force is F = iωρ ∫ φ n_z ds.  Radiation force at unit
velocity: iωa − b.

Sway, heave and roll (:func:`motion_response`).  The same solve with the hull's generalised normals
n_1 = n_x (sway), n_3 = n_z (heave) and n_5 = x n_z − (z − z_G) n_x (roll, counter-clockwise about the
centre of mass at (0, z_G)) gives the added-mass and damping matrices and the excitation of the
degrees of freedom a scene's body has (``surge`` is the section's sway, ``pitch`` its roll), and the
motions from [C − ω² (M + A) − i ω B] ξ = F with M = diag(m, m, I_G), C_33 = ρ g W and
C_55 = ρ g (W³/12 + S (z_B − z_G)) = ρ g S GM (S the submerged area, z_B its centroid); a degree of
freedom left out is held (its row and column dropped), as a rig that restrains it does.

Checks (tests/waves/test_floating.py): a harmonic function satisfies the discrete identity; b from
the pressure equals b from the radiated wave's energy flux, 2 ρ g c_g |A_3|²; a fixed body scatters
without loss, |R|² + |T|² = 1; the Haskind relation; and the answers converge with the panel size.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .linear import solve_dispersion

SHAPES = ("box", "circle", "cylinder-hemisphere")


@dataclass(frozen=True)
class Section:
    """The wetted part of a 2D floating section at rest, centred on x = 0, in the shapes of the
    near field's ``BodySpec`` (services/nearfield/geometry.py).  Lengths in m.

    ``cylinder-hemisphere``: vertical sides of width ``width`` down to a semicircular bottom of
    radius width/2, the lowest point at z = −``draft``; ``box``: a rectangle; ``circle``: a circle of
    diameter ``width`` floating at ``draft`` (≤ width)."""

    shape: str
    width: float
    draft: float
    bilge_radius: float = 0.0   # m, box only: the two bottom corners rounded

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ValueError(f"Section.shape = {self.shape!r}: use one of {', '.join(SHAPES)}")
        if not (self.width > 0 and self.draft > 0):
            raise ValueError(f"Section: width = {self.width} m and draft = {self.draft} m must both be > 0")
        if self.bilge_radius < 0 or (self.bilge_radius > 0 and self.shape != "box"):
            raise ValueError(f"Section.bilge_radius = {self.bilge_radius} m: must be >= 0, and applies to a box only "
                             f"(shape {self.shape!r})")
        if self.bilge_radius > min(0.5 * self.width, self.draft):
            raise ValueError(f"Section.bilge_radius = {self.bilge_radius} m exceeds half the width or the draft "
                             f"({min(0.5 * self.width, self.draft):g} m)")
        if self.shape == "cylinder-hemisphere" and self.draft < 0.5 * self.width:
            raise ValueError(f"Section: a cylinder-hemisphere needs draft ≥ width/2 = {0.5 * self.width} m "
                             f"(got {self.draft} m)")
        if self.shape == "circle" and self.draft > self.width:
            raise ValueError(f"Section: a circle's draft {self.draft} m exceeds its diameter {self.width} m")

    def _cap(self) -> tuple[float, float, float]:
        """A circle's (R, c, θ): radius, centre height above the waterline, and the half-angle of the
        submerged arc measured from the bottom."""
        R = 0.5 * self.width
        c = R - self.draft
        return R, c, math.acos(max(-1.0, min(1.0, c / R)))

    @property
    def waterplane(self) -> float:
        """Waterplane width W, m (hydrostatic stiffness C = ρ g W per unit width)."""
        if self.shape == "circle":
            R, _, th = self._cap()
            return 2.0 * R * math.sin(th)
        return self.width

    def _submerged(self) -> tuple[float, float]:
        """(area, m², centroid height z_B, m) of the submerged part, one formula per shape."""
        R = 0.5 * self.width
        if self.shape == "box":
            if self.bilge_radius > 0:
                from ..nearfield.geometry import rounded_box_area   # the near field's section: one formula
                return rounded_box_area(self.width, self.draft, self.draft, self.bilge_radius)[:2]
            return self.width * self.draft, -0.5 * self.draft
        if self.shape == "cylinder-hemisphere":
            h = self.draft - R                      # upright part above the half disc
            a1, a2 = self.width * h, 0.5 * math.pi * R * R
            return a1 + a2, (a1 * (-0.5 * h) + a2 * (-h - 4 * R / (3 * math.pi))) / (a1 + a2)
        _, c, th = self._cap()  # circle segment: centroid 4 R sin³θ / (3 (2θ − sin 2θ)) below the centre
        return (R * R * (th - math.sin(th) * math.cos(th)),
                c - 4 * R * math.sin(th) ** 3 / (3 * (2 * th - math.sin(2 * th))))

    @property
    def area(self) -> float:
        """Submerged area, m² (ρ · area is the floating mass per unit width)."""
        return self._submerged()[0]

    @property
    def buoyancy_centre(self) -> float:
        """z_B, m: the height of the submerged area's centroid (negative, z = 0 at the waterline)."""
        return self._submerged()[1]

    def outline(self, panel: float) -> np.ndarray:
        """Hull vertices, (n, 2), from the right waterline point (+W/2, 0) round the underside to the
        left one (−W/2, 0), at most about ``panel`` apart."""
        R = 0.5 * self.width
        if self.shape == "circle":
            _, c, th = self._cap()
            n = max(8, int(math.ceil(2 * th * R / panel)))
            a = np.linspace(th, -th, n + 1)  # angle from the downward vertical: +θ is the right waterline
            return np.column_stack([R * np.sin(a), c - R * np.cos(a)])
        if self.shape == "box" and self.bilge_radius > 0:
            r, h = self.bilge_radius, self.draft
            side = np.linspace(0.0, r - h, max(1, int(math.ceil((h - r) / panel))) + 1) if h > r else np.zeros(1)
            na = max(4, int(math.ceil(0.5 * math.pi * r / panel)))
            a = np.linspace(0.0, 0.5 * math.pi, na + 1)   # from the side's foot round the bilge to the bottom
            arc_r = np.column_stack([R - r + r * np.cos(a), r - h - r * np.sin(a)])
            nb = max(1, int(math.ceil((self.width - 2 * r) / panel))) if self.width > 2 * r else 0
            bot = np.linspace(R - r, r - R, nb + 1)
            right = np.column_stack([np.full_like(side, R), side])
            bottom = np.column_stack([bot, np.full_like(bot, -h)])
            arc_l = np.column_stack([-arc_r[::-1, 0], arc_r[::-1, 1]])
            left = np.column_stack([np.full_like(side, -R), side[::-1]])
            parts = [right, arc_r[1:]] + ([bottom[1:]] if nb else []) + [arc_l[1:], left[1:]]
            return np.vstack(parts)
        if self.shape == "box":
            h = self.draft
            side = np.linspace(0.0, -h, max(2, int(math.ceil(h / panel))) + 1)
            bot = np.linspace(R, -R, max(2, int(math.ceil(self.width / panel))) + 1)
            right = np.column_stack([np.full_like(side, R), side])
            bottom = np.column_stack([bot, np.full_like(bot, -h)])
            left = np.column_stack([np.full_like(side, -R), side[::-1]])
            return np.vstack([right, bottom[1:], left[1:]])
        h = self.draft - R  # vertical sides
        ns = max(1, int(math.ceil(h / panel))) if h > 0 else 0
        zc = -h
        na = max(8, int(math.ceil(math.pi * R / panel)))
        a = np.linspace(0.0, math.pi, na + 1)  # from the right side's foot around the bottom to the left
        arc = np.column_stack([R * np.cos(a), zc - R * np.sin(a)])
        if ns:
            side = np.linspace(0.0, zc, ns + 1)
            right = np.column_stack([np.full(ns + 1, R), side])
            left = np.column_stack([np.full(ns + 1, -R), side[::-1]])
            return np.vstack([right, arc[1:], left[1:]])
        return arc


@dataclass(frozen=True)
class HeaveResponse:
    """Linear heave of a floating section at one frequency (per unit width; SI units)."""

    omega: float            # rad/s
    k: float                # wavenumber, 1/m
    depth: float            # m
    mass: float             # kg/m: ρ × submerged area (floating)
    stiffness: float        # N/m²: ρ g W
    added_mass: float       # kg/m
    damping: float          # N s/m²: from the hull pressure
    damping_flux: float     # N s/m²: from the radiated wave's energy flux, 2 ρ g c_g |A_3|² (a check)
    excitation: complex     # N/m per m of incident amplitude (phase against η_I at x = 0)
    haskind: complex        # the same from the Haskind relation (a check)
    reflection_fixed: complex    # R of the body held fixed (η amplitude, phased at x = 0)
    transmission_fixed: complex  # T of the body held fixed
    radiated: complex       # η amplitude of the wave radiated each way per unit heave velocity, s
    panels: int

    def rao(self, extra_damping: float = 0.0) -> complex:
        """ξ / A: heave amplitude per incident wave amplitude (phase against η_I at x = 0).
        ``extra_damping`` (N s/m², per unit width) adds a linear damping the potential flow lacks, e.g.
        the part of a measured free decay's damping above the radiation damping."""
        return self.excitation / (self.stiffness - self.omega ** 2 * (self.mass + self.added_mass)
                                  - 1j * self.omega * (self.damping + extra_damping))

    def reflection(self, extra_damping: float = 0.0) -> complex:
        """R of the freely heaving body: the fixed body's plus its radiated wave (velocity −iωξ)."""
        return self.reflection_fixed + (-1j * self.omega * self.rao(extra_damping)) * self.radiated

    def transmission(self, extra_damping: float = 0.0) -> complex:
        """T of the freely heaving body."""
        return self.transmission_fixed + (-1j * self.omega * self.rao(extra_damping)) * self.radiated


def _panel_integrals(p: np.ndarray, a: np.ndarray, b: np.ndarray, normal: np.ndarray):
    """G_ij = −1/2π ∫ ln r ds and H_ij = −1/2π ∫ ∂(ln r)/∂n_q ds over straight panels a_j→b_j seen from
    points p_i, in closed form (n_q the panel's normal, out of the fluid)."""
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    t = d / length[:, None]
    rel = a[None, :, :] - p[:, None, :]                              # a − p
    u1 = rel[..., 0] * t[None, :, 0] + rel[..., 1] * t[None, :, 1]   # along the panel
    v = rel[..., 0] * normal[None, :, 0] + rel[..., 1] * normal[None, :, 1]  # distance along its normal
    u2 = u1 + length[None, :]
    small = np.abs(v) < 1e-12 * length[None, :]
    vs = np.where(small, 1.0, v)

    def prim(u):  # ∫ ln √(u² + v²) du
        r2 = u * u + v * v
        with np.errstate(divide="ignore", invalid="ignore"):
            lg = np.where(r2 > 0, 0.5 * np.log(np.where(r2 > 0, r2, 1.0)), 0.0)
        return u * lg - u + np.where(small, 0.0, v * np.arctan(u / vs))

    G = -(prim(u2) - prim(u1)) / (2 * math.pi)
    H = np.where(small, 0.0, -(np.arctan(u2 / vs) - np.arctan(u1 / vs)) / (2 * math.pi))
    return G, H


def _boundary(section: Section, depth: float, half_length: float, panel: float, panel_far: float):
    """Panels (start, end, kind) around the fluid, counter-clockwise (fluid on the left)."""
    R = 0.5 * section.waterplane
    hull = section.outline(panel)        # right waterline → left waterline
    if abs(hull[0, 0] - R) > 1e-9 or abs(hull[-1, 0] + R) > 1e-9:
        raise AssertionError("hull outline must run from +W/2 to −W/2 at z = 0")

    def outward(x0, x1):  # |x| from the hull x0 to the end x1 (> x0): panels growing 5 % a panel from
        xs, h = [x0], panel   # ``panel`` to ``panel_far``, then even; the last one shortened to fit
        while xs[-1] + h < x1 - 0.5 * h:
            xs.append(xs[-1] + h)
            h = min(1.05 * h, panel_far)
        xs.append(x1)
        return np.asarray(xs)

    L = half_length
    pts, kinds = [], []

    def add(seg, kind):
        for q0, q1 in zip(seg[:-1], seg[1:]):
            pts.append((q0, q1))
            kinds.append(kind)

    nb = max(4, int(math.ceil(2 * L / panel_far)))
    xb = np.linspace(-L, L, nb + 1)
    add(np.column_stack([xb, np.full_like(xb, -depth)]), "bed")          # bed, left → right
    ne = max(4, int(math.ceil(depth / panel)))
    ze = np.linspace(-depth, 0.0, ne + 1)
    add(np.column_stack([np.full_like(ze, L), ze]), "end")                # right end, up
    xr = outward(R, L)[::-1]
    add(np.column_stack([xr, np.zeros_like(xr)]), "surface")              # free surface, right part, leftwards
    add(hull, "hull")                                                      # hull, right → left (under the body)
    xl = -outward(R, L)
    add(np.column_stack([xl, np.zeros_like(xl)]), "surface")              # free surface, left part
    add(np.column_stack([np.full_like(ze, -L), ze[::-1]]), "end")         # left end, down
    a = np.array([p[0] for p in pts])
    b = np.array([p[1] for p in pts])
    return a, b, np.array(kinds)


def _assemble(section: Section, omega: float, depth: float, g: float, panel, panel_far, half_length, who: str):
    """The boundary-integral system of the fluid around ``section`` at ``omega``: wavenumber k, panel kinds,
    lengths, normals (out of the fluid), midpoints, the matrix A = ½ I + H − G κ of the Robin conditions and
    G (see :func:`heave_response` for the panel sizes and the domain)."""
    if not (omega > 0 and depth > section.draft):
        raise ValueError(f"{who}: omega = {omega} rad/s must be > 0 and depth = {depth} m must exceed "
                         f"the draft {section.draft} m")
    k = solve_dispersion(omega, depth, g)
    wavelength = 2 * math.pi / k
    panel = panel or section.width / 40.0
    panel_far = panel_far or max(panel, wavelength / 60.0)
    L = half_length or (0.5 * section.waterplane + max(2.0 * wavelength, 4.0 * depth))
    a, b, kind = _boundary(section, depth, L, panel, panel_far)
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    normal = np.column_stack([d[:, 1], -d[:, 0]]) / length[:, None]  # right of travel = out of the fluid (ccw)
    mid = 0.5 * (a + b)
    G, H = _panel_integrals(mid, a, b, normal)
    n = len(mid)
    # Robin part ∂φ/∂n = κ φ on the free surface and the ends
    kappa = np.zeros(n, complex)
    kappa[kind == "surface"] = omega ** 2 / g
    kappa[kind == "end"] = 1j * k
    A = 0.5 * np.eye(n) + H - G * kappa[None, :]
    return k, kind, length, normal, mid, A, G


def _outgoing(phi, side, kind, mid, length, k, depth, omega, g) -> complex:
    """Complex η amplitude of the wave ``phi`` sends out past the end ``side`` (+1 right, −1 left),
    phased at x = 0: φ → −(i g A/ω) cosh k(z+d)/cosh kd · e^{ik|x|} there, projected on that mode."""
    x, z = mid[:, 0], mid[:, 1]
    sel = (kind == "end") & (side * x > 0)
    md = np.cosh(k * (z[sel] + depth)) / np.cosh(k * depth)
    c = np.sum(phi[sel] * md * length[sel]) / np.sum(md * md * length[sel])
    return complex(c * 1j * omega / g * np.exp(-1j * k * abs(x[sel][0])))


def _incident(mid, normal, k, depth, omega, g):
    """The unit incident wave's potential φ_I and its normal derivative ∂φ_I/∂n at the panel midpoints."""
    x, z = mid[:, 0], mid[:, 1]
    ch = np.cosh(k * (z + depth)) / np.cosh(k * depth)
    sh = np.sinh(k * (z + depth)) / np.cosh(k * depth)
    phiI = -1j * g / omega * ch * np.exp(1j * k * x)
    qI = (1j * k * phiI) * normal[:, 0] + (-1j * g / omega * k * sh * np.exp(1j * k * x)) * normal[:, 1]
    return phiI, qI


def heave_response(section: Section, *, omega: float, depth: float, rho: float = 1000.0, g: float = 9.81,
                   panel: float | None = None, panel_far: float | None = None,
                   half_length: float | None = None) -> HeaveResponse:
    """Added mass, radiation damping, excitation and RAO of ``section`` in heave at ``omega`` (rad/s) in
    water of ``depth`` (m).  ``panel``: panel length on the hull and next to it (default width/40);
    ``panel_far``: on the free surface away from the body and on the bed (default wavelength/60);
    ``half_length``: the truncated domain's half width (default: 2 wavelengths and at least 4 depths
    beyond the body)."""
    k, kind, length, normal, mid, A, G = _assemble(section, omega, depth, g, panel, panel_far, half_length,
                                                   "heave_response")
    n = len(mid)
    hull = kind == "hull"
    nz = normal[:, 1]

    def solve(q_hull: np.ndarray) -> np.ndarray:
        q = np.zeros(n, complex)
        q[hull] = q_hull
        return np.linalg.solve(A, G @ q)

    # radiation at unit heave velocity
    phi3 = solve(nz[hull])
    F3 = 1j * omega * rho * np.sum(phi3[hull] * nz[hull] * length[hull])
    added, damping = F3.imag / omega, -F3.real
    def outgoing(phi: np.ndarray, side: int) -> complex:
        return _outgoing(phi, side, kind, mid, length, k, depth, omega, g)

    eta3 = outgoing(phi3, +1)  # the radiated wave per unit heave velocity (symmetric: the same leftwards)
    cg = 0.5 * omega / k * (1 + 2 * k * depth / math.sinh(2 * k * depth))
    damping_flux = 2 * rho * g * cg * abs(eta3) ** 2
    # diffraction of a unit incident wave (body fixed)
    phiI, qI = _incident(mid, normal, k, depth, omega, g)
    phiS = solve(-qI[hull])
    Fexc = 1j * omega * rho * np.sum((phiI + phiS)[hull] * nz[hull] * length[hull])
    # Haskind: F = iωρ ∫_hull (φ_I ∂φ_3/∂n − φ_3 ∂φ_I/∂n) ds (∫ φ_S ∂φ_3/∂n = ∫ φ_3 ∂φ_S/∂n by reciprocity)
    Fh = 1j * omega * rho * np.sum((phiI[hull] * nz[hull] - phi3[hull] * qI[hull]) * length[hull])
    return HeaveResponse(omega=omega, k=k, depth=depth, mass=rho * section.area, stiffness=rho * g * section.waterplane,
                         added_mass=added, damping=damping, damping_flux=damping_flux, excitation=complex(Fexc),
                         haskind=complex(Fh), reflection_fixed=outgoing(phiS, -1),
                         transmission_fixed=1.0 + outgoing(phiS, +1), radiated=eta3, panels=n)


def natural_period(section: Section, *, depth: float, rho: float = 1000.0, g: float = 9.81,
                   panel: float | None = None) -> tuple[float, float]:
    """(T_n, ζ): the undamped heave period, where ω² (m + a(ω)) = C (secant iterations on ω, from
    the dry-mass frequency), and the radiation damping ratio b / (2 (m + a) ω_n) there."""
    C = rho * g * section.waterplane
    m = rho * section.area

    def f(w):
        r = heave_response(section, omega=w, depth=depth, rho=rho, g=g, panel=panel)
        return w * w * (m + r.added_mass) - C, r

    w0 = math.sqrt(C / m)
    f0, r = f(w0)
    w1 = math.sqrt(C / (m + r.added_mass))
    for _ in range(20):
        f1, r = f(w1)
        if abs(f1) < 1e-6 * C or f1 == f0:
            break
        w0, f0, w1 = w1, f1, w1 - f1 * (w1 - w0) / (f1 - f0)
    return 2 * math.pi / w1, r.damping / (2 * (m + r.added_mass) * w1)


# the scene's degrees of freedom of a 2D section: surge is its sway, pitch its roll (beam sea)
DOFS = ("surge", "heave", "pitch")


@dataclass(frozen=True)
class MotionResponse:
    """Linear motions of a floating section at one frequency, in the degrees of freedom ``dofs`` (the
    others held), per unit width; SI units: translations m, rotation rad (counter-clockwise, x right, z up)
    about the centre of mass (0, ``zg``).  Matrices are (n, n) over ``dofs``, vectors (n,)."""

    omega: float              # rad/s
    k: float                  # 1/m
    depth: float              # m
    dofs: tuple               # names from DOFS
    zg: float                 # m, centre of mass (and rotation centre) height, z = 0 at the waterline
    mass: np.ndarray          # kg/m (translations), kg m²/m (rotation): diag(m, m, I_G)
    stiffness: np.ndarray     # N/m² (heave), N m/m per rad (roll): C_33 = ρ g W, C_55 = ρ g S GM
    added_mass: np.ndarray
    damping: np.ndarray       # radiation damping, from the hull pressure
    excitation: np.ndarray    # complex, per m of incident amplitude (phase against η_I at x = 0)
    radiated_right: np.ndarray  # complex η amplitude radiated to x → +∞ per unit velocity of each dof
    radiated_left: np.ndarray   # ... and to x → −∞
    reflection_fixed: complex
    transmission_fixed: complex
    gm: float                 # m, metacentric height of the roll: C_55 / (ρ g S)
    panels: int

    def _index(self, dof: str) -> int:
        if dof not in self.dofs:
            raise KeyError(f"dof {dof!r} is not among this response's {self.dofs}")
        return self.dofs.index(dof)

    def rao(self, extra_damping=None) -> np.ndarray:
        """ξ / A per dof (complex; m/m, rad/m).  ``extra_damping``: a dict dof -> linear damping (N s/m² or
        N m s/m per rad) added to the radiation damping's diagonal, e.g. what a free decay shows beyond it."""
        B = self.damping.copy()
        for d, v in (extra_damping or {}).items():
            i = self._index(d)
            B[i, i] += float(v)
        Z = self.stiffness - self.omega ** 2 * (self.mass + self.added_mass) - 1j * self.omega * B
        return np.linalg.solve(Z, self.excitation)

    def amplitude(self, dof: str, extra_damping=None) -> float:
        """|ξ_dof| / A (m/m or rad/m)."""
        return float(abs(self.rao(extra_damping)[self._index(dof)]))

    def reflection(self, extra_damping=None) -> complex:
        """R of the moving body: the fixed body's plus the waves its motions (velocity −iωξ) radiate upstream."""
        return self.reflection_fixed + complex(np.sum(-1j * self.omega * self.rao(extra_damping) * self.radiated_left))

    def transmission(self, extra_damping=None) -> complex:
        """T of the moving body."""
        return self.transmission_fixed + complex(np.sum(-1j * self.omega * self.rao(extra_damping)
                                                        * self.radiated_right))


def section_mass(section: Section, *, mass: float | None = None, kg: float | None = None,
                 radius_of_gyration: float | None = None, rho: float = 1000.0) -> tuple[float, float, float]:
    """(m kg/m, z_G m, I_G kg m²/m) of a floating section: ``mass`` or ρ × submerged area; the centre of mass
    ``kg`` above the keel, else the submerged area's centroid; ``radius_of_gyration`` about it, else that of
    the submerged area (a floating uniform half: a guess the caller should replace with the body's own)."""
    m = rho * section.area if mass is None else float(mass)
    zg = section.buoyancy_centre if kg is None else -section.draft + float(kg)
    if radius_of_gyration is not None:
        return m, zg, m * float(radius_of_gyration) ** 2
    # the submerged area's polar radius of gyration about zg, by fine sampling of its outline's interior
    pts = section.outline(section.width / 400.0)
    from matplotlib.path import Path as _P
    s = section.width / 400.0
    xs = np.arange(-0.5 * section.width + 0.5 * s, 0.5 * section.width, s)
    zs = np.arange(-section.draft + 0.5 * s, 0.0, s)
    X, Z = np.meshgrid(xs, zs)
    inside = _P(np.vstack([pts, pts[:1]])).contains_points(np.column_stack([X.ravel(), Z.ravel()]))
    j = np.mean(X.ravel()[inside] ** 2 + (Z.ravel()[inside] - zg) ** 2)
    return m, zg, m * float(j)


def motion_response(section: Section, *, omega: float, depth: float, dofs=("heave",), mass: float | None = None,
                    kg: float | None = None, radius_of_gyration: float | None = None, rho: float = 1000.0,
                    g: float = 9.81, panel: float | None = None, panel_far: float | None = None,
                    half_length: float | None = None) -> MotionResponse:
    """Added mass, radiation damping and excitation matrices and the motions of ``section`` in the
    degrees of freedom ``dofs`` (any of :data:`DOFS`; the others held) at ``omega`` (rad/s) in water of
    ``depth`` (m), the rotation about the centre of mass (``section_mass``: ``mass``, ``kg``,
    ``radius_of_gyration``).  Panels and domain as :func:`heave_response`."""
    dofs = tuple(dofs)
    bad = [d for d in dofs if d not in DOFS]
    if bad or not dofs or len(set(dofs)) != len(dofs):
        raise ValueError(f"motion_response: dofs = {dofs!r} must be distinct names from {DOFS}")
    m, zg, inertia = section_mass(section, mass=mass, kg=kg, radius_of_gyration=radius_of_gyration, rho=rho)
    k, kind, length, normal, mid, A, G = _assemble(section, omega, depth, g, panel, panel_far, half_length,
                                                   "motion_response")
    n = len(mid)
    hull = kind == "hull"
    x, z = mid[:, 0], mid[:, 1]
    gen = {"surge": normal[:, 0], "heave": normal[:, 1], "pitch": x * normal[:, 1] - (z - zg) * normal[:, 0]}
    N = np.column_stack([gen[d] for d in dofs])           # generalised normals, (panels, n)
    Q = np.zeros((n, len(dofs)), complex)
    Q[hull] = N[hull]
    phi = np.linalg.solve(A, G @ Q)                        # radiation at unit velocity of each dof
    w = (N[hull] * length[hull, None])                     # ∫ (·) n_i ds weights
    F = 1j * omega * rho * (w.T @ phi[hull])               # F[i, j]: force i from dof j's unit velocity
    added, damping = F.imag / omega, -F.real
    phiI, qI = _incident(mid, normal, k, depth, omega, g)
    q = np.zeros(n, complex)
    q[hull] = -qI[hull]
    phiS = np.linalg.solve(A, G @ q)
    Fexc = 1j * omega * rho * (w.T @ (phiI + phiS)[hull])
    S, zb, W = section.area, section.buoyancy_centre, section.waterplane
    c55 = rho * g * (W ** 3 / 12.0 + S * (zb - zg))
    Mdiag = {"surge": m, "heave": m, "pitch": inertia}
    Cdiag = {"surge": 0.0, "heave": rho * g * W, "pitch": c55}
    right = np.array([_outgoing(phi[:, j], +1, kind, mid, length, k, depth, omega, g) for j in range(len(dofs))])
    left = np.array([_outgoing(phi[:, j], -1, kind, mid, length, k, depth, omega, g) for j in range(len(dofs))])
    return MotionResponse(omega=omega, k=k, depth=depth, dofs=dofs, zg=zg,
                          mass=np.diag([Mdiag[d] for d in dofs]).astype(float),
                          stiffness=np.diag([Cdiag[d] for d in dofs]).astype(float),
                          added_mass=added, damping=damping, excitation=Fexc, radiated_right=right,
                          radiated_left=left, reflection_fixed=_outgoing(phiS, -1, kind, mid, length, k, depth, omega, g),
                          transmission_fixed=1.0 + _outgoing(phiS, +1, kind, mid, length, k, depth, omega, g),
                          gm=c55 / (rho * g * S), panels=n)


def natural_period_dof(section: Section, dof: str, *, depth: float, mass: float | None = None,
                       kg: float | None = None, radius_of_gyration: float | None = None, rho: float = 1000.0,
                       g: float = 9.81, panel: float | None = None) -> tuple[float, float]:
    """(T_n s, ζ): the undamped natural period of ``dof`` ("heave" or "pitch", the others held), where
    ω² (M + a(ω)) = C (secant iterations on ω from the dry frequency), and its radiation damping ratio
    b / (2 (M + a) ω_n) there."""
    if dof not in ("heave", "pitch"):
        raise ValueError(f"natural_period_dof: dof = {dof!r} has no restoring force; use 'heave' or 'pitch'")

    def f(w):
        r = motion_response(section, omega=w, depth=depth, dofs=(dof,), mass=mass, kg=kg,
                            radius_of_gyration=radius_of_gyration, rho=rho, g=g, panel=panel)
        M, a, C = r.mass[0, 0], r.added_mass[0, 0], r.stiffness[0, 0]
        return w * w * (M + a) - C, r

    r0 = f(1.0)[1]
    M, C = r0.mass[0, 0], r0.stiffness[0, 0]
    if not C > 0:
        raise ValueError(f"natural_period_dof: the section's {dof} stiffness {C:.4g} is not positive (GM "
                         f"{r0.gm:.4g} m): it does not float upright")
    w0 = math.sqrt(C / M)
    f0, r = f(w0)
    w1 = math.sqrt(C / (M + r.added_mass[0, 0]))
    for _ in range(20):
        f1, r = f(w1)
        if abs(f1) < 1e-6 * C or f1 == f0:
            break
        w0, f0, w1 = w1, f1, w1 - f1 * (w1 - w0) / (f1 - f0)
    return 2 * math.pi / w1, float(r.damping[0, 0] / (2 * (r.mass[0, 0] + r.added_mass[0, 0]) * w1))


def free_decay(section: Section, dof: str, *, depth: float, offset: float, duration: float, dt: float = 0.005,
               mass: float | None = None, kg: float | None = None, radius_of_gyration: float | None = None,
               rho: float = 1000.0, g: float = 9.81, omegas=None, panel: float | None = None) -> tuple:
    """Linear potential flow's own free decay of ``dof`` ("heave" or "pitch", the others held) released from
    ``offset`` (m or rad) at rest: Cummins' equation (M + A∞) ẍ + ∫₀ᵗ K(t − τ) ẋ(τ) dτ + C x = 0, the
    retardation K(t) = (2/π) ∫ b(ω) cos ωt dω from the radiation damping on ``omegas`` (rad/s; default 0.05
    to 40, denser near the natural frequency; below the first b is held at its value there, as a 2D section's
    heave damping in finite depth tends to a constant, and beyond the last it is taken as 0),
    A∞ = a(ω) + (1/ω) ∫ K(t) sin ωt dt averaged over the grid's upper quarter.  A record to fit as an SPH decay is fitted (the radiation damping is
    frequency dependent: a decay is not exactly a damped cosine of ζ_rad).  Returns (t s, x m or rad)."""
    if dof not in ("heave", "pitch"):
        raise ValueError(f"free_decay: dof = {dof!r}: use 'heave' or 'pitch'")
    tn, _ = natural_period_dof(section, dof, depth=depth, mass=mass, kg=kg, radius_of_gyration=radius_of_gyration,
                               rho=rho, g=g, panel=panel)
    wn = 2 * math.pi / tn
    if omegas is None:
        omegas = np.unique(np.concatenate([np.geomspace(0.05, 0.6 * wn, 14), np.linspace(0.6 * wn, 2.0 * wn, 40),
                                           np.geomspace(2.0 * wn, 40.0, 30)]))
    omegas = np.asarray(omegas, float)
    a = np.empty(omegas.size)
    b = np.empty(omegas.size)
    M = C = None
    for i, w in enumerate(omegas):
        r = motion_response(section, omega=float(w), depth=depth, dofs=(dof,), mass=mass, kg=kg,
                            radius_of_gyration=radius_of_gyration, rho=rho, g=g, panel=panel)
        a[i], b[i] = r.added_mass[0, 0], r.damping[0, 0]
        M, C = r.mass[0, 0], r.stiffness[0, 0]
    omegas, a, b = np.r_[0.0, omegas], np.r_[a[0], a], np.r_[b[0], b]   # b held below the grid
    n = int(math.ceil(duration / dt)) + 1
    t = dt * np.arange(n)
    # K(t) by the trapezoid rule over ω (b → 0 at both ends of the grid)
    K = (2 / math.pi) * np.trapezoid(b[None, :] * np.cos(np.outer(t, omegas)), omegas, axis=1)
    # A∞ from each ω of the upper half of the grid, over a long enough K record (K decays within a few periods)
    tk = np.arange(0.0, max(duration, 20 * tn), dt)
    Kk = (2 / math.pi) * np.trapezoid(b[None, :] * np.cos(np.outer(tk, omegas)), omegas, axis=1)
    hi = omegas >= np.quantile(omegas, 0.75)
    a_inf = float(np.mean([a[i] + np.trapezoid(Kk * np.sin(omegas[i] * tk), tk) / omegas[i]
                           for i in np.flatnonzero(hi)]))
    # time stepping: velocity Verlet on the memory term (its integral by the trapezoid rule over the past)
    x = np.empty(n)
    v = np.empty(n)
    x[0], v[0] = offset, 0.0
    Mt = M + a_inf

    def acc(j):
        mem = np.trapezoid(K[j::-1][:j + 1] * v[:j + 1], dx=dt) if j > 0 else 0.0
        return (-C * x[j] - mem) / Mt

    ac = acc(0)
    for j in range(n - 1):
        x[j + 1] = x[j] + dt * v[j] + 0.5 * dt * dt * ac
        v[j + 1] = v[j] + dt * ac                      # predictor
        a1 = acc(j + 1)
        v[j + 1] = v[j] + 0.5 * dt * (ac + a1)         # corrector
        ac = acc(j + 1)
    return t, x
