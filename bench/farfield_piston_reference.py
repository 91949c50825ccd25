"""The piston test's wave in the far field (fully nonlinear potential flow): an independent reference for
how a linearly generated wave of H/d = 0.2 evolves along the flume, without any SPH.

The wave of tests/nearfield/test_nf_piston.py (d = 0.25 m, kd = 1, T = 1.149 s, H = 0.05 m) is imposed
as the linear (Airy) wave in a 3 m relaxation zone (the far field's generation) and propagates over
2 L to an absorber, solved by the FNPF far field (``solver="direct"``: the nonlinear path; "auto" would
take the linear one for an Airy wave).  At 0.25, 0.5, 1, 1.5 and 2 L from the zone's edge it prints the
zero-crossing-free measures the SPH bench uses: the first harmonic over the last two periods (2 a1 / H)
and crest, trough and crest-to-trough over them.  ~1 min on one core.

    python bench/farfield_piston_reference.py [--height 0.05] [--dx 0.05]

Measured (2026-12-14, dx 0.05 m, 10 levels, dt 0.02 s, 12 T, absorber from 3 m past the last gauge; 38 s):
first harmonic 0.997, 0.984, 0.975, 0.977, 0.975 and crest-to-trough 1.017, 1.027, 1.007, 1.007, 1.009 H: the
first harmonic of the nonlinear wave falls ~2 % over 2 L (energy into the harmonics) while its height stays
at H.  With the absorber 0.8 m past the last gauge instead the first harmonic reads 0.975-0.995 and the
height 1.007-1.042 H: the absorber's reflection moves these by 1-2 %.  At dx 0.025 m (`--dx 0.025`, 3 min):
first harmonic 0.994, 0.988, 0.971, 0.982, 0.968 and crest-to-trough 1.010, 1.010, 1.015, 0.997, 1.022 H (the
crest/trough split moves with the free second harmonic's beat; the height and first harmonic agree with
dx 0.05 m to 1-2 %).
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from wavecouple.schemas.scene import validate_scene
from wavecouple.services.farfield.analysis import record_gauges
from wavecouple.services.farfield.build import farfield_from_scene
from wavecouple.services.nearfield.wavemaker import wavenumber

DEPTH, KD = 0.25, 1.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--height", type=float, default=0.05, help="wave height H, m")
    ap.add_argument("--dx", type=float, default=0.05, help="far-field grid spacing, m")
    ap.add_argument("--periods", type=float, default=12.0)
    a = ap.parse_args(argv)
    k = KD / DEPTH
    T = 2 * math.pi / math.sqrt(9.81 * k * math.tanh(KD))
    assert abs(wavenumber(T, DEPTH) - k) < 1e-9 * k
    L = 2 * math.pi / k
    edge = 3.0
    offs = np.array([0.25, 0.5, 1.0, 1.5, 2.0])
    data = dict(
        name="ff-piston-reference",
        flume=dict(length=edge + 2 * L + 8.0, depth=DEPTH),
        wave=dict(theory="airy", height=a.height, period=T, ramp=1.5 * T),
        farfield=dict(dx=a.dx, levels=10, order=6, dt=0.4 * a.dx, generation=[0.0, edge],
                      absorption=[edge + 2 * L + 3.0, edge + 2 * L + 8.0]),
        coupling=dict(mode="none"),
        run=dict(duration=a.periods * T, gauges=(edge + offs * L).tolist()),
    )
    scene, warnings = validate_scene(data, "farfield_piston_reference")
    for w in warnings:
        print("warning:", w)
    ff = farfield_from_scene(scene, solver="direct")
    xg = np.asarray(scene.run.gauges, float)
    t, eta = record_gauges(ff, float(scene.run.duration), xg)
    om = 2 * math.pi / T
    last = t > t[-1] - 2 * T
    A = np.c_[np.cos(om * t[last]), np.sin(om * t[last]), np.ones(last.sum())]
    H = a.height
    print(f"H {H} m, d {DEPTH} m, kd {KD}, T {T:.4f} s, L {L:.4f} m; dx {a.dx} m; {a.periods:g} T")
    for j, o in enumerate(offs):
        c = np.linalg.lstsq(A, eta[last, j], rcond=None)[0]
        e = eta[last, j]
        print(f"  {o:.2f} L: first harmonic {2 * math.hypot(c[0], c[1]) / H:.3f}, crest {2 * e.max() / H:.3f}, "
              f"trough {-2 * e.min() / H:.3f}, crest-to-trough {np.ptp(e) / H:.3f} (units of H/2, H/2, H/2, H)")


if __name__ == "__main__":
    main()
