"""Far field over varying bathymetry: a submerged trapezoidal bar in a closed
basin (issue 3): stable, and the water volume conserved."""

import numpy as np

from wavecouple.services.farfield.solver import FarField

BAR = [[0.0, 0.5], [8.0, 0.5], [9.0, 0.2], [11.0, 0.2], [12.0, 0.5], [20.0, 0.5]]


def test_trapezoidal_bar_closed_basin_volume_conserved():
    """20 m basin, 0.5 m deep with a bar to 0.2 m depth (slopes 0.3), a 5 cm
    Gaussian hump (nonlinear: η/h up to 0.25 over the bar) released at x = 4 m;
    nonlinear path, dx 0.1 m, 10 levels, dt 0.04 s, 15 s (two passes over the
    bar): no blow-up and ∫(h + η) dx conserved to 1e-6 relative at every step
    (measured 7e-7)."""
    ff = FarField(length=20.0, dx=0.1, bathymetry=BAR, levels=10, dt=0.04, solver="gmres")
    assert ff.h.min() == 0.2 and abs(ff.op.hx).max() > 0.2
    ff.set_state(0.05 * np.exp(-((ff.x - 4.0) / 0.5) ** 2), np.zeros(ff.nx))
    v0 = ff.volume()
    total = np.trapezoid(ff.h, ff.x) + v0
    drift = 0.0
    emax_bar = 0.0
    bar = (ff.x >= 9.0) & (ff.x <= 11.0)
    while ff.t < 15.0 - 1e-9:
        ff.step()
        drift = max(drift, abs(ff.volume() - v0) / total)
        emax_bar = max(emax_bar, np.abs(ff.eta[bar]).max())
    assert np.all(np.isfinite(ff.eta))
    assert emax_bar > 0.01          # the waves did cross the bar
    assert drift < 1e-6, drift


def test_sloping_bed_operator_is_exact_for_a_linear_potential():
    """The assembled σ operator (sloping bed, surface η ≠ 0) applied to the
    harmonic φ = (x − 10)² − z² on the mapped grid vanishes on the interior rows
    to round-off (the FD stencils are exact for quadratics), away from the
    kinks of the piecewise-linear bed (residual there 3e-4 of φ) and the end
    walls (whose mirror closure assumes a wall-symmetric field); the bed rows
    vanish for φ = const."""
    ff = FarField(length=20.0, dx=0.05, bathymetry=BAR, levels=12, dt=0.04, solver="gmres")
    op = ff.op
    eta = 0.02 * np.sin(0.8 * ff.x)
    A = op.assemble(eta)
    d = ff.h + eta
    Z = op.sigma[None, :] * d[:, None] - ff.h[:, None]          # physical z at nodes
    X = np.broadcast_to(ff.x[:, None], Z.shape)
    phi = (X - 10.0) ** 2 - Z ** 2                               # harmonic
    r = (A @ phi.ravel()).reshape(Z.shape)
    interior = op.m_int.reshape(Z.shape) > 0
    interior[:4] = interior[-4:] = False
    for xk in (8.0, 9.0, 11.0, 12.0):        # the bar's kinks: z(σ) not smooth there
        interior[np.abs(ff.x - xk) < 3.5 * ff.dx] = False
    assert np.abs(r[interior]).max() < 1e-6
    assert np.abs(A @ np.ones(op.n) - op.m_surf).max() < 1e-9   # bed rows: constant φ
