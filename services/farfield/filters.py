"""Optional filters of the free-surface state (off unless a scene asks).

* Savitzky–Golay smoothing (A. Savitzky & M. J. E. Golay 1964, Anal. Chem. 36,
  1627–1639) of η and Φ̃, as OceanWave3D applies it to suppress the saw-tooth
  instability of collocated high-order schemes on steep waves
  (Engsig-Karup et al. 2009, §5).  Amplitude response per application
  (symmetric stencil, measured with scipy.signal.savgol_coeffs), by points
  per wavelength:

  ========  ======  ======  ======  =====  =====  =====
  (13, d)   2       3       4       5      8      16
  ========  ======  ======  ======  =====  =====  =====
  d = 6     −0.20   −0.19   0.071   0.63   0.979  1.000
  d = 10    −0.40   0.75    0.978   0.998  1.000  1.000
  ========  ======  ======  ======  =====  =====  =====

  (the 2-point mode is damped 5× by (13, 6), not removed).  Degree 6 every
  step over-smooths a steep wave (its harmonics sit at 5–10 points per
  wavelength); a higher degree and/or ``smoothing_every`` > 1 damps only the
  near-grid-scale modes (bench/RESULTS_farfield.md).
* A breaking filter: where a crest is about to break — the horizontal surface
  particle speed exceeds a fraction ``beta`` of the local celerity
  (kinematic criterion, e.g. Barthelemy et al. 2018, J. Fluid Mech. 841, 463)
  or the surface slope exceeds ``max_slope`` (the Stokes limiting crest has
  slope tan 30° ≈ 0.577) — η and Φ̃ are smoothed locally with a strong
  (degree-2) Savitzky–Golay filter over a few points, which removes energy
  from the breaking crest only.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

__all__ = ["savgol_smooth", "highorder_smooth", "breaking_mask"]


def savgol_smooth(q: np.ndarray, window: int = 13, degree: int = 6, periodic: bool = False) -> np.ndarray:
    """Savitzky–Golay smoothed copy of ``q`` (same units)."""
    mode = "wrap" if periodic else "interp"
    return savgol_filter(q, window, degree, mode=mode)


def highorder_smooth(q: np.ndarray, window: int = 13, periodic: bool = False) -> np.ndarray:
    """Explicit high-order low-pass filter of ``window`` = 2p + 1 points:
    q − (−δ²/4)^p q, δ² the second difference; amplitude response
    1 − sin^(2p)(k dx/2): exactly 0 for the 2-point mode, 1 − 2^(−p) at 4 points
    per wavelength (p = 6: 2.5 ppw 0.45, 3 ppw 0.82, 4 ppw 0.984, 5 ppw 0.9983,
    8 ppw 1 − 1e-5).  Unlike Savitzky–Golay it removes the grid-scale saw-tooth
    while leaving a steep wave's harmonics almost untouched.  With walls the
    p points next to each end are left unfiltered."""
    p = (int(window) - 1) // 2
    q = np.asarray(q, float)
    if p < 1:
        return q.copy()
    if periodic:
        r = q
        for _ in range(p):
            r = -(np.roll(r, 1) - 2.0 * r + np.roll(r, -1)) / 4.0
        return q - r
    if q.size <= 2 * p:
        return q.copy()
    r = q
    for _ in range(p):
        r = -(r[:-2] - 2.0 * r[1:-1] + r[2:]) / 4.0
    out = q.copy()
    out[p:q.size - p] -= r
    return out


def breaking_mask(u_surf: np.ndarray, celerity: np.ndarray | float, eta_x: np.ndarray,
                  beta: float = 0.85, max_slope: float = 0.5, spread: int = 4) -> np.ndarray:
    """Boolean mask of grid points to filter: |ũ| > β c or |η_x| > ``max_slope``,
    widened by ``spread`` points to each side."""
    hit = (np.abs(u_surf) > beta * np.abs(celerity)) | (np.abs(eta_x) > max_slope)
    if not hit.any() or spread <= 0:
        return hit
    k = np.ones(2 * spread + 1)
    return np.convolve(hit.astype(float), k, mode="same") > 0
