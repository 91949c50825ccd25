"""Sea-state statistics (wavecouple.services.waves.sea_state) against exact values of synthetic records."""
import numpy as np
import pytest

from wavecouple.services.waves.sea_state import hm0, peak_period, sea_state, spectrum, zero_crossing_stats


def test_sine_record():
    """A 4 cm sine of period 2 s, 200 s at 20 Hz: Hm0 = 4·sqrt(a²/2) within 1 % (Welch's Hann leakage
    is inside the integral), Tp 2 s within 0.5 %, every zero-crossing wave 2a high, crests +a, troughs −a."""
    a, T = 0.02, 2.0
    t = np.arange(0, 200, 0.05)
    e = a * np.sin(2 * np.pi * t / T + 0.3) + 0.005          # an offset: statistics are about the mean
    s = sea_state(t, e)
    assert s["Hm0"] == pytest.approx(4 * a / np.sqrt(2), rel=0.01)
    assert s["Tp"] == pytest.approx(T, rel=0.005)
    assert s["waves"] in (98, 99) and s["Tz"] == pytest.approx(T, rel=1e-3)
    assert s["H13"] == pytest.approx(2 * a, rel=1e-3) and s["Hmax"] == pytest.approx(2 * a, rel=1e-3)
    assert s["crest_mean"] == pytest.approx(a, rel=1e-3) and s["trough_min"] == pytest.approx(-a, rel=1e-3)


def test_multi_component_record_m0_and_band():
    """Σ a_i cos(2π f_i t + ψ_i) over a whole number of every component's periods: m0 = Σ a_i²/2 exactly;
    the spectrum recovers Hm0 within 1 % and the peak at the largest component within one bin; a band
    that leaves out the highest component drops exactly its share."""
    rng = np.random.default_rng(3)
    f = np.array([0.3, 0.45, 0.5, 0.7, 1.2])
    a = np.array([0.005, 0.012, 0.02, 0.008, 0.003])
    t = np.arange(0, 400, 0.05)
    e = (a[:, None] * np.cos(2 * np.pi * f[:, None] * t + rng.uniform(0, 2 * np.pi, f.size)[:, None])).sum(0)
    fs, S = spectrum(t, e, segment_s=100.0)
    assert hm0(fs, S) == pytest.approx(4 * np.sqrt(np.sum(a * a) / 2), rel=0.01)
    assert abs(1 / peak_period(fs, S) - 0.5) < fs[1] - fs[0]
    lo = hm0(fs, S, band=(0.0, 1.0))
    assert lo == pytest.approx(4 * np.sqrt(np.sum(a[:-1] ** 2) / 2), rel=0.01)


def test_degenerate_records():
    with pytest.raises(ValueError, match="at least 8"):
        spectrum(np.arange(5.0), np.zeros(5))
    z = zero_crossing_stats(np.arange(0, 1, 0.1), np.ones(10))
    assert z["waves"] == 0 and np.isnan(z["H13"])


def test_harmonics_of_an_unevenly_sampled_record():
    """Three harmonics with a mean and a trend, sampled at random times over two periods: the fit
    returns them to round-off; without the trend term a trend-free record is fitted the same."""
    from wavecouple.services.waves.sea_state import harmonics

    rng = np.random.default_rng(5)
    T = 2.02
    t = np.sort(rng.uniform(0, 2 * T, 60))
    amp, ph = np.array([0.01, 0.006, 0.004]), np.array([0.3, -1.2, 2.5])
    y = 0.002 + sum(a * np.cos((j + 1) * 2 * np.pi / T * t - p) for j, (a, p) in enumerate(zip(amp, ph)))
    h = harmonics(t, y, T, n=3)
    assert np.allclose(h["amp"], amp, atol=1e-12) and np.allclose(h["phase"], ph, atol=1e-9)
    assert h["mean"] == pytest.approx(0.002, abs=1e-12) and h["n"] == 60
    h = harmonics(t, y + 0.001 * (t - t.mean()), T, n=3, trend=True)
    assert np.allclose(h["amp"], amp, atol=1e-12)
    with pytest.raises(ValueError, match="too short"):
        harmonics(t[:6], y[:6], T, n=3)
