"""Analysis of wave-flume records: incident/reflected separation, gauge recording (crests and
troughs: :func:`wavecouple.services.broker.accuracy.crest_trough`), the discrete dispersion and the RK4
time-step limit of the far field.

Reflection analysis: least-squares separation of incident and reflected
linear waves from N ≥ 2 gauges (E. P. D. Mansard & E. R. Funke 1980, "The
measurement of incident and reflected spectra using a least squares method",
Proc. 17th ICCE, 154–172; for two gauges it is Goda & Suzuki's 1976 method,
"Estimation of incident and reflected waves in random wave experiments",
Proc. 15th ICCE, 828–845).  At each frequency of the record's FFT the complex
gauge amplitudes B_p are fitted by

    B_p = Z_I exp(−i k x_p) + Z_R exp(+i k x_p),

k from the linear dispersion relation at the local depth; K_r =
sqrt(Σ|Z_R|² / Σ|Z_I|²) over a band around the peak frequency.  Gauge
spacings near multiples of half a wavelength make the fit singular: bins
whose 2-column matrix has a condition number above ``max_cond`` are skipped
(Mansard & Funke recommend x12 = L/10, L/6 < x13 < L/3, x13 ≠ L/5, 3L/10).
"""

from __future__ import annotations

import numpy as np

__all__ = ["separate_incident_reflected", "reflection_coefficient",
           "record_gauges", "dtn_matrix", "rk4_dt_limit"]


def _wavenumbers(omega: np.ndarray, depth: float, g: float) -> np.ndarray:
    from wavecouple.services.waves import solve_dispersion

    return np.asarray(solve_dispersion(np.asarray(omega, float), depth, g), float)


def separate_incident_reflected(t, eta_at_gauges, x_gauges, depth: float, g: float = 9.81,
                                f_band: tuple[float, float] | None = None, max_cond: float = 20.0):
    """Least-squares incident/reflected separation (Mansard & Funke 1980).

    t : (nt,) uniformly spaced times (s); eta_at_gauges : (nt, ng) elevations (m);
    x_gauges : (ng,) gauge positions (m), waves incident toward +x; depth (m);
    f_band : (f0, f1) band to analyse (Hz), default all positive frequencies.
    Returns (f (Hz), Z_I, Z_R (complex amplitudes, m), used (bool mask)).
    """
    t = np.asarray(t, float)
    eta = np.asarray(eta_at_gauges, float)
    x = np.asarray(x_gauges, float)
    if eta.shape != (t.size, x.size):
        if eta.shape == (x.size, t.size):
            eta = eta.T
        else:
            raise ValueError("eta_at_gauges must be (nt, ng)")
    if x.size < 2:
        raise ValueError("need at least two gauges")
    dt = np.diff(t)
    if not np.allclose(dt, dt[0], rtol=1e-6, atol=0):
        raise ValueError("times must be uniformly spaced")
    nt = t.size
    B = np.fft.rfft(eta - eta.mean(axis=0), axis=0) * (2.0 / nt)   # (nf, ng) amplitudes
    f = np.fft.rfftfreq(nt, dt[0])
    sel = f > 0
    if f_band is not None:
        sel &= (f >= f_band[0]) & (f <= f_band[1])
    idx = np.flatnonzero(sel)
    ZI = np.zeros(idx.size, complex)
    ZR = np.zeros(idx.size, complex)
    used = np.zeros(idx.size, bool)
    if idx.size == 0:
        return f[idx], ZI, ZR, used
    k = _wavenumbers(2 * np.pi * f[idx], depth, g)
    for n, (i, kk) in enumerate(zip(idx, k)):
        E = np.c_[np.exp(-1j * kk * x), np.exp(1j * kk * x)]
        if np.linalg.cond(E) > max_cond:
            continue
        z = np.linalg.lstsq(E, B[i], rcond=None)[0]
        ZI[n], ZR[n] = z
        used[n] = True
    return f[idx], ZI, ZR, used


def reflection_coefficient(t, eta_at_gauges, x_gauges, depth: float, period: float,
                           band: tuple[float, float] = (0.7, 1.3), g: float = 9.81) -> float:
    """Reflection coefficient K_r = sqrt(E_R/E_I) (dimensionless) of the waves
    recorded at ``x_gauges`` (m; ≥ 2 gauges; incident waves travel +x), from the
    energy in the band ``band`` × 1/period around the peak frequency.

    t : (nt,) uniform times (s), best an integer number of periods long;
    eta_at_gauges : (nt, ng) surface elevation (m); depth : local depth (m);
    period : wave (peak) period (s).
    """
    fp = 1.0 / period
    _, ZI, ZR, used = separate_incident_reflected(t, eta_at_gauges, x_gauges, depth, g,
                                                  (band[0] * fp, band[1] * fp))
    if not used.any():
        raise ValueError("no usable frequency in the band (gauge spacing singular?)")
    EI = np.sum(np.abs(ZI[used]) ** 2)
    ER = np.sum(np.abs(ZR[used]) ** 2)
    return float(np.sqrt(ER / EI))


def record_gauges(ff, t_end: float, x_gauges, every: int = 1):
    """Step ``ff`` (a FarField) to ``t_end`` (s), recording η at ``x_gauges`` (m)
    every ``every`` steps; returns (t (nt,), eta (nt, ng)) including the start."""
    xg = np.atleast_1d(np.asarray(x_gauges, float))
    ts = [ff.t]
    es = [ff.surface(xg)[0]]

    def cb(f):
        if f.step_index % every == 0:
            ts.append(f.t)
            es.append(f.surface(xg)[0])

    ff.run_until(t_end, callback=cb)
    return np.array(ts), np.array(es)


def dtn_matrix(ff) -> np.ndarray:
    """The still-water Dirichlet-to-Neumann matrix G (1/m) of a FarField:
    w̃ = G Φ̃ on the linear path (dense, nx × nx; for analysis only)."""
    op = ff.op
    E = np.zeros((op.n, ff.nx))
    E[op.surf_rows, np.arange(ff.nx)] = 1.0
    X = ff._lu0.solve(E)
    P = X.reshape(ff.nx, op.nz, ff.nx)
    return np.einsum("izc,z->ic", P, op.Ds_top) / ff.h[:, None]


def rk4_dt_limit(ff, g: float = 9.81) -> tuple[float, float]:
    """Largest stable RK4 time step (s) of the linearised far field without
    relaxation: the eigenvalues λ of d/dt[η, Φ̃] = [[0, G], [−g, 0]][η, Φ̃] must
    satisfy |1 + z + z²/2 + z³/6 + z⁴/24| ≤ 1 at z = λ dt.  Returns
    (dt_max, max Re λ (1/s), > 0 if the semi-discrete system itself grows)."""
    Gm = dtn_matrix(ff)
    mu = np.linalg.eigvals(Gm)
    lam = np.concatenate([np.sqrt(-g * mu + 0j), -np.sqrt(-g * mu + 0j)])
    re_max = float(np.max(lam.real))

    def stable(dt):
        z = lam * dt
        R = 1 + z + z * z / 2 + z ** 3 / 6 + z ** 4 / 24
        # allow the weak growth the semi-discrete system itself has (not the step's fault)
        return np.all(np.abs(R) <= np.maximum(1.0 + 1e-9, np.exp(z.real) * (1 + 1e-9)))

    lo, hi = 0.0, 10.0 / np.max(np.abs(lam))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return lo, re_max
