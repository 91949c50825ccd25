"""The damped free decay of a floating body: the least-squares damped cosine that gives a decay record's
natural period and damping ratio (the SPH free-decay runs of the validation campaign, linear potential
flow's own decay of services/waves/floating.py, the decay studies in bench/).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["fit_decay", "cycle_damping"]


def fit_decay(t, z) -> dict:
    """Least-squares fit z(t) = z_eq + A e^{−ζ ω_n t} cos(ω_d t + φ), ω_d = ω_n √(1−ζ²).

    Start from zero-crossings (period) and the logarithmic decrement of the peaks;
    refined by scipy.optimize.least_squares.  Returns z_eq (m), T_d (s, damped
    period), T_n (s, undamped natural period), zeta (damping ratio), A (m), rms
    residual (m), and phi (rad) and t0 (s, the record's start, from which the cosine runs)."""
    from scipy.optimize import least_squares

    t = np.asarray(t, float)
    z = np.asarray(z, float)
    t0 = t[0]
    tt = t - t0
    z_eq0 = float(np.mean(z[tt > 0.5 * (tt[-1])])) if tt[-1] > 0 else float(z[-1])
    y = z - z_eq0
    s = np.sign(y)
    cross = np.flatnonzero(s[:-1] * s[1:] < 0)
    if cross.size >= 3:
        tc = tt[cross]
        Td0 = 2.0 * float(np.median(np.diff(tc)))
    else:
        Td0 = max(tt[-1] / 2, 1e-3)
    A0 = float(y[0]) if y[0] != 0 else float(np.max(np.abs(y)))

    def model(p):
        zeq, A, zeta, wd, phi = p
        wn = wd / math.sqrt(max(1e-12, 1 - zeta * zeta))
        return zeq + A * np.exp(-zeta * wn * tt) * np.cos(wd * tt + phi)

    best = None
    for zeta0 in (0.05, 0.15, 0.3):
        p0 = [z_eq0, A0, zeta0, 2 * math.pi / Td0, 0.0]
        try:
            r = least_squares(lambda p: model(p) - z, p0,
                              bounds=([-np.inf, -np.inf, 0.0, 0.1, -math.pi], [np.inf, np.inf, 0.95, 100.0, math.pi]))
        except Exception:  # noqa: BLE001
            continue
        if best is None or r.cost < best.cost:
            best = r
    zeq, A, zeta, wd, phi = best.x
    wn = wd / math.sqrt(1 - zeta * zeta)
    return dict(z_eq=float(zeq), A=float(A), zeta=float(zeta), T_d=float(2 * math.pi / wd),
                T_n=float(2 * math.pi / wn), rms=float(np.sqrt(np.mean(best.fun ** 2))), phi=float(phi), t0=float(t0))



def cycle_damping(t, z, z_eq: float = 0.0, *, min_amplitude: float = 0.0) -> list[float]:
    """The damping ratio of each whole cycle of a decay record: δ = ln(a_k / a_{k+2}) over the extremes
    a_k of |z − z_eq| (one each half cycle, between zero crossings; the release counts) one period
    apart, ζ_k = δ / √(4π² + δ²).  A linear (viscous) damping gives the same ζ every cycle; a loss of the
    same size every cycle (Coulomb friction) gives a ζ that grows as the motion decays.  ``t`` only
    orders the record (uniform or not); extremes below ``min_amplitude`` end the list (noise)."""
    a = np.abs(np.asarray(z, float) - z_eq)
    y = np.asarray(z, float) - z_eq
    cross = np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    amp = []
    for lo, hi in zip(np.r_[0, cross + 1], np.r_[cross + 1, len(y)]):
        k = lo + int(np.argmax(a[lo:hi]))
        if k == len(y) - 1 or a[k] <= min_amplitude:  # the record ends before this extreme, or noise
            break
        amp.append(a[k])
    return [math.log(amp[k] / amp[k + 2]) / math.sqrt(4 * math.pi ** 2 + math.log(amp[k] / amp[k + 2]) ** 2)
            for k in range(len(amp) - 2)]
