"""Linear heave of a floating 2D section in finite depth: a radiation–diffraction reference.

The WEC case (issue 6) compares two SPH models of one buoy; this module gives what linear potential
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

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ValueError(f"Section.shape = {self.shape!r}: use one of {', '.join(SHAPES)}")
        if not (self.width > 0 and self.draft > 0):
            raise ValueError(f"Section: width = {self.width} m and draft = {self.draft} m must both be > 0")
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

    @property
    def area(self) -> float:
        """Submerged area, m² (ρ · area is the floating mass per unit width)."""
        R = 0.5 * self.width
        if self.shape == "box":
            return self.width * self.draft
        if self.shape == "cylinder-hemisphere":
            return self.width * (self.draft - R) + 0.5 * math.pi * R * R
        _, _, th = self._cap()  # circle: the segment below z = 0
        return R * R * (th - math.sin(th) * math.cos(th))

    def outline(self, panel: float) -> np.ndarray:
        """Hull vertices, (n, 2), from the right waterline point (+W/2, 0) round the underside to the
        left one (−W/2, 0), at most about ``panel`` apart."""
        R = 0.5 * self.width
        if self.shape == "circle":
            _, c, th = self._cap()
            n = max(8, int(math.ceil(2 * th * R / panel)))
            a = np.linspace(th, -th, n + 1)  # angle from the downward vertical: +θ is the right waterline
            return np.column_stack([R * np.sin(a), c - R * np.cos(a)])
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


def heave_response(section: Section, *, omega: float, depth: float, rho: float = 1000.0, g: float = 9.81,
                   panel: float | None = None, panel_far: float | None = None,
                   half_length: float | None = None) -> HeaveResponse:
    """Added mass, radiation damping, excitation and RAO of ``section`` in heave at ``omega`` (rad/s) in
    water of ``depth`` (m).  ``panel``: panel length on the hull and next to it (default width/40);
    ``panel_far``: on the free surface away from the body and on the bed (default wavelength/60);
    ``half_length``: the truncated domain's half width (default: 2 wavelengths and at least 4 depths
    beyond the body)."""
    if not (omega > 0 and depth > section.draft):
        raise ValueError(f"heave_response: omega = {omega} rad/s must be > 0 and depth = {depth} m must exceed "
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
    x, z = mid[:, 0], mid[:, 1]

    def outgoing(phi: np.ndarray, side: int) -> complex:
        """Complex η amplitude of the wave ``phi`` sends out past the end ``side`` (+1 right, −1 left),
        phased at x = 0: φ → −(i g A/ω) cosh k(z+d)/cosh kd · e^{ik|x|} there, projected on that mode."""
        sel = (kind == "end") & (side * x > 0)
        md = np.cosh(k * (z[sel] + depth)) / np.cosh(k * depth)
        c = np.sum(phi[sel] * md * length[sel]) / np.sum(md * md * length[sel])
        return complex(c * 1j * omega / g * np.exp(-1j * k * abs(x[sel][0])))

    eta3 = outgoing(phi3, +1)  # the radiated wave per unit heave velocity (symmetric: the same leftwards)
    cg = 0.5 * omega / k * (1 + 2 * k * depth / math.sinh(2 * k * depth))
    damping_flux = 2 * rho * g * cg * abs(eta3) ** 2
    # diffraction of a unit incident wave (body fixed)
    ch = np.cosh(k * (z + depth)) / np.cosh(k * depth)
    sh = np.sinh(k * (z + depth)) / np.cosh(k * depth)
    phiI = -1j * g / omega * ch * np.exp(1j * k * x)
    qI = (1j * k * phiI) * normal[:, 0] + (-1j * g / omega * k * sh * np.exp(1j * k * x)) * normal[:, 1]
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
