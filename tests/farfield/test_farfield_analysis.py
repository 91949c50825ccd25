"""wavecouple.services.farfield.analysis: incident/reflected separation on synthetic
records, crest/trough statistics, the RK4 dt limit of the scene validator."""

import numpy as np
import pytest

from wavecouple.services.broker.accuracy import crest_trough
from wavecouple.services.farfield.analysis import reflection_coefficient, rk4_dt_limit
from wavecouple.services.waves import solve_dispersion


def synthetic(Kr, x, depth=1.0, T=2.0, a=0.04, nper=8, dt=0.05, harmonic=0.2, phase=0.7):
    om = 2 * np.pi / T
    k = solve_dispersion(om, depth)
    k2 = solve_dispersion(2 * om, depth)
    t = np.arange(0, nper * T, dt)
    X, Tt = np.meshgrid(np.asarray(x, float), t)
    eta = (a * np.cos(k * X - om * Tt) + Kr * a * np.cos(-k * X - om * Tt + phase)
           + harmonic * a * np.cos(2 * (k * X - om * Tt)) + 0.3 * a * np.cos(k2 * X - 2 * om * Tt))
    return t, eta


@pytest.mark.parametrize("Kr", [0.0, 0.02, 0.1, 0.5])
@pytest.mark.parametrize("x", [[24.0, 24.52, 25.3], [24.0, 25.3]])
def test_reflection_coefficient_recovers_synthetic(Kr, x):
    """Incident + reflected first harmonic with bound and free second harmonics
    (outside the analysis band): K_r recovered to 1e-6 absolute."""
    t, eta = synthetic(Kr, x)
    assert reflection_coefficient(t, eta, x, 1.0, 2.0) == pytest.approx(Kr, abs=1e-6)
    # (ng, nt) orientation accepted too
    assert reflection_coefficient(t, eta.T, x, 1.0, 2.0) == pytest.approx(Kr, abs=1e-6)


def test_reflection_coefficient_singular_spacing_raises():
    om = np.pi
    L = 2 * np.pi / solve_dispersion(om, 1.0)
    x = [20.0, 20.0 + L / 2]                       # half a wavelength apart: singular
    t, eta = synthetic(0.1, x)
    with pytest.raises(ValueError):
        reflection_coefficient(t, eta, x, 1.0, 2.0, band=(0.99, 1.01))


def test_crest_trough_of_a_known_signal():
    t = np.arange(0, 40.0001, 0.01)
    eta = 0.04 * np.cos(np.pi * t) + 0.01 * np.cos(2 * np.pi * t)
    c, tr, _ = crest_trough(t, eta, 2.0, last_periods=5)
    assert c == pytest.approx(0.05, abs=1e-6)
    assert tr == pytest.approx(eta.min(), abs=1e-6)


@pytest.mark.parametrize("order", [2, 4, 6])
def test_documented_dt_rule_is_inside_the_linear_rk4_limit(order):
    """Eigenvalues of the still-water semi-discrete system (10 σ levels, dx 0.1 m,
    d 1 m and 0.3 m): the measured RK4 limit is ≥ 1.1 × 2.83·sqrt(dx/(πg)), so the
    validator's 0.5 × that keeps a ≥ 2.2× margin (measured 1.13–1.27×)."""
    from wavecouple.services.farfield.courant import courant_dt_limit
    from wavecouple.services.farfield.solver import FarField

    for d in (1.0, 0.3):
        ff = FarField(length=10.0, dx=0.1, depth=d, levels=10, order=order, dt=0.01, solver="linear")
        dt_max, re_max = rk4_dt_limit(ff)
        assert re_max < 1e-4                       # no growing semi-discrete mode (round-off ~1e-6)
        assert dt_max >= 1.1 * courant_dt_limit(0.1, safety=1.0)
