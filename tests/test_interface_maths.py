"""Unit tests of the broker's interface maths (services/coupling/interface.py).

Every test compares against an independent reference: hand-computed values,
analytic solutions written out here (not taken from wavecouple.services.waves), a
scipy.solve_ivp trajectory, or a convergence rate.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wavecouple.services.coupling.interface import (feedback_surface, relax_surface, relax_weights, savgol_surface,
                                       savgol_window, smoothing_length, surface_potential, update_layers)

G = 9.81


# --------------------------------------------------------------------------- analytic waves (own)


def _wavenumber(T: float, d: float) -> float:
    w = 2 * np.pi / T
    k = w * w / G
    for _ in range(100):
        f = G * k * np.tanh(k * d) - w * w
        k -= f / (G * np.tanh(k * d) + G * k * d / np.cosh(k * d) ** 2)
    return k


def _stokes(H: float, T: float, d: float, second_order: bool):
    """Airy (second_order=False) or finite-depth Stokes-2 (Dean & Dalrymple 1991, eqs. 11.43, 11.47):
    η = a cos θ + (k a²/4) cosh kd (2 + cosh 2kd)/sinh³ kd cos 2θ,
    Φ = (aω/k) cosh k(z+d)/sinh kd sin θ + (3/8) a² ω cosh 2k(z+d)/sinh⁴ kd sin 2θ,  θ = kx − ωt."""
    k = _wavenumber(T, d)
    w = 2 * np.pi / T
    a = H / 2
    A1 = a * w / (k * np.sinh(k * d))
    A2 = 3 / 8 * a * a * w / np.sinh(k * d) ** 4 if second_order else 0.0
    E2 = k * a * a / 4 * np.cosh(k * d) * (2 + np.cosh(2 * k * d)) / np.sinh(k * d) ** 3 if second_order else 0.0

    def eta(x, t):
        th = k * x - w * t
        return a * np.cos(th) + E2 * np.cos(2 * th)

    def phi(x, z, t):
        th = k * x - w * t
        return A1 * np.cosh(k * (z + d)) * np.sin(th) + A2 * np.cosh(2 * k * (z + d)) * np.sin(2 * th)

    def vel(x, z, t):
        th = k * x - w * t
        u = A1 * k * np.cosh(k * (z + d)) * np.cos(th) + 2 * k * A2 * np.cosh(2 * k * (z + d)) * np.cos(2 * th)
        ww = A1 * k * np.sinh(k * (z + d)) * np.sin(th) + 2 * k * A2 * np.sinh(2 * k * (z + d)) * np.sin(2 * th)
        return u, ww

    return eta, phi, vel


# --------------------------------------------------------------------------- relaxation, eq. 5


def test_smoothing_length():
    assert smoothing_length(0.01) == pytest.approx(0.016970562748, rel=1e-12)  # 1.2·√2·0.01


def test_relax_weights_hand_values():
    x = np.array([19.9, 20.0, 20.125, 20.25, 20.5, 22.5, 24.5, 24.75, 24.875, 25.0, 25.1])
    w = relax_weights(x, 20.0, 25.0, 0.5)
    # eq. 5 by hand: ((x − x_edge)/L)^3.5 with s = 0.25, 0.5 → 0.25^3.5 = 2^-7 = 0.0078125, 0.5^3.5 = 0.0883883476
    expected = [0.0, 0.0, 0.0078125, 0.08838834764831845, 1.0, 1.0, 1.0, 0.08838834764831845, 0.0078125, 0.0, 0.0]
    np.testing.assert_allclose(w, expected, rtol=1e-12, atol=0)  # closed form: only round-off


def test_relax_weights_zero_length_and_errors():
    np.testing.assert_array_equal(relax_weights([19.0, 20.0, 22.0, 25.0, 26.0], 20.0, 25.0, 0.0), [0, 1, 1, 1, 0])
    with pytest.raises(ValueError):
        relax_weights([1.0], 2.0, 1.0, 0.1)
    with pytest.raises(ValueError):
        relax_weights([1.0], 0.0, 1.0, -0.1)


def test_relax_surface_blend():
    x = np.linspace(20.0, 25.0, 51)
    sph = np.full_like(x, 0.03)
    ff = np.full_like(x, -0.01)
    eta = relax_surface(x, 20.0, 25.0, 0.5, sph, ff)
    assert eta[0] == -0.01 and eta[-1] == -0.01           # edges: far field exactly
    np.testing.assert_allclose(eta[5:46], 0.03, rtol=0, atol=1e-15)  # beyond L = 0.5 m inside: SPH exactly
    # x = 20.2: s = 0.4, w = 0.4^3.5 = 0.0404771; η = w·0.03 + (1 − w)(−0.01)
    w = 0.4 ** 3.5
    assert eta[2] == pytest.approx(w * 0.03 + (1 - w) * -0.01, rel=1e-12)
    # leading time axis broadcasts
    eta2 = relax_surface(x, 20.0, 25.0, 0.5, np.stack([sph, sph]), np.stack([ff, ff]))
    np.testing.assert_array_equal(eta2[1], eta)


# --------------------------------------------------------------------------- Savitzky–Golay filter


def test_savgol_window_rule():
    assert savgol_window(0.1, 0.017) == 1        # dx > h: no-op
    assert savgol_window(0.01, 0.017) == 5       # m = 1 → 3 points, raised to polyorder + 2 → 5 (odd)
    assert savgol_window(0.002, 0.02) == 21      # m = 10 → 2m + 1
    assert savgol_window(0.002, 0.02, polyorder=4) == 21
    assert savgol_window(0.01, 0.02, polyorder=4) == 7  # m = 2 → 5 < 6 → 7


def test_savgol_long_wave_kept_zigzag_removed():
    dp = 0.01
    h = smoothing_length(dp)                     # 0.01697 m
    dx = h / 10                                  # a fine SPH-surface sampling, window 21 points
    x = 20.0 + dx * np.arange(int(5.0 / dx))
    m = savgol_window(dx, h) // 2
    inner = slice(m, -m)                         # points whose window lies inside the zone
    lam = 5.6                                    # wave II wavelength, λ/h ≈ 330
    long_wave = 0.04 * np.cos(2 * np.pi * x / lam + 0.3)
    f = savgol_surface(x, long_wave, h)
    # a quadratic fit over ±h of a cosine errs by ≈ (2πh/λ)^4 a ~ 1e-8 a; 0.1 % is the brief's bound
    assert np.max(np.abs(f[inner] - long_wave[inner])) < 1e-3 * 0.04
    assert np.max(np.abs(f - long_wave)) < 1e-3 * 0.04   # also at the one-sided ends
    zig = 0.002 * (-1.0) ** np.arange(x.size)
    fz = savgol_surface(x, long_wave + zig, h) - f
    # grid-scale zigzag: the 21-point polyorder-2 filter passes ≈ 0.07 of it at Nyquist; > 90 % removed
    assert np.max(np.abs(fz[inner])) < 0.1 * 0.002
    # a feature of wavelength h itself: stop band, ≤ 0.25 of its amplitude survives
    bump = 0.002 * np.cos(2 * np.pi * x / h)
    fb = savgol_surface(x, bump, h)
    assert np.max(np.abs(fb[inner])) < 0.25 * 0.002


def test_savgol_noop_when_grid_coarser_than_h():
    x = np.arange(20.0, 25.0001, 0.1)
    eta = np.random.default_rng(1).normal(size=x.size)
    np.testing.assert_array_equal(savgol_surface(x, eta, smoothing_length(0.01)), eta)
    with pytest.raises(ValueError):
        savgol_surface(np.array([0.0, 0.1, 0.3]), np.zeros(3), 1.0)  # non-uniform grid


def test_feedback_surface_edges_are_far_field():
    x = np.linspace(20.0, 25.0, 501)
    h = 0.05
    rng = np.random.default_rng(2)
    sph = 0.03 + 1e-3 * rng.normal(size=x.size)
    ff = np.full_like(x, 0.02)
    out = feedback_surface(x, sph, ff, 20.0, 25.0, 0.5, h)
    assert out[0] == 0.02 and out[-1] == 0.02   # w = 0 at the edges: exact far-field value
    np.testing.assert_array_equal(out[100:401], savgol_surface(x, sph, h)[100:401])


# --------------------------------------------------------------------------- surface potential, eq. 4


def _phi_error(second_order: bool, dx: float, t: float = 0.37) -> float:
    eta, phi, vel = _stokes(0.08, 2.0, 1.0, second_order)   # wave II of Table II
    x = np.arange(20.0, 25.0 + dx / 2, dx)                 # zone 20–25 m
    e = eta(x, t)
    u, w = vel(x, e, t)
    exact = phi(x, e, t)                                    # Φ̃ = Φ(x, η(x, t), t)
    est = surface_potential(x, u, w, e, exact[0])
    return float(np.max(np.abs(est - exact)) / np.max(np.abs(exact)))


@pytest.mark.parametrize("second_order", [False, True], ids=["airy", "stokes2"])
def test_surface_potential_accuracy_and_order(second_order):
    errs = np.array([_phi_error(second_order, dx) for dx in (0.1, 0.05, 0.025)])
    # at the coupling grid dx = 0.1 m (56 points per wavelength) the spline scheme gives ≈ 7e-7 of the
    # Φ̃ amplitude; 1e-5 leaves an order of magnitude for platform differences
    assert errs[0] < 1e-5
    orders = np.log2(errs[:-1] / errs[1:])
    # 4th-order scheme (cubic-spline derivative and antiderivative): observed 4.2–4.4; ±0.5 around 4
    assert np.all(np.abs(orders - 4.0) < 0.5), orders


def test_surface_potential_trivial_cases():
    x = np.linspace(0.0, 1.0, 11)
    # uniform u, flat surface: Φ̃ = Φ̃_0 + u x exactly (a spline integrates a constant exactly)
    np.testing.assert_allclose(surface_potential(x, np.full(11, 0.5), np.zeros(11), np.zeros(11), 2.0),
                               2.0 + 0.5 * x, rtol=0, atol=1e-14)
    # three points: trapezoid fallback, linear integrand exact
    x3 = np.array([0.0, 0.5, 1.0])
    np.testing.assert_allclose(surface_potential(x3, x3, np.zeros(3), np.zeros(3), 0.0), x3 ** 2 / 2, atol=1e-14)


# --------------------------------------------------------------------------- layer positions, eq. 3


def _piston_max_error(method: str, dt: float, U=0.05, T=2.0) -> float:
    """Max |x_n − (U/ω) sin ωt_n| over one period for u(t) = U cos ωt, x(0) = 0.

    The max over the period, not the value at t = T: a left Riemann sum of a full
    period of cos is exact, so Euler's end-of-period error is round-off and says
    nothing about its order."""
    w = 2 * np.pi / T
    n = int(round(T / dt))
    x = np.zeros(3)
    u_prev = None
    err = 0.0
    for i in range(n):
        u = np.full(3, U * np.cos(w * i * dt))
        x = update_layers(x, u, dt, u_prev=u_prev, method=method)
        u_prev = u
        err = max(err, float(np.max(np.abs(x - U / w * np.sin(w * (i + 1) * dt)))))
    return err


@pytest.mark.parametrize("method,order", [("euler", 1.0), ("ab2", 2.0)])
def test_layers_piston_order(method, order):
    dts = (0.05, 0.025, 0.0125)                       # 0.05 s = the coupling step of the shipped scenes
    errs = np.array([_piston_max_error(method, dt) for dt in dts])
    observed = np.log2(errs[:-1] / errs[1:])
    # asymptotic orders 1 and 2; the brief's tolerance ±0.3 (measured 1.00 and 2.00)
    assert np.all(np.abs(observed - order) < 0.3), observed
    # error constants from the leading truncation terms: Euler is a left Riemann sum, error
    # (dt/2)(u(t) − u(0)), max U·dt; AB2's global error ≈ (5/12) dt² (x''(t) − x''(0)), max (5/12) U ω dt².
    # Within 5 % (higher-order terms at dt = 0.05 s, ω dt = 0.16)
    U, w = 0.05, np.pi
    ref = U * dts[0] if method == "euler" else 5 / 12 * U * w * dts[0] ** 2
    assert errs[0] == pytest.approx(ref, rel=0.05)


def test_layers_lagrangian_x_dependent():
    """u(x, t) = U cos(kx − ωt) sampled at the layer's current position (a particle of a
    progressive wave, with its Stokes drift): compare with a tight solve_ivp trajectory."""
    U, T, lam = 0.2, 2.0, 5.6
    w, k = 2 * np.pi / T, 2 * np.pi / lam

    def u(x, t):
        return U * np.cos(k * x - w * t)

    x0 = np.array([0.0, 0.3, 1.0])
    tend = 3 * T
    ref = solve_ivp(lambda t, x: u(x, t), (0.0, tend), x0, rtol=1e-12, atol=1e-14, dense_output=True)

    def run(method, dt):
        n = int(round(tend / dt))
        x, u_prev, err = x0.copy(), None, 0.0
        for i in range(n):
            un = u(x, i * dt)
            x = update_layers(x, un, dt, u_prev=u_prev, method=method)
            u_prev = un
            err = max(err, float(np.max(np.abs(x - ref.sol((i + 1) * dt)))))
        return err

    e_eu = np.array([run("euler", dt) for dt in (0.05, 0.025)])
    e_ab = np.array([run("ab2", dt) for dt in (0.05, 0.025)])
    # measured at dt = 0.05 s: Euler 1.1e-2 m, AB2 1.0e-3 m: AB2 at least 5× better (margin 2×)
    assert e_ab[0] < e_eu[0] / 5
    assert np.log2(e_eu[0] / e_eu[1]) == pytest.approx(1.0, abs=0.3)
    assert np.log2(e_ab[0] / e_ab[1]) == pytest.approx(2.0, abs=0.3)


def test_update_layers_first_step_and_errors():
    x = np.array([0.0, 0.1])
    np.testing.assert_allclose(update_layers(x, np.array([1.0, 2.0]), 0.1, method="ab2"), [0.1, 0.3], atol=1e-15)
    np.testing.assert_allclose(update_layers(x, np.array([1.0, 2.0]), 0.1, u_prev=np.array([0.0, 1.0])),
                               [0.15, 0.35], atol=1e-15)   # (3·1 − 0)/2·0.1, 0.1 + (3·2 − 1)/2·0.1
    with pytest.raises(ValueError, match="heun"):
        update_layers(x, x, 0.1, method="heun")
    with pytest.raises(ValueError):
        update_layers(x, np.zeros(3), 0.1)


def test_layer_restoring_bounds_a_steady_drift_and_spares_the_wave():
    """dx/dt = u − x/τ: a constant drift u_d saturates at u_d·τ (discrete fixed point
    u_d·dt·e^{−dt/τ}/(1 − e^{−dt/τ}) = u_d(τ − dt/2) + O(dt²/τ)); an oscillation U cos ωt keeps
    the analytic amplitude (U/ω)/√(1 + (ωτ)^−2) of the linear filter, to the scheme's O(dt) accuracy."""
    from wavecouple.services.coupling.interface import update_layers

    dt, tau, ud = 0.05, 8.0, 0.03
    x = np.zeros(1)
    for _ in range(4000):  # 200 s = 25 τ
        x = update_layers(x, np.full(1, ud), dt, method="euler", restoring_s=tau)
    assert x[0] == pytest.approx(ud * (tau - dt / 2), rel=1e-3)
    U, T = 0.2, 2.0
    w = 2 * np.pi / T
    x, up, xs = np.zeros(1), None, []
    for n in range(int(40 * T / dt)):
        u = np.full(1, U * np.cos(w * n * dt))
        x = update_layers(x, u, dt, u_prev=up, method="ab2", restoring_s=tau)
        up = u
        xs.append(x[0])
    tail = np.array(xs[-int(5 * T / dt):])
    amp = 0.5 * (tail.max() - tail.min())
    assert amp == pytest.approx(U / w / np.sqrt(1 + (w * tau) ** -2), rel=0.01)
    assert abs(tail.mean()) < 0.01 * U / w  # no drift of the mean
    with pytest.raises(ValueError, match="restoring_s"):
        update_layers(np.zeros(2), np.zeros(2), dt, restoring_s=0.0)
