"""Accuracy measures of the paper's Table III: crest, trough, acc % (eq. 12), acc_h (eq. 13).

Used by the run report (:mod:`wavecouple.services.broker.report`) and by the validation
campaign.  Pure functions on numpy arrays; SI units (t in s, η in m from the
still-water level).  Reflection coefficients live in
:mod:`wavecouple.services.farfield.analysis`, not here.
"""

from __future__ import annotations

import math

import numpy as np

from wavecouple.services.coupling.interface import smoothing_length

__all__ = ["crest_trough", "steady_window", "group_velocity", "acc_percent", "acc_h", "effective_source", "SOURCE_CHI",
           "smoothing_length", "DEFAULT_START_EXTRA_PERIODS", "DEFAULT_FIT_HALFWIDTH"]

DEFAULT_START_EXTRA_PERIODS = 2.0   # zone start-up allowance of steady_window, in periods
DEFAULT_FIT_HALFWIDTH = 0.1  # half-width of the local crest/trough fit, in periods


# --------------------------------------------------------------------------- eqs. 12 and 13


def acc_percent(a_model, a_theory):
    """Eq. 12: acc% = 100 · a_model / a_theory (%), a = crest (or trough) elevation from SWL (m).

    For troughs both are negative and the ratio is positive; 100 % is perfect.
    """
    return 100.0 * np.asarray(a_model, dtype=float) / np.asarray(a_theory, dtype=float)


def acc_h(a_model, a_theory, dp):
    """Eq. 13: acc_h = |a_model − a_theory| / h (dimensionless), h = 1.2·√2·dp, dp in m."""
    return np.abs(np.asarray(a_model, dtype=float) - np.asarray(a_theory, dtype=float)) / smoothing_length(dp)


# --------------------------------------------------------------------------- the wave maker's source


# Where the generation zone effectively makes the wave: the relaxation weight of the
# exponential profile, w = (exp(χ^3.5) − 1)/(e − 1), is 1 % at χ = ln(1 + 0.01 (e − 1))^(1/3.5)
# = 0.312 of the zone length from its inner edge; closer to the edge the zone hardly
# forces the wave, which must travel from there (measured: wave I, far field alone, at
# 22.5 m: 58 % of the theory's crest over 7–12 s when the window is timed from the edge).
SOURCE_CHI = math.log1p(0.01 * (math.e - 1.0)) ** (1.0 / 3.5)


def effective_source(scene: dict) -> float:
    """x (m) from which the incident wave train travels (see SOURCE_CHI); the
    generation zone's inner edge minus 0.31 of its length; 0 without one."""
    gen = (scene.get("farfield") or {}).get("generation")
    if not gen:
        return 0.0
    x0, x1 = float(gen[0]), float(gen[1])
    L = float(scene["flume"]["length"])
    if x0 <= L - x1:   # outer end on the left: the wave leaves through x1
        return x1 - SOURCE_CHI * (x1 - x0)
    return x0 + SOURCE_CHI * (x1 - x0)


# --------------------------------------------------------------------------- steady window


def group_velocity(period: float, depth: float, g: float = 9.81) -> float:
    """Linear group velocity c_g = (ω/k)/2 · (1 + 2kd / sinh 2kd) (m/s), k from ω² = g k tanh kd."""
    if not (period > 0 and depth > 0):
        raise ValueError(f"group_velocity: need period > 0 and depth > 0, got {period}, {depth}")
    w = 2.0 * np.pi / period
    k = max(w * w / g, w / np.sqrt(g * depth))
    for _ in range(100):
        th = np.tanh(k * depth)
        dk = (g * k * th - w * w) / (g * th + g * k * depth * (1.0 - th * th))
        k -= dk
        if abs(dk) < 1e-14 * k:
            break
    kd2 = 2.0 * k * depth
    return 0.5 * w / k * (1.0 + (kd2 / np.sinh(kd2) if kd2 < 700 else 0.0))


def steady_window(t, period: float, ramp: float, *, distance: float = 0.0, depth: float | None = None,
                  start_extra: float | None = None, n_periods: int = 5, g: float = 9.81) -> tuple[float, float]:
    """The steady window (t_start, t_end) (s) over which crests and troughs are averaged.

    Definition (used by the report and the validation campaign):

    1. earliest start  t_s = ramp + distance / c_g + start_extra, with t measured
       from the start of the run (t = 0):
       * ``ramp`` (s): the wave maker's start-up ramp (scene ``wave.ramp``);
       * ``distance`` (m): from the downstream edge of the generation zone to the
         gauge (or zone centre), travelled at the linear group velocity c_g of the
         wave at ``depth`` (m) — the speed of the front of the full-height train;
         for a sloping bed pass the depth that gives the slowest c_g on the path;
       * ``start_extra`` (s, default 2 periods): the zone start-up allowance — the
         SPH zone starts from rest, and one period for the first full wave to
         pass through it and one more for its layers, relaxation and the
         reflection it sends back to settle;
    2. end  t_e = t[-1], the end of the record;
    3. the last ``n_periods`` periods, (t_e − n·T, t_e), when t_e − t_s ≥ n·T;
       otherwise all of (t_s, t_e) if it spans at least one period;
       otherwise ``ValueError`` (the record is too short to hold a steady wave).

    Taking the end of the record rather than the start of the steady part keeps the
    window as far from the start-up transients as the run allows; a record that is
    long enough for the absorption zone's residual reflection to come back is the
    scene's business (the absorption zone is sized for that).
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise ValueError(f"steady_window: the record has {t.size} sample(s), no window")
    if not period > 0:
        raise ValueError(f"steady_window: period must be > 0 s, got {period}")
    if start_extra is None:
        start_extra = DEFAULT_START_EXTRA_PERIODS * period
    travel = 0.0
    if distance > 0:
        if depth is None:
            raise ValueError("steady_window: a travel distance needs the depth for the group velocity")
        travel = distance / group_velocity(period, depth, g)
    t_s = max(float(ramp) + travel + float(start_extra), float(t[0]))
    t_e = float(t[-1])
    if t_e - t_s >= n_periods * period:
        return t_e - n_periods * period, t_e
    if t_e - t_s >= period:
        return t_s, t_e
    raise ValueError(f"steady_window: record ends at {t_e:.4g} s but the steady wave starts only at "
                     f"{t_s:.4g} s (ramp {ramp:.4g} s + travel {travel:.4g} s + start-up {start_extra:.4g} s): "
                     f"need at least one period T = {period:.4g} s after that")


# --------------------------------------------------------------------------- crests and troughs


def _up_crossings(t: np.ndarray, y: np.ndarray, period: float) -> np.ndarray:
    """Times of zero up-crossings of y, robust to noise: crossings are found on a
    running mean over ≈ T/10 and any crossing within T/2 of the previous kept one is
    dropped (a noisy signal crosses zero several times in a row)."""
    dt = float(np.median(np.diff(t)))
    nsm = int(round(0.1 * period / dt))
    if nsm >= 3:
        nsm += (nsm + 1) % 2
        ker = np.ones(nsm) / nsm
        ys = np.convolve(y, ker, mode="same")
        half = nsm // 2
        ys[:half] = np.nan   # incomplete averages at the ends: no crossing there
        ys[-half:] = np.nan
    else:
        ys = y
    i = np.where((ys[:-1] < 0) & (ys[1:] >= 0))[0]
    tc = t[i] - ys[i] * (t[i + 1] - t[i]) / (ys[i + 1] - ys[i])
    kept: list[float] = []
    for tt in tc:
        if not kept or tt - kept[-1] >= 0.5 * period:
            kept.append(float(tt))
    return np.asarray(kept)


def _local_extremum(t: np.ndarray, y: np.ndarray, i: int, k: int, sign: float) -> float:
    """Extremum near sample i from a least-squares polynomial through samples i−k..i+k:
    a quartic when the span holds ≥ 7 samples, else a parabola (≥ 3 samples).  The
    extremum is the polynomial's critical point of the right kind nearest the centre
    within the middle half of the span (the parabola: anywhere in the span); if there is
    none, the fit is re-centred once on the extreme sample of the span, and failing that
    the extreme sample is returned."""
    for _ in range(2):
        lo, hi = max(i - k, 0), min(i + k + 1, y.size)
        npts = hi - lo
        if npts < 3:
            return float(y[i])
        tt = t[lo:hi] - t[i]
        deg = 4 if npts >= 7 else 2
        scale = max(abs(tt[0]), abs(tt[-1]))
        c = np.polyfit(tt / scale, y[lo:hi], deg)
        lim = (0.5 if deg == 4 else 1.0)
        lo_s, hi_s = tt[0] / scale * lim, tt[-1] / scale * lim
        d1 = np.polyder(c)
        d2 = np.polyder(d1)
        best = None
        for r in np.roots(d1):
            if abs(r.imag) > 1e-9 or not lo_s <= r.real <= hi_s:
                continue
            if sign * np.polyval(d2, r.real) >= 0:      # a minimum where a maximum is wanted, or v.v.
                continue
            if best is None or abs(r.real) < abs(best):
                best = r.real
        if best is not None:
            return float(np.polyval(c, best))
        seg = y[lo:hi]
        i_new = lo + int(np.argmax(sign * seg))
        if i_new == i:
            break
        i = i_new
    seg = y[max(i - k, 0):min(i + k + 1, y.size)]
    return float(seg.max() if sign > 0 else seg.min())


def crest_trough(t, eta, period: float, window: tuple[float, float] | None = None, *,
                 fit_halfwidth: float = DEFAULT_FIT_HALFWIDTH, last_periods: int | None = None,
                 refine: bool = True) -> tuple[float, float, int]:
    """Mean crest and mean trough elevations (m from SWL) and the number of waves used.

    ``t`` (s, increasing), ``eta`` (m) a surface-elevation record, ``period`` T (s),
    ``window`` (t_start, t_end) (s; default the whole record, see
    :func:`steady_window`).

    Individual waves are delimited by zero up-crossings of η − mean(η over the
    window) (found on a running mean over T/10, crossings closer than T/2 merged,
    waves shorter than T/2 or longer than 3T/2 skipped, only waves wholly inside
    the window used).  In each wave the crest is the maximum of a least-squares
    quartic through the samples within ±``fit_halfwidth``·T (default T/10) of the
    highest sample (a parabola when that span holds fewer than 7 samples); the
    highest sample is chosen on a running mean over the fit span, so that a noise
    spike does not pick the centre.  The trough likewise from the lowest sample.

    Why a quartic over ±T/10: sub-sample accuracy without noise bias.  Measured on
    Fourier signals with known extremes (T/40 and T/200 sampling): without noise
    the error is ≤ 1e-4 of the first-harmonic amplitude a for a Stokes-3-like
    crest and ≤ 1.3e-3 a for a sharper, stream-function-like one; with white noise
    of rms 0.02 a the bias stays ≤ 0.35 % of a.  A 3-point parabola at the
    highest raw sample is exact without noise but biased by 1.5–2.4 % of a
    outward with that noise (the vertex of a noisy parabola, and the choice of the
    noisiest sample), and the raw sample itself is low by ≈ 3e-3 a at T/40.
    Crest and trough are measured from the still-water level (η = 0), not from
    the mean.
    Returns (nan, nan, 0) when no complete wave lies in the window.

    ``last_periods`` = n delimits the waves otherwise, for a record known to be periodic (a far field
    alone, a steady regular wave): the last n whole periods before the window's end (default the
    record's), one maximum and one minimum in each, each from the parabola through the extreme sample
    and its two neighbours (``refine``; the sample itself without it: the sampled maximum is low by
    O(dt²), ~0.2 % for a steep crest at T/dt = 40); raises ValueError when the record is shorter.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(eta, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"crest_trough: t and eta must be 1-D of one length, got {t.shape}, {y.shape}")
    if last_periods is not None:
        return _crest_trough_of_periods(t, y, period, int(last_periods),
                                        float(t[-1]) if window is None else float(window[1]), refine)
    ok = np.isfinite(t) & np.isfinite(y)
    if window is not None:
        ok &= (t >= window[0]) & (t <= window[1])
    t, y = t[ok], y[ok]
    if t.size < 4:
        return float("nan"), float("nan"), 0
    dt = float(np.median(np.diff(t)))
    k = max(1, int(round(fit_halfwidth * period / dt)))
    tc = _up_crossings(t, y - np.mean(y), period)
    # the extreme sample is chosen on a running mean over the fit span: on the raw samples
    # the noisiest sample would be chosen and the fit centred on it would inherit its bias
    if k >= 1:
        ysel = np.convolve(y, np.ones(2 * k + 1) / (2 * k + 1), mode="same")
        ysel[:k] = y[:k]
        ysel[-k:] = y[-k:]
    else:
        ysel = y
    crests, troughs = [], []
    for ta, tb in zip(tc[:-1], tc[1:]):
        if not 0.5 * period <= tb - ta <= 1.5 * period:
            continue
        idx = np.where((t >= ta) & (t <= tb))[0]
        if idx.size < 3:
            continue
        imax = idx[np.argmax(ysel[idx])]
        imin = idx[np.argmin(ysel[idx])]
        crests.append(_local_extremum(t, y, imax, k, +1.0))
        troughs.append(_local_extremum(t, y, imin, k, -1.0))
    if not crests:
        return float("nan"), float("nan"), 0
    return float(np.mean(crests)), float(np.mean(troughs)), len(crests)


def _vertex(y: np.ndarray, i: int) -> float:
    """Extremum of the parabola through samples i−1, i, i+1 of ``y`` (or y[i] at an end)."""
    if i <= 0 or i >= y.size - 1:
        return float(y[i])
    ym, y0, yp = y[i - 1], y[i], y[i + 1]
    den = ym - 2.0 * y0 + yp
    if den == 0.0:
        return float(y0)
    return float(y0 - (yp - ym) ** 2 / (8.0 * den))


def _crest_trough_of_periods(t: np.ndarray, y: np.ndarray, period: float, n_periods: int, t_end: float,
                             refine: bool) -> tuple[float, float, int]:
    """:func:`crest_trough` with ``last_periods``: one maximum and one minimum per period window."""
    eps = 1e-9 * period
    cr, tr = [], []
    for n in range(n_periods):
        m = np.flatnonzero((t > t_end - (n + 1) * period + eps) & (t <= t_end - n * period + eps))
        if m.size == 0:
            raise ValueError("record shorter than n_periods")
        imax = m[np.argmax(y[m])]
        imin = m[np.argmin(y[m])]
        cr.append(_vertex(y, imax) if refine else y[imax])
        tr.append(_vertex(y, imin) if refine else y[imin])
    return float(np.mean(cr)), float(np.mean(tr)), n_periods
