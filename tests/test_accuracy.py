"""Tests of the Table III measures (services/broker/accuracy.py) against hand values and
signals with analytically known crests and troughs."""

from __future__ import annotations

import numpy as np
import pytest

from wavecouple.services.broker.accuracy import acc_h, acc_percent, crest_trough, group_velocity, steady_window

G = 9.81
T = 2.0
W = 2 * np.pi / T
E = (0.04, 0.006, 0.001)   # Fourier amplitudes of a Stokes-3-like wave (m): a sharp crest, flat trough
A = E[0]


def _signal(t):
    return sum(e * np.cos((j + 1) * W * t) for j, e in enumerate(E))


def _exact_crest_trough():
    # crest at θ = 0 is the sum of the amplitudes; the trough is found on a dense phase grid (1e-6 rad)
    th = np.linspace(-np.pi, np.pi, 2_000_001)
    e = sum(ej * np.cos((j + 1) * th) for j, ej in enumerate(E))
    return sum(E), float(e.min())


def _k(T_, d):
    w = 2 * np.pi / T_
    k = w * w / G
    for _ in range(200):
        k -= (G * k * np.tanh(k * d) - w * w) / (G * np.tanh(k * d) + G * k * d / np.cosh(k * d) ** 2)
    return k


# --------------------------------------------------------------------------- eqs. 12, 13


def test_acc_hand_values():
    assert acc_percent(0.0396, 0.04) == pytest.approx(99.0, rel=1e-12)
    assert acc_percent(-0.0342, -0.038) == pytest.approx(90.0, rel=1e-12)
    # h = 1.2·√2·0.01 = 0.0169706 m; |0.0396 − 0.04| / h = 0.0235702
    assert acc_h(0.0396, 0.04, 0.01) == pytest.approx(0.0004 / 0.016970562748477, rel=1e-12)


def test_acc_h_matches_paper_table3_wave2():
    """Table III, wave II (H = 0.08 m, T = 2 s, d = 1 m, dp = 0.01 m): crest 99 % ↔ 0.03 h and
    trough 89 % ↔ 0.24 h.  With the finite-depth Stokes-2 crest and trough (Dean & Dalrymple,
    a = H/2: crest 0.04191 m, trough −0.03809 m) eq. 13 must give the paper's acc_h from its acc %.
    The paper rounds acc % to whole percents (±0.5 %) and acc_h to two decimals (±0.005): the
    paper's acc_h must lie in the interval those roundings allow."""
    k, a, d = _k(2.0, 1.0), 0.04, 1.0
    e2 = k * a * a / 4 * np.cosh(k * d) * (2 + np.cosh(2 * k * d)) / np.sinh(k * d) ** 3
    for theory, pct, paper in ((a + e2, 99, 0.03), (-a + e2, 89, 0.24)):
        lo = float(acc_h((pct + 0.5) / 100 * theory, theory, 0.01))
        hi = float(acc_h((pct - 0.5) / 100 * theory, theory, 0.01))
        assert lo - 0.005 <= paper <= hi + 0.005, (lo, hi, paper)
        assert float(acc_percent(pct / 100 * theory, theory)) == pytest.approx(pct, rel=1e-12)


# --------------------------------------------------------------------------- group velocity, window


@pytest.mark.parametrize("T_,d", [(2.0, 1.0), (1.5, 1.0), (2.0, 0.3), (1.6, 0.7)])
def test_group_velocity_is_domega_dk(T_, d):
    k = _k(T_, d)
    dk = 1e-5 * k
    om = lambda kk: np.sqrt(G * kk * np.tanh(kk * d))  # noqa: E731
    cg_fd = (om(k + dk) - om(k - dk)) / (2 * dk)       # central difference, error ~ (dk)² ω''' ~ 1e-10
    assert group_velocity(T_, d) == pytest.approx(cg_fd, rel=1e-8)


def test_group_velocity_limits():
    assert group_velocity(2.0, 1000.0) == pytest.approx(G * 2.0 / (4 * np.pi), rel=1e-12)  # deep: gT/4π
    # shallow: √(g d) (1 − (kd)²/2 + …); kd = 0.0100 here, so within 1e-4
    assert group_velocity(20.0, 0.01) == pytest.approx(np.sqrt(G * 0.01), rel=1e-4)


def test_steady_window_cases():
    t = np.arange(0.0, 40.0 + 1e-9, 0.05)
    cg = group_velocity(2.0, 1.0)
    # long record: the last 5 periods
    assert steady_window(t, 2.0, 4.0, distance=2.5, depth=1.0) == pytest.approx((30.0, 40.0))
    # short record: from ramp + travel + 2 periods to the end
    t12 = t[t <= 12.0 + 1e-9]
    ts = 4.0 + 2.5 / cg + 4.0
    assert steady_window(t12, 2.0, 4.0, distance=2.5, depth=1.0) == pytest.approx((ts, 12.0))
    assert steady_window(t12, 2.0, 4.0, start_extra=0.0, n_periods=3) == pytest.approx((6.0, 12.0))
    with pytest.raises(ValueError, match="need at least one period"):
        steady_window(t[t <= 10.0], 2.0, 4.0, distance=2.5, depth=1.0)
    with pytest.raises(ValueError):
        steady_window(t, 2.0, 4.0, distance=2.5)   # distance without depth


# --------------------------------------------------------------------------- crest and trough


def test_crest_trough_noise_free_subsample():
    crest, trough = _exact_crest_trough()
    t = 0.0137 + np.arange(0.0, 40.0, 0.05)              # T/40 sampling, off the crest phase
    eta = _signal(t)
    c, tr, n = crest_trough(t, eta, T, window=(10.0, 40.0))
    # waves wholly inside (10, 40): η = Σ E_j cos(jωt) crosses zero upwards just after nT − T/4,
    # i.e. at 11.5+, 13.5+, …, 39.5+ s: 15 crossings, 14 complete waves
    assert n == 14
    # the quartic fit over ±T/10 (9 samples at T/40) errs by 7e-5 A at the crest, 2e-5 A at the trough
    # (measured: the model error of a quartic over ±36° of phase); bound 2e-4 A, against ≈ 3e-3 A for
    # the raw highest sample (checked below, so it is the fit that earns the accuracy)
    assert abs(c - crest) < 2e-4 * A
    assert abs(tr - trough) < 2e-4 * A
    raw = np.mean([eta[(t >= 2 * i - 0.5) & (t < 2 * i + 0.5)].max() for i in range(6, 20)])
    assert abs(raw - crest) > 1e-3 * A


@pytest.mark.parametrize("dt", [0.05, 0.01], ids=["T/40", "T/200"])
def test_crest_trough_with_noise(dt):
    crest, trough = _exact_crest_trough()
    rng = np.random.default_rng(7)
    t = 0.0037 + np.arange(0.0, 40.0, dt)                # coupling-step sampling and a fine one
    sigma = 0.02 * A                                     # white noise, 2 % of the amplitude rms
    eta = _signal(t) + rng.normal(0.0, sigma, t.size)
    c, tr, n = crest_trough(t, eta, T, window=(10.0, 40.0))
    assert n == 14                                       # noise must not split or merge waves
    # quartic fits over ±T/10: over 6 seeds the error of the 14-wave mean was ≤ 3.8e-3 A at T/40 and
    # ≤ 2.4e-3 A at T/200 (bias + scatter).  Bound 0.5 % of A: well below the 3 % validation targets,
    # and well below the 1.5–2.4 % outward bias of a 3-point parabola on the same data
    assert abs(c - crest) < 5e-3 * A
    assert abs(tr - trough) < 5e-3 * A


def test_crest_trough_sharp_crest():
    """A stream-function-like profile (five harmonics, crest 1.53 a, trough −0.80 a)."""
    e = (0.03, 0.01, 0.004, 0.0015, 0.0005)
    th = np.linspace(-np.pi, np.pi, 2_000_001)
    prof = sum(ej * np.cos((j + 1) * th) for j, ej in enumerate(e))
    t = 0.0137 + np.arange(0.0, 30.0, 0.05)
    eta = sum(ej * np.cos((j + 1) * W * t) for j, ej in enumerate(e))
    c, tr, n = crest_trough(t, eta, T, window=(6.0, 30.0))
    assert n == 11
    # quartic model error at a sharp crest: measured −1.3e-3 a; bound 2e-3 a (0.13 % of the crest height)
    assert abs(c - prof.max()) < 2e-3 * e[0]
    assert abs(tr - prof.min()) < 5e-4 * e[0]   # the flat trough: measured 2e-4 a


def test_crest_trough_mean_offset_and_empty():
    t = np.arange(0.0, 20.0, 0.02)
    eta = 0.01 + 0.05 * np.cos(W * t)                    # a set-up of 1 cm: crossings about the mean
    c, tr, n = crest_trough(t, eta, T)
    assert n == 9                                        # up-crossings at 1.5, 3.5, … 19.5 s
    assert c == pytest.approx(0.06, abs=1e-6) and tr == pytest.approx(-0.04, abs=1e-6)  # from SWL
    c, tr, n = crest_trough(t, eta, T, window=(0.0, 1.0))
    assert n == 0 and np.isnan(c) and np.isnan(tr)
