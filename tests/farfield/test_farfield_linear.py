"""Far field, linear path and coupling hooks: standing wave, convergence,
velocity, surface interpolation, overwrite, checkpoint (issue 3)."""

import h5py
import numpy as np
import pytest

from wavecouple.services.farfield.solver import FarField

G = 9.81


def standing(ppw, order, levels, h=0.5, lam=2.0, nbasin=1, per_period=200, **kw):
    """Closed basin of ``nbasin`` wavelengths with the mode cos(kx), amplitude 1 mm."""
    k = 2 * np.pi / lam
    om = np.sqrt(G * k * np.tanh(k * h))
    T = 2 * np.pi / om
    ff = FarField(length=nbasin * lam, dx=lam / ppw, depth=h, levels=levels, order=order,
                  dt=T / per_period, solver="linear", **kw)
    a = 1e-3
    ff.set_state(a * np.cos(k * ff.x), np.zeros(ff.nx))
    return ff, k, om, T, a


def modal_amplitude(ff, k):
    c = np.cos(k * ff.x)
    return np.trapezoid(ff.eta * c, ff.x) / np.trapezoid(c * c, ff.x)


def test_standing_wave_20_periods_period_and_amplitude():
    """20 points per wavelength, order 6, 10 σ levels, 100 steps per period:
    period and amplitude after 20 periods within 0.1 % of linear theory."""
    ff, k, om, T, a = standing(20, 6, 10, nbasin=2, per_period=100)
    ts, e0 = [0.0], [ff.eta[0]]
    for _ in range(20 * 100):
        ff.step()
        ts.append(ff.t)
        e0.append(ff.eta[0])
    ts, e0 = np.array(ts), np.array(e0)
    # period: downward zero crossings at x = 0 (linear interpolation)
    s = np.flatnonzero((e0[:-1] > 0) & (e0[1:] <= 0))
    tc = ts[s] - e0[s] * (ts[s + 1] - ts[s]) / (e0[s + 1] - e0[s])
    T_num = np.mean(np.diff(tc))
    # amplitude: least-squares fit over the 20th period at the measured frequency
    m = ts >= ts[-1] - T_num
    omn = 2 * np.pi / T_num
    M = np.c_[np.cos(omn * ts[m]), np.sin(omn * ts[m])]
    cf = np.linalg.lstsq(M, e0[m], rcond=None)[0]
    A_num = np.hypot(*cf)
    assert abs(T_num / T - 1) < 1e-3
    assert abs(A_num / a - 1) < 1e-3
    # and far better than that in fact (measured ~1e-6 on both)
    assert abs(T_num / T - 1) < 1e-4 and abs(A_num / a - 1) < 1e-4


@pytest.mark.parametrize("order,levels,ppws", [(2, 48, (12, 16, 24)), (4, 24, (12, 16, 24)),
                                               (6, 32, (8, 12, 16))])
def test_standing_wave_convergence_rate(order, levels, ppws):
    """Relative frequency error from the phase of the mode after 2¼ periods;
    the fitted rate in dx lies within [order − 0.5, order + 1.5] (σ levels
    fine enough that the σ error is negligible)."""
    errs = []
    for ppw in ppws:
        ff, k, om, T, a = standing(ppw, order, levels)
        ff.run_until(2.25 * T)
        delta = -np.arcsin(modal_amplitude(ff, k) / a)   # phase lag, rad
        errs.append(abs(delta / (om * ff.t)))
    rate = np.polyfit(np.log(1.0 / np.array(ppws)), np.log(errs), 1)[0]
    assert order - 0.5 < rate < order + 1.5, (errs, rate)


def test_linear_path_velocity_matches_airy():
    """u, w from FarField.velocity at 200 random interior points of an Airy wave
    (H 0.02 m, T 1.5 s, d 1 m; periodic 2 wavelengths, 20 points per wavelength,
    10 σ levels) within 2e-4 of the maximum speed (measured 6e-5)."""
    from wavecouple.services.waves import make_wave

    w = make_wave(theory="airy", height=0.02, period=1.5, depth=1.0)
    L = w.wavelength
    ff = FarField(length=2 * L, dx=L / 20, depth=1.0, levels=10, dt=0.01, wave=w, walls=False, solver="linear")
    assert ff.linear
    ff.set_state(w.eta(ff.x, 0.0), w.potential(ff.x, 0 * ff.x, 0.0))
    rng = np.random.default_rng(1)
    xq = rng.uniform(0, 2 * L, 200)
    zq = rng.uniform(-0.95, -0.02, 200)
    u, ww = ff.velocity(xq, zq)
    ut, wt = w.velocity(xq, zq, 0.0)
    s = np.max(np.hypot(ut, wt))
    assert np.max(np.abs(u - ut)) / s < 2e-4
    assert np.max(np.abs(ww - wt)) / s < 2e-4
    # vectorised shape, and points above the surface get the surface value
    u2, w2 = ff.velocity(np.full((3, 2), 1.0), np.full((3, 2), 0.5))
    us, ws = ff.velocity(np.array([1.0]), np.array([0.0]))
    assert u2.shape == (3, 2) and np.allclose(u2, us[0]) and np.allclose(w2, ws[0])


def test_nonlinear_path_velocity_matches_stokes2_interior():
    """Nonlinear path, a Stokes-2 wave (H 0.04 m, T 2 s, d 1 m) on a periodic
    grid of 40 points per wavelength: interior u, w within 2 % of the maximum
    speed of the theory (the theory itself is only 2nd order)."""
    from wavecouple.services.waves import make_wave

    w = make_wave(theory="stokes2", height=0.04, period=2.0, depth=1.0)
    L = w.wavelength
    ff = FarField(length=L, dx=L / 40, depth=1.0, levels=12, dt=0.01, wave=w, walls=False,
                  solver="gmres")
    ff.set_state(w.eta(ff.x, 0.0), w.phi_surface(ff.x, 0.0))
    xq = np.linspace(0.0, L, 25)
    zq = np.linspace(-0.9, -0.05, 25)
    X, Z = np.meshgrid(xq, zq)
    u, ww = ff.velocity(X, Z)
    ut, wt = w.velocity(X, Z, 0.0)
    s = np.max(np.hypot(ut, wt))
    assert np.max(np.abs(u - ut)) / s < 2e-2
    assert np.max(np.abs(ww - wt)) / s < 2e-2


def test_surface_interpolation_and_grid_points_and_overwrite():
    ff = FarField(length=10.0, dx=0.1, depth=1.0, levels=6, dt=0.05, solver="linear")
    f = lambda x: 0.01 * np.sin(0.7 * x) + 0.002 * np.cos(1.3 * x)  # noqa: E731
    ff.set_state(f(ff.x), 2 * f(ff.x))
    xq = np.array([0.03, 1.234, 5.55, 9.97])
    e, p = ff.surface(xq)
    assert np.max(np.abs(e - f(xq))) < 1e-9 and np.max(np.abs(p - 2 * f(xq))) < 2e-9
    xr = ff.grid_points_in(2.0, 3.0)
    assert xr.size == 11 and xr[0] == pytest.approx(2.0) and xr[-1] == pytest.approx(3.0)
    # overwrite at the grid points themselves: taken as given
    ff.overwrite(2.0, 3.0, xr, np.full(xr.size, 0.05), np.full(xr.size, -0.1))
    e, p = ff.surface(xr)
    assert np.allclose(e, 0.05, atol=1e-12) and np.allclose(p, -0.1, atol=1e-12)
    assert ff.eta[19] == pytest.approx(f(1.9)) and ff.eta[31] == pytest.approx(f(3.1))
    # overwrite from other points: interpolated; Φ̃ kept when phi_vals is None
    xs = np.linspace(4.0, 6.0, 7)
    ff.overwrite(4.0, 6.0, xs, 0.1 * xs)
    sel = (ff.x >= 4.0 - 1e-9) & (ff.x <= 6.0 + 1e-9)
    assert np.allclose(ff.eta[sel], 0.1 * ff.x[sel], atol=1e-12)
    assert np.allclose(ff.phi[sel], 2 * f(ff.x[sel]))


@pytest.mark.parametrize("solver", ["gmres", "direct", "linear"])
def test_checkpoint_restore_continue_bit_identical(tmp_path, solver):
    from wavecouple.services.waves import make_wave

    w = make_wave(theory="stokes2", height=0.06, period=1.5, depth=0.6)
    kw = dict(length=12.0, dx=0.1, depth=0.6, levels=8, dt=0.04, wave=w, ramp=1.5,
              generation=(0.0, 4.0), absorption=(8.0, 12.0), solver=solver)
    a = FarField(**kw)
    for _ in range(30):
        a.step()
    a.velocity(np.array([6.0]), np.array([-0.3]))       # fills the solution cache
    with h5py.File(tmp_path / "ck.h5", "w") as f:
        a.save_checkpoint(f.create_group("farfield"))
    for _ in range(25):
        a.step()
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        b = FarField.load_checkpoint(f["farfield"])
    assert b.step_index == 30 and b.method == a.method
    for _ in range(25):
        b.step()
    assert b.t == a.t and b.step_index == a.step_index
    assert np.array_equal(a.eta, b.eta) and np.array_equal(a.phi, b.phi)
    ua = a.velocity(np.array([6.0, 7.0]), np.array([-0.3, -0.1]))
    ub = b.velocity(np.array([6.0, 7.0]), np.array([-0.3, -0.1]))
    assert np.array_equal(ua[0], ub[0]) and np.array_equal(ua[1], ub[1])


@pytest.mark.parametrize("theory", ["stream", "jonswap"])
def test_checkpoint_rebuilds_wave_from_parameters(tmp_path, theory):
    """The wave is stored as make_wave parameters (no pickle) and rebuilt on load;
    JONSWAP's phases come back from the seed; restore-and-continue bit-identical."""
    from wavecouple.services.waves import make_wave

    w = make_wave(theory=theory, height=0.06, period=1.5, depth=0.6, seed=7, gamma=2.0,
                  n_components=32)
    kw = dict(length=12.0, dx=0.1, depth=0.6, levels=8, dt=0.04, wave=w, ramp=1.5,
              generation=(0.0, 4.0), absorption=(8.0, 12.0), solver="gmres")
    a = FarField(**kw)
    for _ in range(10):
        a.step()
    with h5py.File(tmp_path / "ck.h5", "w") as f:
        g = f.create_group("farfield")
        a.save_checkpoint(g)
        assert "wave_pickle" not in g.attrs and g.attrs["wave_theory"] == theory
        assert all(not isinstance(v, np.void) for v in g.attrs.values())
    for _ in range(10):
        a.step()
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        b = FarField.load_checkpoint(f["farfield"])
    assert b.wave is not w and b.wave.name == theory
    if theory == "jonswap":
        assert b.wave.seed == 7 and np.array_equal(b.wave.phases, w.phases)
        assert np.array_equal(b.wave.amplitudes, w.amplitudes)
    for _ in range(10):
        b.step()
    assert np.array_equal(a.eta, b.eta) and np.array_equal(a.phi, b.phi)


def test_checkpoint_never_unpickles(tmp_path):
    """A ``wave_pickle`` attribute (old checkpoints, or a crafted file) is ignored."""
    import pickle

    class Boom:
        def __reduce__(self):
            return (exec, ("raise RuntimeError('unpickled')",))

    from wavecouple.services.waves import make_wave

    w = make_wave(theory="stokes2", height=0.06, period=1.5, depth=0.6)
    a = FarField(length=12.0, dx=0.1, depth=0.6, levels=8, dt=0.04, wave=w,
                 generation=(0.0, 4.0), absorption=(8.0, 12.0), solver="linear")
    with h5py.File(tmp_path / "ck.h5", "w") as f:
        g = f.create_group("farfield")
        a.save_checkpoint(g)
        g.attrs["wave_pickle"] = np.void(pickle.dumps(Boom()))
    with h5py.File(tmp_path / "ck.h5", "r") as f:
        b = FarField.load_checkpoint(f["farfield"])
    assert b.wave.name == "stokes2" and b.wave.height == 0.06
