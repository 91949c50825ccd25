"""The equations of the near-field WCSPH model, one small function each
(PySPH style), with its formula and citation: the Wendland C2 kernel and its
gradient, the Tait equation of state, Monaghan's artificial viscosity,
Fourtakas' density diffusion and the symmetric pressure term.

The fused pair terms of :mod:`.interaction` write the pairwise ones out with
1/rho precomputed and in float32; the kernel, its gradient and the EOS are
called as they stand (mDBC, the probes, the integrator).
"""
from __future__ import annotations

import math

from numba import njit, prange

from .layout import C, FM, IR, P, RHO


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


@njit(cache=True, fastmath=FM, inline="always")
def eos_row(F, i, rho0, b, c0, gamma):
    F[P, i] = tait_pressure(F[RHO, i], rho0, b, gamma)
    F[C, i] = sound_speed(F[RHO, i], rho0, c0, gamma)
    F[IR, i] = 1.0 / F[RHO, i]


@njit(parallel=True, fastmath=FM, cache=True)
def eos(F, I, n, rho0, b, c0, gamma):
    """Pressure and sound speed of every particle from its density (Tait)."""
    for i in prange(n):
        eos_row(F, i, rho0, b, c0, gamma)
