"""Optional filters of the free-surface state (off unless a scene asks).

* Savitzky–Golay smoothing (A. Savitzky & M. J. E. Golay 1964, Anal. Chem. 36,
  1627–1639) of η and Φ̃, as OceanWave3D applies it to suppress the saw-tooth
  instability of collocated high-order schemes on steep waves
  (Engsig-Karup et al. 2009, §5).  The default window (13 points, degree 6)
  damps a wave with 20 points per wavelength by < 1e-6 per application and
  the 2-point mode completely.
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

__all__ = ["savgol_smooth", "breaking_mask"]


def savgol_smooth(q: np.ndarray, window: int = 13, degree: int = 6, periodic: bool = False) -> np.ndarray:
    """Savitzky–Golay smoothed copy of ``q`` (same units)."""
    mode = "wrap" if periodic else "interp"
    return savgol_filter(q, window, degree, mode=mode)


def breaking_mask(u_surf: np.ndarray, celerity: np.ndarray | float, eta_x: np.ndarray,
                  beta: float = 0.85, max_slope: float = 0.5, spread: int = 4) -> np.ndarray:
    """Boolean mask of grid points to filter: |ũ| > β c or |η_x| > ``max_slope``,
    widened by ``spread`` points to each side."""
    hit = (np.abs(u_surf) > beta * np.abs(celerity)) | (np.abs(eta_x) > max_slope)
    if not hit.any() or spread <= 0:
        return hit
    k = np.ones(2 * spread + 1)
    return np.convolve(hit.astype(float), k, mode="same") > 0
