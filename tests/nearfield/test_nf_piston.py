"""Stand-alone SPH flume with a piston wavemaker: wave height two wavelengths
from the paddle against the first-order piston transfer function.

Case (cases.py ``piston``): depth d = 0.25 m, kd = 1 (T = 1.149 s, L = 1.571 m),
target H = 0.05 m (H/d = 0.2, ka = 0.1), dp = H/4 = 0.0125 m (d/dp = 20);
the left layers move as one rigid paddle, X(t) = S/2 r(t) sin(omega t),
S = H (sinh 2kd + 2kd) / (2 (cosh 2kd - 1)) (Dean & Dalrymple 1991 eq. 6.22),
half-cosine ramp over 1.5 T; damping zone from 2.5 L to 3.5 L (end of the
flume).  The cost of a wave flume is ~(d/dp)^3 (particles (L d)/dp^2 times
steps ~ T c0/h ~ d/dp), so this is the coarsest meaningful resolution:
3.3e8 particle-steps (the suggested d = 0.25 m, H = 0.02 m, dp = H/6 would be
1.5e10, hours on 2 cores).

Measured by zero-crossing analysis (up-crossings) of the gauge record at
x = 2 L over the steady waves: those that start after the ramp's end has
reached the gauge at the group velocity, t > (1.5 + 2 L / c_g / T + 0.4) T.

Boundaries: mDBC (``boundary="mdbc"``, English et al. 2022, DualSPHysics 5's
modified dynamic boundary particles) and free-slip walls
(``visco_bound_factor=0``).  Why: the comparison is with the inviscid transfer
function, and the fluid's artificial viscosity against a wall, nu = alpha h c0 / 8
~ 4e-4 m^2/s here (400 times water's), makes a Stokes layer ~1 dp thick that
costs the wave ~5 % over 2 L, where this flume with water's nu would lose ~0.5 %
(laminar bed boundary layer, Hunt 1952); and DBC's paddle, whose density comes
from continuity, loses ~4 % at generation, of which mDBC, whose density is
extrapolated from the fluid at mirrored ghost nodes, recovers about half.

Result (run 2026-12-14, 10 992 particles, 224 s wall on 2 threads for 8 T):
the three steady waves at 2 L are **0.952, 0.979, 0.961 H (mean 0.964,
-3.6 %)**, zero-crossing periods 0.995, 0.993, 0.998 T; at L and 1.5 L the
means are 0.963 H.  A 12 T record (the same flume, 1 thread) keeps it: seven
steady waves at 2 L, 0.939-0.979 H, mean 0.960 H (L: 0.976, 1.5 L: 0.975).
Finer, dp = H/6 (12 T, 22 974 particles), it is LOWER: seven waves at 2 L,
0.938-0.962 H, mean **0.945 H (-5.5 %, just outside the 5 %)**; L 0.966,
1.5 L 0.957.  So this pass at H/4 is not a converged result: the wave's slow
decay along the flume (first harmonic 0.980 at 0.25 L to 0.939 at 2 L at
H/6) does not shrink with dp, with DBC or mDBC (RESULTS_nearfield.md); its
cause is not known.  The fully nonlinear far field, given the same wave as
linear in a relaxation zone (bench/farfield_piston_reference.py), keeps the
height at 1.007-1.027 H from 0.25 L to 2 L (its first harmonic falls 2 %).  With DualSPHysics' defaults (DBC, no-slip walls) the same
flume gives 0.914 and 0.896 H at 2 L (mean 0.905, -9.5 %: fails), with mDBC
and no-slip walls 0.907 H (first harmonic), with DBC and free slip 0.938 H
(first harmonic; bench/nearfield_piston_variants.py, RESULTS_nearfield.md).

History: the wave is right in period and phase speed (L -> 2 L: 1.008 of
linear theory); with DBC the deficit did not shrink with dp (0.87 / 0.785 H
at L / 2 L for dp = H/3, 0.915 / 0.905 H for H/4, 0.916 / 0.896 H for H/6),
nor with a 2 L absorber (Kr 0.006, incident height 0.864 H); session 7 split
DBC's 10 % at 2 L into ~4 % lost at generation (before 0.25 L, independent of
dp, H, alpha, the absorber and the paddle's profile), ~4 % from the walls'
no-slip drag and ~2.5 % of amplitude-dependent decay along the flume.
"""
import math

import h5py
import numpy as np
import pytest

from wavecouple.services.nearfield.cases import run_case
from wavecouple.services.nearfield.wavemaker import piston_stroke


def zero_crossing_heights(t, eta, t_start):
    """Heights (max - min between consecutive zero up-crossings about the mean
    of the window) and start times of the waves that start after t_start."""
    m = t >= t_start
    tt, e = t[m], eta[m] - np.mean(eta[m])
    up = np.where((e[:-1] < 0) & (e[1:] >= 0))[0]
    tc = tt[up] - e[up] * (tt[up + 1] - tt[up]) / (e[up + 1] - e[up])
    hs = np.array([e[up[k]:up[k + 1] + 1].max() - e[up[k]:up[k + 1] + 1].min()
                   for k in range(up.size - 1)])
    return hs, tc[:-1], np.diff(tc)


@pytest.mark.slow
def test_piston_wave_height_two_wavelengths(tmp_path):
    """Asserted: >= 3 steady waves at x = 2 L; their mean zero-crossing period
    within 2 % of T; their mean zero-crossing height within 5 % of the target H
    (measured 0.964 H; module doc)."""
    s = dict(depth=0.25, kd=1.0, height=0.05, dp=0.0125, wavelengths=2.5,
             damping_wavelengths=1.0, periods=8.0, ramp_periods=1.5, output_dt=0.01,
             boundary="mdbc", visco_bound_factor=0.0)
    p = run_case("piston", s, tmp_path)
    with h5py.File(p) as f:
        assert f.attrs["status"] == "complete"
        t = f["case/time"][:]
        eta = f["case/eta"][:]
        xg = f["case/gauge_x"][:]
        at = dict(f["case"].attrs)
    T, L, H = at["period"], at["wavelength"], at["target_height"]
    kd = 2 * math.pi / L * s["depth"]
    assert abs(kd - 1.0) < 1e-9 and abs(at["stroke"] - piston_stroke(H, T, s["depth"])) < 1e-12
    cg = 0.5 * (1 + 2 * kd / math.sinh(2 * kd)) * L / T
    j = int(np.argmin(np.abs(xg - 2 * L)))
    assert abs(xg[j] - 2 * L) < 1e-9
    t_steady = (s["ramp_periods"] + 2 * L / cg / T + 0.4) * T
    hs, t0s, ts = zero_crossing_heights(t, eta[:, j], t_steady)
    assert hs.size >= 3, (hs, t0s)
    assert abs(ts.mean() / T - 1) < 0.02, ts / T
    assert abs(hs.mean() / H - 1) < 0.05, hs / H
