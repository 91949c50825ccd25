"""Tests of the second-order irregular sea (wavecouple.services.waves.second_order, Jonswap(order=2)).

Every assertion compares with a reference that does not share the code under test:
Stokes' second-order wave (Dean & Dalrymple 1991, and wavecouple.services.waves.stokes.Stokes2),
Longuet-Higgins & Stewart's (1962) bound long wave, the deep-water limit of
Longuet-Higgins (1963) / Tayfun (1980), the free-surface conditions themselves
(finite differences of the evaluated fields), an explicit pair-by-pair sum, and a
direct Airy sum for order=1.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import wavecouple.services.waves.second_order as so
from wavecouple.services.waves import Jonswap, make_wave, solve_dispersion
from wavecouple.services.waves.base import cosh_ratio, sinh_cosh_ratio
from wavecouple.services.waves.stokes import Stokes2

G = 9.81

# the linear sea (theory="jonswap", H=0.1, T=2, d=1, defaults) at x = (-3, 0.5, 7) m, t = 1.25 s,
# recorded from the code before order=2 was added
RECORDED_ETA = [0.0009695352861687507, 0.03640079509762659, 0.02182856303306232]
RECORDED_PHIS = [0.01530967016889398, -0.00454896556959444, -0.09110046891848086]


def component(kd: float, depth: float = 1.0):
    """(σ (rad/s), k (rad/m)) of a free wave with k·d = kd."""
    k = kd / depth
    return math.sqrt(G * k * math.tanh(kd)), k


# ------------------------------------------------------------ a. self-interaction
@pytest.mark.parametrize("kd", [0.5, 1.0, 2.0, 5.0])
def test_self_interaction_is_stokes2_second_harmonic(kd):
    """i = j sum term = Stokes 2nd-order second harmonic (η and Φ), to 1e-10 relative.

    G+ has no cancellation (round-off ~1e-16); H+ is a difference of O(σ³) terms
    that cancel as 1/sinh² kd, so its relative round-off grows like e^{2kd}·1e-16
    (~1e-12 at kd = 5): 1e-10 holds with margin at every kd here."""
    d, a = 1.0, 0.01
    s, k = component(kd, d)
    gp, hp = so.sum_transfer(s, k, s, k, d, G)
    st = Stokes2(height=2 * a, period=2 * math.pi / s, depth=d)
    textbook = k * a * a * math.cosh(kd) * (2 + math.cosh(2 * kd)) / (4 * math.sinh(kd) ** 3)
    assert abs(gp * a * a / textbook - 1) < 1e-10
    assert abs(gp * a * a / st._E[1] - 1) < 1e-10
    # Φ2 = (3/32) H² σ cosh 2k(z+d) / sinh⁴ kd sin 2θ; Stokes2 stores it as P2 C2(z)
    assert abs(hp * a * a / st._P[1] - 1) < 1e-10


@pytest.mark.parametrize("current,direction", [(0.0, +1), (0.2, -1)])
def test_single_component_sea_is_stokes2(current, direction):
    """A one-component order=2 sea is Stokes2 (phase-shifted by ψ/ω): η, Φ, u, w, Φ̃.

    Same field through the whole evaluation path (factorised depth functions,
    Doppler shift, mirroring); round-off only: 1e-13 of the linear amplitudes."""
    w = make_wave(theory="jonswap", height=0.05, period=1.7, depth=0.6, n_components=1,
                  f_range=(0.9, 1.1), order=2, current=current, direction=direction)
    a = float(w.amplitudes[0])
    st = Stokes2(height=2 * a, period=1.7, depth=0.6, current=current, direction=direction)
    shift = w.phases[0] / w.omegas[0]
    x = np.linspace(0.0, 3.0, 17)[:, None]
    t = np.linspace(0.0, 2.0, 5)[None, :]
    scale_p = G * a / st.sigma
    assert np.max(np.abs(w.eta(x, t) - st.eta(x, t - shift))) < 1e-13 * a
    for z in (-0.6, -0.2, 0.0):
        assert np.max(np.abs(w.potential(x, z, t) - st.potential(x, z, t - shift))) < 1e-13 * scale_p
        u, v = w.velocity(x, z, t)
        us, vs = st.velocity(x, z, t - shift)
        assert max(np.max(np.abs(u - us)), np.max(np.abs(v - vs))) < 1e-13 * a * st.sigma
    assert np.max(np.abs(w.phi_surface(x, t) - st.phi_surface(x, t - shift))) < 1e-13 * scale_p


# ------------------------------------------------------ b. bound long wave (LH&S)
@pytest.mark.parametrize("kd", [0.5, 1.0, 1.5])
def test_difference_limit_is_longuet_higgins_stewart(kd):
    """Δω → 0: the pair's difference term 2 a1 a2 G− cos(θ1 − θ2) tends to
    Longuet-Higgins & Stewart (1962): −g a1 a2 (2 c_g/c − ½)/(g d − c_g²) cos(θ1 − θ2).

    The finite-Δω transfer function differs from the limit by O(Δω/ω): required
    < 1 % at Δω/ω = 1e-3 (measured ~0.1 %) and ten times smaller at 1e-4."""
    d = 1.0
    s, k = component(kd, d)
    c = s / k
    cg = 0.5 * c * (1 + 2 * kd / math.sinh(2 * kd))
    lhs = -G * (2 * cg / c - 0.5) / (G * d - cg * cg)
    errs = []
    for rel in (1e-3, 1e-4):
        s2 = s * (1 + rel)
        k2 = solve_dispersion(s2, d, G)
        gm, _ = so.difference_transfer(s2, k2, s, k, d, G)
        gm_rev, _ = so.difference_transfer(s, k, s2, k2, d, G)
        assert abs(gm - gm_rev) < 1e-12 * abs(gm)          # G− is symmetric
        errs.append(abs(2 * gm / lhs - 1))
    assert errs[0] < 1e-2
    assert errs[1] < 0.2 * errs[0]


# --------------------------------------------------------------- c. deep water
def test_deep_water_limit():
    """kd → ∞ (here k_min d = 40, e^{−2kd} ~ 1e-35): G± = ±|k_m ± k_n|/4 (Longuet-Higgins
    1963; Tayfun 1980: η2 = ¼ ΣΣ a_m a_n [(k_m + k_n) cos(θ_m + θ_n) − |k_m − k_n| cos(θ_m − θ_n)]),
    the sum potential vanishes and H−_mn = −σ_m/2 for σ_m > σ_n (derived limit, see
    the module docstring).  Round-off only: 1e-12."""
    d = 400.0
    sig = np.linspace(1.0, 4.0, 7)                      # k = σ²/g: 0.10 … 1.6 rad/m
    k = solve_dispersion(sig, d, G)
    assert k.min() * d > 40
    sm, km, sn, kn = sig[:, None], k[:, None], sig[None, :], k[None, :]
    gp, hp = so.sum_transfer(sm, km, sn, kn, d, G)
    gm, hm = so.difference_transfer(sm, km, sn, kn, d, G)
    assert np.max(np.abs(gp / ((km + kn) / 4) - 1)) < 1e-12
    off = ~np.eye(sig.size, dtype=bool)
    assert np.max(np.abs(gm[off] / (-np.abs(km - kn) / 4)[off] - 1)) < 1e-12
    assert np.all(np.diag(gm) == 0) and np.all(np.diag(hm) == 0)
    assert np.max(np.abs(hp)) < 1e-12 * sig.max()
    lower = np.tril(off)
    assert np.max(np.abs(hm[lower] / (-0.5 * np.broadcast_to(sm, hm.shape)[lower]) - 1)) < 1e-12
    assert np.max(np.abs(hm + hm.T)) < 1e-15                # antisymmetric


# -------------------------------------------------- d. free-surface conditions
def _residuals(w, x, t, a):
    """(max |η_t + u η_x − w| / (σ_p a), max |Φ_t + ½|u|² + gη − C| / (g a)) on z = η, a
    fixed amplitude scale a (m), with 4th-order central differences in x and t
    (steps 1e-3 L_p, 1e-3 T_p)."""
    hx, ht = 1e-3 * w.wavelength, 1e-3 * w.period

    def d4(f, h):
        return (8 * (f(h) - f(-h)) - (f(2 * h) - f(-2 * h))) / (12 * h)

    e = w.eta(x, t)
    u, v = w.velocity(x, e, t)
    et = d4(lambda h: w.eta(x, t + h), ht)
    ex = d4(lambda h: w.eta(x + h, t), hx)
    pt = d4(lambda h: w.potential(x, e, t + h), ht)
    sig = w.omega - w.k * w.current * w.direction
    kin = np.max(np.abs(et + u * ex - v)) / (sig * a)
    dyn = np.max(np.abs(pt + 0.5 * (u * u + v * v) + w.g * e - w.bernoulli)) / (w.g * a)
    return kin, dyn


@pytest.mark.parametrize("current,direction", [(0.0, +1), (0.15, -1)])
def test_free_surface_residual_orders(current, direction):
    """3-component sea at k_p d ≈ 1: halving the amplitudes divides the combined
    kinematic + dynamic residual by ≈ 8 with order=2 (O(ε³) left) and by ≈ 4 with
    order=1 (O(ε²)).  Steepness k a ≤ 0.04, so the next order shifts the ratios by a
    few per cent; finite-difference error ~1e-12 ≪ residuals (≥ 1e-6).  Also checks
    the Bernoulli constant C (a wrong C would leave O(ε²))."""
    x = np.linspace(0.0, 4.0, 48)[:, None]
    t = np.array([0.0, 0.41, 1.3])[None, :]
    ratios = {}
    for order in (1, 2):
        res = []
        for hs in (0.04, 0.02):
            w = Jonswap(height=hs, period=1.5, depth=0.5, n_components=3, f_range=(0.7, 1.6),
                        current=current, direction=direction, order=order)
            res.append(_residuals(w, x, t, 0.01))
        kin = res[0][0] / res[1][0]
        dyn = res[0][1] / res[1][1]
        both = max(res[0]) / max(res[1])
        ratios[order] = (kin, dyn, both)
    for r in ratios[2]:
        assert 6.5 < r < 9.5, ratios
    for r in ratios[1]:
        assert 3.3 < r < 4.7, ratios
    assert np.all(np.array(ratios[1]) > 0)


def test_velocity_is_gradient_of_potential_and_solenoidal():
    """u = ∂Φ/∂x, w = ∂Φ/∂z and u_x + w_z = 0 by central differences (h = 1e-5 m: error
    ~1e-10 of the velocity scale) for the full second-order field."""
    w = make_wave(theory="jonswap", height=0.08, period=1.6, depth=0.7, n_components=24, order=2)
    x = np.linspace(0.0, 5.0, 9)[:, None]
    z = np.linspace(-0.7, 0.04, 6)[None, :]
    t, h = 0.9, 1e-5
    u, v = w.velocity(x, z, t)
    ux = (w.potential(x + h, z, t) - w.potential(x - h, z, t)) / (2 * h)
    wz = (w.potential(x, z + h, t) - w.potential(x, z - h, t)) / (2 * h)
    scale = np.max(np.abs(u))
    assert np.max(np.abs(u - ux)) < 1e-8 * scale and np.max(np.abs(v - wz)) < 1e-8 * scale
    div = ((w.velocity(x + h, z, t)[0] - w.velocity(x - h, z, t)[0])
           + (w.velocity(x, z + h, t)[1] - w.velocity(x, z - h, t)[1])) / (2 * h)
    assert np.max(np.abs(div)) < 1e-7 * scale * w.k


# ------------------------------------------------ evaluation against a pair loop
def _pair_loop(w, x, z, t):
    """η2, φ2, u2, w2 by an explicit loop over the ordered pairs (m, n), with the
    base module's overflow-free cosh/sinh ratios."""
    b, a, k, d = w._bound, w.amplitudes, w.wavenumbers, w.depth
    th = w._theta(x, t)
    shape = np.broadcast_shapes(th.shape[:-1], np.shape(z))
    out = [np.zeros(shape) for _ in range(4)]
    for m in range(k.size):
        for n in range(k.size):
            for sign, gg, hh in ((1, b.g_plus, b.h_plus), (-1, b.g_minus, b.h_minus)):
                if sign < 0 and m == n:
                    continue
                kk = k[m] + sign * k[n]
                ph = th[..., m] + sign * th[..., n]
                aa = a[m] * a[n]
                c = cosh_ratio(abs(kk), z, d)
                out[0] = out[0] + aa * gg[m, n] * np.cos(ph)
                out[1] = out[1] + aa * hh[m, n] * c * np.sin(ph)
                out[2] = out[2] + aa * hh[m, n] * c * kk * w.direction * np.cos(ph)
                out[3] = out[3] + aa * hh[m, n] * abs(kk) * sinh_cosh_ratio(abs(kk), z, d) * np.sin(ph)
    return out


@pytest.mark.parametrize("depth,limit,span", [(1.0, so.EXP_LIMIT, so.EXP_SPAN), (1.0, 0.0, 1e-3),
                                               (300.0, so.EXP_LIMIT, so.EXP_SPAN)])
def test_fast_evaluation_matches_pair_loop(depth, limit, span, monkeypatch):
    """The factorised bilinear-form evaluation equals the explicit pair loop to 1e-12:
    the single-product path (d = 1 m), the blockwise path forced with every component
    in its own block, and the blockwise path it takes by itself in deep water
    (k d up to ~2700)."""
    monkeypatch.setattr(so, "EXP_LIMIT", limit)
    monkeypatch.setattr(so, "EXP_SPAN", span)
    w = make_wave(theory="jonswap", height=0.1, period=2.0, depth=depth, n_components=20, order=2,
                  current=0.1, direction=-1)
    w1 = make_wave(theory="jonswap", height=0.1, period=2.0, depth=depth, n_components=20,
                   current=0.1, direction=-1)
    x = np.linspace(-2.0, 3.0, 7)[:, None]
    z = np.array([-depth, -0.5 * depth, -0.3, -0.05, 0.0, 0.06])[None, :]
    t = 0.37
    ref = _pair_loop(w, x, z, t)
    got = [w.eta(x + 0 * z, t) - w1.eta(x + 0 * z, t), w.potential(x, z, t) - w1.potential(x, z, t)]
    u, v = w.velocity(x, z, t)
    u1, v1 = w1.velocity(x, z, t)
    got += [u - u1, v - v1]
    for g_, r_ in zip(got, ref):
        assert np.max(np.abs(g_ - r_)) < 1e-12 * np.max(np.abs(r_))


# ------------------------------------------------------------- e. order=1 as before
@pytest.mark.parametrize("current,direction", [(0.0, +1), (0.2, -1)])
def test_order1_is_the_airy_sum(current, direction):
    """order=1 (the default) is the plain Airy superposition (direct sum here, 1e-13)
    and make_wave's default and order=1 give identical arrays."""
    kw = dict(theory="jonswap", height=0.1, period=2.0, depth=1.0, n_components=32, seed=3,
              current=current, direction=direction)
    w = make_wave(**kw)
    assert w.order == 1
    w1 = make_wave(order=1, **kw)
    x = np.linspace(-3.0, 7.0, 21)[:, None]
    t = np.linspace(0.0, 5.0, 4)[None, :]
    z = -0.3
    a, k, om, ps = w.amplitudes, w.wavenumbers, w.omegas, w.phases
    sig = om - k * current * direction
    th = k * direction * x[..., None] - om * t[..., None] + ps
    eta = np.sum(a * np.cos(th), axis=-1)
    ch = np.cosh(k * (z + 1.0)) / np.cosh(k * 1.0)
    sh = np.sinh(k * (z + 1.0)) / np.cosh(k * 1.0)
    phi = current * x + np.sum(G * a / sig * ch * np.sin(th), axis=-1)
    u = current + direction * np.sum(G * a * k / sig * ch * np.cos(th), axis=-1)
    v = np.sum(G * a * k / sig * sh * np.sin(th), axis=-1)
    assert np.max(np.abs(w.eta(x, t) - eta)) < 1e-13
    assert np.max(np.abs(w.potential(x, z, t) - phi)) < 1e-13
    uu, vv = w.velocity(x, z, t)
    assert np.max(np.abs(uu - u)) < 1e-13 and np.max(np.abs(vv - v)) < 1e-13
    for f in ("eta", "phi_surface"):
        assert np.array_equal(getattr(w, f)(x, t), getattr(w1, f)(x, t))
    assert np.array_equal(w.velocity(x, z, t)[0], w1.velocity(x, z, t)[0])


def test_order1_numbers_from_before_second_order():
    """Values of the linear sea recorded before order=2 existed (relative 1e-14)."""
    w = make_wave(theory="jonswap", height=0.1, period=2.0, depth=1.0)
    x = np.array([-3.0, 0.5, 7.0])
    recorded_eta = np.array(RECORDED_ETA)
    recorded_phis = np.array(RECORDED_PHIS)
    assert np.max(np.abs(w.eta(x, 1.25) / recorded_eta - 1)) < 1e-14
    assert np.max(np.abs(w.phi_surface(x, 1.25) / recorded_phis - 1)) < 1e-14


# --------------------------------------------------------------- API and shapes
def test_make_wave_order_argument():
    w = make_wave(theory="jonswap", height=0.1, period=2.0, depth=1.0, n_components=16, order=2)
    assert isinstance(w, Jonswap) and w.order == 2
    with pytest.raises(ValueError, match="jonswap"):
        make_wave(theory="stokes2", height=0.1, period=2.0, depth=1.0, order=2)
    with pytest.raises(ValueError, match="order"):
        make_wave(theory="jonswap", height=0.1, period=2.0, depth=1.0, order=3)


def test_second_order_shapes_and_deep_water():
    w = make_wave(theory="jonswap", height=0.1, period=2.0, depth=1.0, n_components=16, order=2)
    x = np.linspace(0, 1, 5)
    t = np.linspace(0, 1, 3)[:, None]
    assert w.eta(x, t).shape == (3, 5) and w.phi_surface(x, t).shape == (3, 5)
    u, v = w.velocity(x[:, None], np.linspace(-1, 0, 4)[None, :], 0.2)
    assert u.shape == v.shape == (5, 4)
    assert np.ndim(w.eta(0.1, 0.2)) == 0
    assert np.isclose(w.phi_surface(0.3, 0.2), w.potential(0.3, w.eta(0.3, 0.2), 0.2), rtol=1e-14)
    wd = make_wave(theory="jonswap", height=0.1, period=2.0, depth=500.0, order=2)   # k d up to ~4500
    xd = np.linspace(0, wd.wavelength, 9)
    assert np.all(np.isfinite(wd.eta(xd, 0.1))) and np.all(np.isfinite(wd.phi_surface(xd, 0.1)))
    assert all(np.all(np.isfinite(c)) for c in wd.velocity(xd, np.array([[-1.0], [-499.0]]), 0.1))


def test_ramped_sea_is_the_sea_of_scaled_amplitudes():
    """The generation zone's ramped target: ramped(x, t, r) is the second-order sea whose amplitudes are r
    times the sea's (first-order terms × r, bound terms × r²), i.e. the sea of height r·Hs, to round-off;
    at r = 1 it is the sea itself; order 1 is r times the linear sea."""
    x = np.linspace(0.0, 20.0, 41)
    sea = dict(theory="jonswap", period=2.0, depth=0.6, gamma=3.3, seed=4, n_components=32)
    w = make_wave(height=0.06, order=2, **sea)
    for r in (0.0, 0.3, 0.8, 1.0):
        e, p = w.ramped(x, 7.0, r)
        ws = make_wave(height=0.06 * r, order=2, **sea) if r > 0 else None
        if ws is None:
            assert np.all(e == 0) and np.all(p == 0)
            continue
        assert np.allclose(e, ws.eta(x, 7.0), rtol=0, atol=1e-14)
        assert np.allclose(p, ws.phi_surface(x, 7.0), rtol=0, atol=1e-14)
    w1 = make_wave(height=0.06, order=1, **sea)
    e, p = w1.ramped(x, 7.0, 0.4)
    assert np.array_equal(e, 0.4 * w1.eta(x, 7.0)) and np.array_equal(p, 0.4 * w1.phi_surface(x, 7.0))
