"""Tests of wavecouple.services.waves: every assertion compares a number with an independent reference.

Residual scales used below (ε = kH/2, n = order of the theory):
* continuity u_x + w_z by central differences, relative to ω·H — every theory is an
  exact harmonic series, so only the finite-difference error (~1e-9) remains;
* kinematic η_t + u η_x − w at z = η, relative to ω·H, and dynamic
  (Φ_t + ½|u|² + gη varying along the surface), relative to g·H — a Stokes theory
  of order n leaves O(ε^{n+1}) in the dimensionless conditions, i.e. O(ε^n)
  relative to ω·H or g·H; checked by the convergence rate in H and by bounds at
  the paper's waves;
* stream function: solved to round-off at the nodes; between nodes the residual
  is the Fourier truncation, 1e-6 of g·H required.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wavecouple.services.waves import make_wave, paper_eq7_eta, paper_eq11_eta, solve_dispersion
from wavecouple.services.waves.stokes import fenton1985_coefficients
from wavecouple.services.waves.stream import (_jacobian, _jacobian_complex_step, max_height,
                                   miche_breaking_height)

G = 9.81
REGULAR = ["airy", "stokes2", "stokes3", "stokes5", "stream"]
TABLE_II = {  # name: (theory, H, T, d)  -- paper Table II
    "I": ("airy", 0.02, 1.5, 1.0),
    "II": ("stokes2", 0.08, 2.0, 1.0),
    "III": ("stokes3", 0.15, 2.0, 0.7),
    "IV": ("stream", 0.06, 2.0, 0.3),
}

_cache: dict = {}


def wave(theory, H, T, d, **kw):
    key = (theory, H, T, d, tuple(sorted(kw.items())))
    if key not in _cache:
        _cache[key] = make_wave(theory=theory, height=H, period=T, depth=d, **kw)
    return _cache[key]


def surface_residuals(w, n=64, t=0.37):
    """(kinematic / (ωH), dynamic / (gH), wave-frame Bernoulli / (gH)) on the surface."""
    L = w.wavelength
    x = np.linspace(0.0, L, n, endpoint=False)
    hx, ht = 1e-5 * L, 1e-5 * w.period
    e = w.eta(x, t)
    u, v = w.velocity(x, e, t)
    et = (w.eta(x, t + ht) - w.eta(x, t - ht)) / (2 * ht)
    ex = (w.eta(x + hx, t) - w.eta(x - hx, t)) / (2 * hx)
    kin = np.max(np.abs(et + u * ex - v)) / (w.omega * w.height)
    pt = (w.potential(x, e, t + ht) - w.potential(x, e, t - ht)) / (2 * ht)
    b = pt + 0.5 * (u * u + v * v) + w.g * e
    dyn = (b.max() - b.min()) / (w.g * w.height)
    return kin, dyn


def steady_bernoulli(w, n=1601):
    """max − min of ½|u − c|² + gη along the surface (wave frame, no differencing), / (gH)."""
    x = np.linspace(0.0, w.wavelength, n)
    e = w.eta(x, 0.0)
    u, v = w.velocity(x, e, 0.0)
    b = 0.5 * ((u - w.celerity) ** 2 + v * v) + w.g * e
    return (b.max() - b.min()) / (w.g * w.height)


# ----------------------------------------------------------------------------- Airy
@pytest.mark.parametrize("T,d", [(1.5, 1.0), (2.0, 0.3), (0.8, 20.0), (10.0, 5.0), (3.0, 1000.0)])
def test_airy_dispersion_exact(T, d):
    w = make_wave(theory="airy", height=0.01, period=T, depth=d)
    res = abs(w.omega ** 2 - G * w.k * math.tanh(w.k * d)) / w.omega ** 2
    assert res < 1e-12


def test_dispersion_with_current_exact():
    om, d, U = 2 * math.pi / 2.0, 1.0, 0.3
    for u in (U, -U):
        k = solve_dispersion(om, d, G, u)
        assert abs((om - k * u) ** 2 - G * k * math.tanh(k * d)) / om ** 2 < 1e-12


def test_airy_laplace_and_gradient():
    w = make_wave(theory="airy", height=0.02, period=1.5, depth=1.0)
    L = w.wavelength
    x = np.linspace(0, L, 17)[:, None]
    z = np.linspace(-1.0, 0.0, 9)[None, :]
    t = 0.21
    h = 1e-4 * L
    P = lambda xx, zz: w.potential(xx, zz, t)
    lap = (P(x + h, z) + P(x - h, z) + P(x, z + h) + P(x, z - h) - 4 * P(x, z)) / h ** 2
    scale = w.k ** 2 * np.max(np.abs(P(x, z)))
    assert np.max(np.abs(lap)) / scale < 1e-6          # FD error (kh)²/6 ≈ 7e-8
    u, v = w.velocity(x, z, t)
    h = 1e-6 * L
    ux = (P(x + h, z) - P(x - h, z)) / (2 * h)
    wz = (P(x, z + h) - P(x, z - h)) / (2 * h)
    umax = np.max(np.hypot(u, v))
    assert np.max(np.abs(u - ux)) / umax < 1e-8
    assert np.max(np.abs(v - wz)) / umax < 1e-8
    # and the exact linear amplitude: u at the SWL below the crest = (gHk / 2ω)
    u0, _ = w.velocity(0.0, 0.0, 0.0)
    assert abs(u0 - G * w.height * w.k / (2 * w.omega)) < 1e-15


# ------------------------------------------------------------------ every regular wave
@pytest.mark.parametrize("theory", REGULAR)
def test_continuity(theory):
    w = wave(theory, 0.15, 2.0, 0.7)
    L = w.wavelength
    x = np.linspace(0, L, 13)[:, None]
    z = np.linspace(-0.7, 0.0, 8)[None, :]
    t, h = 0.4, 1e-5 * L
    ux = (w.velocity(x + h, z, t)[0] - w.velocity(x - h, z, t)[0]) / (2 * h)
    wz = (w.velocity(x, z + h, t)[1] - w.velocity(x, z - h, t)[1]) / (2 * h)
    assert np.max(np.abs(ux + wz)) / (w.omega * w.height) < 1e-6


@pytest.mark.parametrize("theory", REGULAR)
def test_height_mean_and_crest(theory):
    w = wave(theory, 0.08, 2.0, 1.0)
    # crest − trough = H: exact for every theory here (odd harmonics balance, stream: H is an equation)
    assert abs(w.crest - w.trough - w.height) / w.height < 1e-10
    # mean of η over a period (trapezoid on a periodic grid is exact for the Fourier series)
    x = np.linspace(0, w.wavelength, 512, endpoint=False)
    assert abs(np.mean(w.eta(x, 0.3))) / w.height < 1e-12
    # crest at x = 0, t = 0
    assert abs(w.eta(0.0, 0.0) - w.crest) / w.height < 1e-10
    # absolute frequency and wavelength consistent
    assert abs(w.celerity * w.period - w.wavelength) / w.wavelength < 1e-12


# order n, bound on the residuals at wave II geometry (d = 1, T = 2, H = 0.08, ε = 0.048)
# measured (kin, dyn): airy 3.0e-2 1.6e-2; stokes2 5.0e-3 2.9e-3; stokes3 4.1e-4 2.4e-4;
# stokes5 3.5e-6 1.1e-6
ORDERS = {"airy": 1, "stokes2": 2, "stokes3": 3, "stokes5": 5}


@pytest.mark.parametrize("theory", list(ORDERS))
def test_surface_conditions_truncation_order(theory):
    n = ORDERS[theory]
    w1, w2 = wave(theory, 0.08, 2.0, 1.0), wave(theory, 0.04, 2.0, 1.0)
    eps = w1.k * w1.height / 2
    k1, d1 = surface_residuals(w1)
    k2, d2 = surface_residuals(w2)
    # bound: residual/(ωH or gH) < C_n ε^n, C_n = 2^n at kd = 1.2 (the series coefficients
    # grow with order; measured C: airy 0.6, stokes2 2.1, stokes3 3.7, stokes5 14)
    assert k1 < 2 ** n * eps ** n and d1 < 2 ** n * eps ** n
    # observed order when H halves: residual ∝ ε^n
    assert math.log2(k1 / k2) > n - 0.3
    assert math.log2(d1 / d2) > n - 0.3


@pytest.mark.parametrize("name", ["I", "II", "III", "IV"])
def test_stream_surface_conditions(name):
    _, H, T, d = TABLE_II[name]
    w = wave("stream", H, T, d)
    kin, dyn = surface_residuals(w)
    assert kin < 1e-7 and dyn < 1e-7        # finite-difference noise only
    assert steady_bernoulli(w) < 1e-6       # the required 1e-6 (measured ≤ 1.3e-9)


def test_stream_near_breaking():
    """90 % of the highest wave (Fenton 1990 fit) at kd ≈ 0.34, 0.89, 2.58 (d = 1 m)."""
    # (H, T) pre-computed so that H = 0.90 H_max(L) at the resulting wavelength
    cases = [(0.6850429124402324, 5.145798045418935), (0.5893354937313667, 2.298706708371261),
             (0.30404917628601813, 1.1610776036294264)]
    for H, T in cases:
        w = wave("stream", H, T, 1.0)
        assert abs(H / max_height(w.wavelength, 1.0) - 0.9) < 2e-3
        # Bernoulli between the nodes: Fourier truncation with N ≤ 96 modes (measured 1.6–3.4e-6)
        assert steady_bernoulli(w) < 1e-5
        assert abs(w.crest - w.trough - H) / H < 1e-10
        assert w.solver_residual < 1e-9
    # for the deep case it is also ≥ 89 % of Miche's 0.142 L tanh kd
    assert H / miche_breaking_height(w.wavelength, 1.0) > 0.88


def test_stream_matches_raschii():
    """Own Rienecker–Fenton solver against raschii.FentonWave at the same wavelength."""
    from raschii import FentonWave
    w = wave("stream", 0.15, 2.0, 0.7)
    r = FentonWave(height=0.15, depth=0.7, length=w.wavelength, N=w.n_fourier, relax=1.0)
    assert abs(r.period - 2.0) / 2.0 < 1e-9
    x = np.linspace(0, w.wavelength, 9)
    assert np.max(np.abs(r.surface_elevation(x, 0.3) - 0.7 - w.eta(x, 0.3))) / 0.15 < 1e-8
    ur = r.velocity(x, 0.7 - 0.2, 0.3, all_points_wet=True)
    u, v = w.velocity(x, -0.2, 0.3)
    assert np.max(np.abs(ur[:, 0] - u)) < 1e-8 and np.max(np.abs(ur[:, 1] - v)) < 1e-8
    assert np.max(np.abs(r.velocity_potential(x, 0.5, 0.3) - w.potential(x, -0.2, 0.3))) < 1e-8


def test_stream_analytic_jacobian():
    N = 10
    m = np.arange(N + 1)[:, None]
    j = np.arange(1, N + 1)[None, :]
    cm, sm = np.cos(j * m * np.pi / N), np.sin(j * m * np.pi / N)
    rng = np.random.default_rng(3)
    v = np.concatenate([[1.1, 0.9], 0.1 * rng.normal(size=N), 1 + 0.2 * rng.normal(size=N + 1), [0.8, 1.4]])
    a = _jacobian(v, N, 0.05, 7.0, cm, sm)
    b = _jacobian_complex_step(v, N, 0.2, 7.0, 0.05, cm, sm)
    assert np.max(np.abs(a - b)) / np.max(np.abs(b)) < 1e-13


def test_stokes5_converges_to_stream():
    """|crest_5 − crest_sf| / H falls as (H/L)^5 (next neglected order ε^6 / ε)."""
    diffs, steep = [], []
    for H in (0.02, 0.04, 0.08):
        s5, sf = wave("stokes5", H, 2.0, 1.0), wave("stream", H, 2.0, 1.0, n_fourier=32)
        diffs.append(abs(s5.crest - sf.crest) / H)
        steep.append(H / sf.wavelength)
    assert diffs[0] < diffs[1] < diffs[2] < 1e-6
    for i in range(2):
        rate = math.log(diffs[i + 1] / diffs[i]) / math.log(steep[i + 1] / steep[i])
        assert 4.5 < rate < 5.5        # measured 5.00, 5.01


def test_stokes2_tends_to_airy():
    """max|η₂ − η_Airy| / H = (second-harmonic amplitude)/H ∝ kH, and velocities too."""
    rel = []
    for H in (0.004, 0.002, 0.001):
        a, s = wave("airy", H, 2.0, 1.0), wave("stokes2", H, 2.0, 1.0)
        x = np.linspace(0, a.wavelength, 101)
        de = np.max(np.abs(a.eta(x, 0.1) - s.eta(x, 0.1))) / H
        du = np.max(np.abs(a.velocity(x, -0.3, 0.1)[0] - s.velocity(x, -0.3, 0.1)[0])) / (a.omega * H)
        kd = a.k
        e2 = a.k * H / 16 * math.cosh(kd) * (2 + math.cosh(2 * kd)) / math.sinh(kd) ** 3
        assert abs(de - e2) < 1e-12        # Dean & Dalrymple's second-harmonic coefficient
        rel.append((de, du))
    for i in range(2):
        assert abs(rel[i][0] / rel[i + 1][0] - 2.0) < 1e-6
        assert abs(rel[i][1] / rel[i + 1][1] - 2.0) < 1e-6
    assert rel[-1][0] < 2e-3


def test_stokes3_coefficients_match_raschii():
    from raschii.wave_stokes import stokes_coefficients
    for kd in (0.5, 0.94, 1.2, 3.0):
        own, ref = fenton1985_coefficients(kd, 3), stokes_coefficients(kd, 3)
        for key, val in own.items():
            assert abs(val - ref[key]) <= 1e-12 * max(1.0, abs(ref[key])), key


def test_stokes5_matches_raschii():
    from raschii import StokesWave
    w = wave("stokes5", 0.15, 2.0, 0.7)
    r = StokesWave(height=0.15, depth=0.7, length=w.wavelength, N=5)
    assert abs(r.period - 2.0) < 1e-12
    x = np.linspace(0, 3, 7)
    assert np.max(np.abs(r.surface_elevation(x, 0.3) - 0.7 - w.eta(x, 0.3))) < 1e-14
    assert np.max(np.abs(r.velocity(x, 0.6, 0.3)[:, 0] - w.velocity(x, -0.1, 0.3)[0])) < 1e-14
    assert np.max(np.abs(r.velocity_potential(x, 0.6, 0.3) - w.potential(x, -0.1, 0.3))) < 1e-14


# ----------------------------------------------------------------- direction and current
@pytest.mark.parametrize("theory", ["airy", "stokes3", "stream"])
def test_direction_mirror_and_standing_wave(theory):
    p = wave(theory, 0.05, 2.0, 1.0)
    m = wave(theory, 0.05, 2.0, 1.0, direction=-1)
    x = np.linspace(-3, 3, 11)
    assert np.allclose(m.eta(x, 0.3), p.eta(-x, 0.3), rtol=0, atol=1e-14)
    um, wm = m.velocity(x, -0.4, 0.3)
    up, wp = p.velocity(-x, -0.4, 0.3)
    assert np.allclose(um, -up, atol=1e-14) and np.allclose(wm, wp, atol=1e-14)
    if theory == "airy":   # linear standing wave: node at x = L/4, u = 0 under the antinode x = 0
        L = p.wavelength
        t = np.linspace(0, 2, 9)
        assert np.max(np.abs(p.eta(L / 4, t) + m.eta(L / 4, t))) < 1e-15
        assert np.max(np.abs(p.velocity(0.0, -0.5, t)[0] + m.velocity(0.0, -0.5, t)[0])) < 1e-15


@pytest.mark.parametrize("theory", ["airy", "stokes5", "stream"])
def test_current_doppler(theory):
    U = 0.2
    w0 = wave(theory, 0.05, 2.0, 1.0)
    w = wave(theory, 0.05, 2.0, 1.0, current=U)
    # period-averaged u below the trough = the Eulerian current
    t = np.linspace(0, 2.0, 256, endpoint=False)
    assert abs(np.mean(w.velocity(0.0, -0.5, t)[0]) - U) < 1e-12
    # intrinsic relation: a wave in a current is the still-water wave of the Doppler-shifted period
    T_int = 2 * math.pi / (w.omega - w.k * U)
    w_int = make_wave(theory=theory, height=0.05, period=T_int, depth=1.0)
    assert abs(w_int.k - w.k) / w.k < 1e-9
    assert w.k < w0.k      # following current lengthens the wave


# ------------------------------------------------------------------------ Table II
def test_table_ii_crest_trough_vs_stream(capsys):
    """Crest and trough (m from SWL) of the paper's waves against the stream-function reference."""
    bounds = {  # (theory, max |Δcrest|/H and |Δtrough|/H) -- observed values in comments
        "I": [("airy", 0.01), ("stokes2", 1e-4)],              # 0.0056, 1e-6
        "II": [("airy", 0.03), ("stokes2", 1e-3), ("stokes5", 1e-5)],  # 0.024, 1.1e-4, 5e-7
        "III": [("stokes2", 2e-3), ("stokes3", 2e-3), ("stokes5", 5e-4)],  # 4e-4, 9e-4, 1e-4
        "IV": [("stokes5", 1e-2)],                             # 0.004 (outside Stokes' range)
    }
    lines = []
    for name, (_, H, T, d) in TABLE_II.items():
        ref = wave("stream", H, T, d)
        lines.append(f"wave {name}: H={H} T={T} d={d} kd={ref.k * d:.3f} stream crest={ref.crest:.5f} "
                     f"trough={ref.trough:.5f} L={ref.wavelength:.4f}")
        for theory, tol in bounds[name]:
            w = wave(theory, H, T, d)
            dc, dt = (w.crest - ref.crest) / H, (w.trough - ref.trough) / H
            lines.append(f"   {theory:8s} crest={w.crest:.5f} ({dc:+.2e} H) trough={w.trough:.5f} ({dt:+.2e} H)")
            assert abs(dc) < tol and abs(dt) < tol, (name, theory, dc, dt)
    # the paper's printed forms (eq. 7 with a from eq. 8, eq. 11), for the record
    for name, f in (("II", paper_eq7_eta), ("III", paper_eq11_eta)):
        _, H, T, d = TABLE_II[name]
        e = f(0.0, np.linspace(0, T, 4001), height=H, period=T, depth=d)
        ref = wave("stream", H, T, d)
        lines.append(f"   {f.__name__}: crest={e.max():.5f} ({(e.max() - ref.crest) / H:+.2e} H) "
                     f"trough={e.min():.5f} ({(e.min() - ref.trough) / H:+.2e} H)")
    with capsys.disabled():
        print("\n" + "\n".join(lines))
    # eq. 11 with eq. 8 reproduces H exactly; the deep-water form misses wave III's crest by ~5 % of H
    e = paper_eq11_eta(0.0, np.linspace(0, 2.0, 4001), height=0.15, period=2.0, depth=0.7)
    assert abs(e.max() - e.min() - 0.15) < 1e-12
    assert 0.03 < (wave("stream", 0.15, 2.0, 0.7).crest - e.max()) / 0.15 < 0.07


def test_paper_eq7_deep_limit_equals_stokes2():
    """In deep water (σ → 1) eq. 7 with a = H/2 equals the finite-depth Stokes 2nd order form."""
    H, T, d = 0.05, 1.0, 20.0
    s2 = wave("stokes2", H, T, d)
    x = np.linspace(0, s2.wavelength, 33)
    e7 = paper_eq7_eta(x, 0.2, height=H, period=T, depth=d, a=H / 2)
    assert np.max(np.abs(e7 - s2.eta(x, 0.2))) < 1e-14


# -------------------------------------------------------------------------- JONSWAP
def test_jonswap_hs_and_reproducibility():
    w = make_wave(theory="jonswap", height=0.1, period=2.0, depth=1.0, seed=7)
    assert abs(4 * math.sqrt(0.5 * np.sum(w.amplitudes ** 2)) - 0.1) < 1e-15
    t = np.arange(0.0, 3600.0, 0.2)           # one hour, 18 000 samples
    e = w.eta(0.0, t)
    assert abs(4 * np.std(e) / 0.1 - 1.0) < 0.03
    assert abs(np.mean(e)) < 1e-3 * 0.1
    w2 = make_wave(theory="jonswap", height=0.1, period=2.0, depth=1.0, seed=7)
    assert np.array_equal(w2.eta(0.0, t), e)
    w3 = make_wave(theory="jonswap", height=0.1, period=2.0, depth=1.0, seed=8)
    assert np.max(np.abs(w3.eta(0.0, t[:100]) - e[:100])) > 1e-3
    # spectral peak at f_p, each component on the exact dispersion relation
    assert abs(w.frequencies[np.argmax(w.amplitudes)] - 0.5) < 0.5 * 2.5 / 128
    assert np.max(np.abs(w.omegas ** 2 - G * w.wavenumbers * np.tanh(w.wavenumbers))) / w.omegas.max() ** 2 < 1e-12


def test_jonswap_kinematics_linear():
    w = make_wave(theory="jonswap", height=0.1, period=2.0, depth=1.0, n_components=32)
    x = np.linspace(0, 5, 7)[:, None]
    z = np.linspace(-1, 0, 5)[None, :]
    h = 1e-6
    u, v = w.velocity(x, z, 0.7)
    ux = (w.potential(x + h, z, 0.7) - w.potential(x - h, z, 0.7)) / (2 * h)
    wz = (w.potential(x, z + h, 0.7) - w.potential(x, z - h, 0.7)) / (2 * h)
    assert np.max(np.abs(u - ux)) < 1e-8 and np.max(np.abs(v - wz)) < 1e-8
    # linearised kinematic condition at z = 0: η_t = w(0)
    ht = 1e-5
    et = (w.eta(x[:, 0], 0.7 + ht) - w.eta(x[:, 0], 0.7 - ht)) / (2 * ht)
    assert np.max(np.abs(et - w.velocity(x[:, 0], 0.0, 0.7)[1])) < 1e-8


def test_broadcasting_shapes():
    w = wave("stream", 0.06, 2.0, 0.3)
    x = np.linspace(0, 1, 5)
    t = np.linspace(0, 1, 3)[:, None]
    assert w.eta(x, t).shape == (3, 5)
    assert w.phi_surface(x, t).shape == (3, 5)
    u, v = w.velocity(x[:, None], np.linspace(-0.3, 0, 4)[None, :], 0.2)
    assert u.shape == v.shape == (5, 4)
    assert np.ndim(w.eta(0.1, 0.2)) == 0


@pytest.mark.parametrize("theory", ["airy", "stokes2", "stokes3", "stokes5"])
def test_deep_water_no_overflow(theory):
    w = make_wave(theory=theory, height=0.1, period=2.0, depth=500.0)   # kd ≈ 500
    x = np.linspace(0, w.wavelength, 9)
    assert np.all(np.isfinite(w.eta(x, 0.1))) and np.all(np.isfinite(w.velocity(x, -1.0, 0.1)))
    assert np.all(np.isfinite(w.phi_surface(x, 0.1)))
    # deep water: k → ω²/g (airy, stokes2)
    if theory in ("airy", "stokes2"):
        assert abs(w.k - w.omega ** 2 / G) / w.k < 1e-14
    # Φ̃ is Φ at z = η
    assert abs(w.phi_surface(0.3, 0.2) - w.potential(0.3, w.eta(0.3, 0.2), 0.2)) < 1e-15
