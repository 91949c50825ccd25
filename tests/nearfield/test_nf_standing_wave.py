"""The SPH's own free wave against linear theory: a standing wave in a closed tank (cases.py
``standing-wave``; bench/nearfield_standing_wave.py).

Wave I's tank of the paper's Table II (d 1 m, L 3.3514 m: T 1.5 s by linear dispersion; a = H/2 = 0.01 m),
two wavelengths long, at the quick preset's dp 0.04 m (d/dp 25, a/dp 0.25), for 6 linear periods, once
with the artificial viscosity alpha 0.05 and once with alpha 0 (alpha 0.05, five times the campaign's,
so that its share of the decay stands well above the run-to-run scatter of the rest, ~0.005 1/s).
Measured (bench, 2026-12-22, one thread, ~45 s each): frequency +1.25 / +1.33 % of linear dispersion at
the mode's own wavenumber; decay rate 0.079 / 0.023 1/s; Lamb's 2 nu k^2 for the artificial viscosity
(nu = alpha h c0 / 8 = 0.013 m^2/s at alpha 0.05) is 0.095 1/s, of which alpha's share of the measured
decay, 0.056 1/s, is 0.59 (alpha 0.1: 0.54).
"""
import h5py
import numpy as np
import pytest

from wavecouple.services.nearfield.cases import run_case, standing_wave_analysis


@pytest.fixture(scope="module")
def standing(tmp_path_factory):
    out = {}
    for alpha in (0.05, 0.0):
        p = run_case("standing-wave", dict(periods=6.0, alpha=alpha, threads=1),
                     tmp_path_factory.mktemp(f"alpha{alpha}"))
        with h5py.File(p, "r") as f:
            assert f.attrs["status"] == "complete"
            assert f["case/eta"].shape == (f["case/time"].shape[0], f["case/gauge_x"].shape[0])
        out[alpha] = standing_wave_analysis(p)
    return out


@pytest.mark.slow
def test_standing_wave_frequency_follows_linear_dispersion(standing):
    """Within 3 % of omega^2 = g k tanh(k d) at the mode's own wavenumber, with and without alpha.  The SPH's
    measured error is +0.9 to +2.2 % at dp 0.04 m whatever alpha (0-0.1), delta (0-0.2), coefsound or the walls (+1.3 % at
    0.02 m, +1.2 % at 0.01 m: the kernel's, h = 1.2 sqrt(2) dp; +0.1 % with h = 2 sqrt(2) dp; the bench);
    3 % is about twice that, and a wrong pressure gradient, equation of state or gravity would put it tens
    of % off.  The wavenumber itself is
    the tank's within 2 % (the fluid's clearance at the walls shifts it by a fraction of a dp per wall)."""
    for alpha, r in standing.items():
        assert abs(r["omega_error_pct"]) < 3.0, (alpha, r)
        assert abs(r["k_eff"] / r["k"] - 1) < 0.02, (alpha, r)


@pytest.mark.slow
def test_artificial_viscosity_damps_as_lambs_viscous_decay(standing):
    """alpha's share of the decay, gamma(0.05) - gamma(0), is 0.4-0.8 of Lamb's 2 nu k^2 with Monaghan's
    nu = alpha h c0 / 8.  Why not 1: Monaghan's term acts only between approaching pairs (v_ij . r_ij < 0),
    which in a smooth incompressible flow are about half of them, so a standing wave should feel about half
    of the continuum figure (measured 0.59 at alpha 0.05, 0.54 at 0.1; the bounds are that +- the scatter
    of gamma(0), ~0.005 1/s, as a share of 0.095).  Both runs must decay (gamma > 0): the SPH has no energy
    source, and alpha 0 keeps its other losses (the bed's and walls' DBC, the particle noise)."""
    g1, g0 = standing[0.05]["gamma"], standing[0.0]["gamma"]
    lamb = standing[0.05]["gamma_lamb_alpha"]
    assert g0 > 0 and g1 > g0, standing
    assert 0.4 * lamb < g1 - g0 < 0.8 * lamb, (g1 - g0, lamb)


def test_standing_wave_case_refuses_bad_settings_and_changes_nothing(tmp_path):
    """Refused before anything is written: an earlier record in the folder stays as it was."""
    (tmp_path / "results.h5").write_bytes(b"earlier run")
    with pytest.raises(ValueError, match="wavelengths = 1.3 must be a multiple of 0.5"):
        run_case("standing-wave", dict(wavelengths=1.3), tmp_path)
    with pytest.raises(ValueError, match="amplitude = 0.5 m must be > 0 and below 0.2 depth"):
        run_case("standing-wave", dict(amplitude=0.5), tmp_path)
    assert (tmp_path / "results.h5").read_bytes() == b"earlier run"
    with pytest.raises(ValueError, match="samples_per_period"):
        run_case("standing-wave", dict(samples_per_period=4), tmp_path / "new")
    assert not (tmp_path / "new").exists()


def _synthetic(path, eta_fn, *, k=2.0, d=1.0, a=0.01, nu=1e-3):
    t = np.arange(1, 321) * 0.04
    xg = np.arange(0.25, 6.0, 0.2)
    with h5py.File(path, "w") as f:
        c = f.create_group("case")
        c["time"], c["gauge_x"], c["eta"] = t, xg, eta_fn(t[:, None], xg[None, :])
        c.attrs.update(dict(wavenumber=k, depth=d, amplitude=a, nu_artificial=nu))
    return path


def test_standing_wave_analysis_recovers_a_manufactured_mode(tmp_path):
    """A record made of the mode itself, k_eff 1 % off the tank's k, omega 2 % above linear, gamma 0.03 1/s,
    plus a mean level and a second mode: the analysis gives back each to its scan's resolution."""
    k, d = 2.0, 1.0
    ke = 1.01 * k
    om = 1.02 * np.sqrt(9.81 * ke * np.tanh(ke * d))
    p = _synthetic(tmp_path / "r.h5", lambda t, x: 0.01 * np.cos(ke * x) * np.exp(-0.03 * t) * np.cos(om * t)
                   + 0.002 * np.cos(3 * ke * x) * np.cos(2.1 * om * t) + 1e-4, k=k, d=d, nu=1e-3)
    r = standing_wave_analysis(p)
    assert r["k_eff"] == pytest.approx(ke, abs=2.5e-4 * k)
    assert r["omega_error_pct"] == pytest.approx(2.0, abs=0.05)
    assert r["gamma"] == pytest.approx(0.03, rel=1e-3)
    assert r["gamma_lamb_alpha"] == pytest.approx(2e-3 * r["k_eff"] ** 2)


def test_standing_wave_analysis_refuses_a_record_without_a_mode(tmp_path):
    """Noise with no mode in it: the wavenumber scan runs to its edge and the analysis says so instead of
    returning a number."""
    rng = np.random.default_rng(1)
    p = _synthetic(tmp_path / "n.h5", lambda t, x: 1e-3 * rng.standard_normal(np.broadcast(t, x).shape)
                   + 0.01 * np.cos(1.5 * x) * np.cos(3 * t))
    with pytest.raises(ValueError, match="ran to the edge of its scan"):
        standing_wave_analysis(p)
