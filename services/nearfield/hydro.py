"""Linear (potential-flow) hydrodynamics of a 2D rectangular section, for the
floating-body checks of the near field.

``box_heave_coefficients(omega, width, draft, depth)``: heave added mass a33
and radiation damping b33 (per unit length) of a rectangular box floating in
water of finite depth, by matched eigenfunction expansions (the classical
method of Black, Mei & Bray 1971; see also Zheng, You & Shen 2004, "On the
radiation and diffraction of water waves by a rectangular buoy", Ocean Eng.
31, 1063-1082): under the box, phi = ((z+d)^2 - x^2)/(2s) + a_0 +
sum a_n cosh(lam_n x)/cosh(lam_n b) cos(lam_n (z+d)), lam_n = n pi/s,
s = d - T; outside, one outgoing wave and evanescent modes; phi and phi_x
matched at x = b (phi_x = 0 on the wall above the gap).

Checks (tests/nearfield/test_nf_decay.py): at high frequency and large
depth it tends to half the added mass of the B x 2T double body, 4.754 rho a^2
for a square of half-side a (Wendel 1956; DNV-RP-C205 table A-1 gives
C_A = 1.51 for b/a = 1, i.e. 1.51 pi = 4.74); at omega sqrt(B/2g) = 0.5-1.0
it gives 0.78-0.88 rho B T for B/T = 2 in deep water, in the band of Vugts'
(1968) measurements and computations for that section.

``heave_natural_period``: the undamped natural period from the hydrostatic
stiffness rho g B and M + a33(omega_n), solved for omega_n by fixed point.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

__all__ = ["box_heave_coefficients", "heave_natural_period"]


def _roots(nu, d, n):
    """k0 with nu = k0 tanh(k0 d) and k_m (m = 1..n-1) with nu = -k_m tan(k_m d)."""
    k0 = brentq(lambda k: k * math.tanh(k * d) - nu, 1e-12, nu + 1.0 / d + 10.0 * nu)
    km = [brentq(lambda k: k * math.tan(k * d) + nu, (m - 0.5) * math.pi / d + 1e-12,
                 m * math.pi / d - 1e-12) for m in range(1, n)]
    return k0, np.array(km)


def box_heave_coefficients(omega, width, draft, depth, g=9.81, rho=1000.0, modes=60, quad=400):
    """(a33 kg/m, b33 kg/(m s)) of a box of beam ``width`` and ``draft`` heaving
    at ``omega`` (rad/s) in water of ``depth``; time factor exp(-i omega t)."""
    b, T, d = 0.5 * width, float(draft), float(depth)
    if not 0 < T < d:
        raise ValueError(f"need 0 < draft < depth, got {T}, {d}")
    n = int(modes)
    nu = omega * omega / g
    s = d - T
    k0, km = _roots(nu, d, n)
    zq, wq = np.polynomial.legendre.leggauss(quad)

    def modes_at(z):  # exterior vertical modes, the propagating one scaled by cosh(k0 d)
        z0 = np.exp(k0 * z) * (1.0 + np.exp(-2.0 * k0 * (z + d))) / (1.0 + math.exp(-2.0 * k0 * d))
        return np.vstack([z0] + [np.cos(k * (z + d)) for k in km])

    z2 = -d + 0.5 * d * (zq + 1.0)
    w2 = 0.5 * d * wq
    Nm = (modes_at(z2) ** 2 * w2).sum(axis=1)
    Kx = np.concatenate([[-1j * k0], km])        # phi_II ~ exp(-Kx (x - b)) Z_m(z)
    z1 = -d + 0.5 * s * (zq + 1.0)
    w1 = 0.5 * s * wq
    lam = np.arange(n) * math.pi / s
    C = np.cos(np.outer(lam, z1 + d))
    Cn = (C ** 2 * w1).sum(axis=1)
    Z1 = modes_at(z1)
    M = (C[:, None, :] * Z1[None, :, :] * w1).sum(axis=2)   # int cos_n Z_m over the gap
    P = (C * ((z1 + d) ** 2 - b * b) / (2.0 * s) * w1).sum(axis=1)
    Qp = (-b / s) * (Z1 * w1).sum(axis=1)
    tl = lam * np.tanh(lam * b)
    A = np.zeros((2 * n, 2 * n), complex)
    r = np.zeros(2 * n, complex)
    A[:n, :n] = np.diag(Cn)
    A[:n, n:] = -M
    r[:n] = -P
    A[n:, :n] = -(M.T * tl[None, :])
    A[n:, n:] = np.diag(-Kx * Nm)
    r[n:] = Qp
    a = np.linalg.solve(A, r)[:n]
    integral = ((s * s * b - b ** 3 / 3.0) / (2.0 * s) + a[0] * b
                + np.sum(a[1:] * np.tanh(lam[1:] * b) / lam[1:] * np.cos(lam[1:] * s)))
    F = 2.0 * integral       # int phi dx over the whole bottom, per unit heave velocity
    return float(rho * F.real), float(rho * omega * F.imag)


def heave_natural_period(width, draft, depth, mass=None, g=9.81, rho=1000.0):
    """Undamped heave natural period T_n = 2 pi / omega_n, omega_n^2 = rho g B /
    (M + a33(omega_n)), M = rho B T unless given.  Returns (T_n, a33, b33)."""
    m = rho * width * draft if mass is None else float(mass)
    c = rho * g * width
    w = math.sqrt(c / (2.0 * m))
    a33 = b33 = 0.0
    for _ in range(100):
        a33, b33 = box_heave_coefficients(w, width, draft, depth, g, rho)
        w_new = math.sqrt(c / (m + a33))
        if abs(w_new - w) < 1e-12 * w:
            w = w_new
            break
        w = w_new
    return 2.0 * math.pi / w, a33, b33
