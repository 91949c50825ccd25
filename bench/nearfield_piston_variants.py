"""Where the piston wave's height goes: the stand-alone piston flume of
tests/nearfield/test_nf_piston.py (d 0.25 m, kd 1, H 0.05 m, dp H/4, damping
zone from 2.5 L to 3.5 L, 8 T, half-cosine ramp 1.5 T) run with one setting
changed at a time, so that each suspect of the height deficit is measured.

For each gauge (in wavelengths from the paddle) it prints the height per period
(max - min) and two estimates of the first-harmonic amplitude over the last two
periods (least-squares fit of a mean, the first and the second harmonic):

* ``gauge``: the DualSPHysics-style surface gauge (kernel mass threshold);
* ``strip``: the fluid volume (sum of m / rho) in a strip L/20 wide centred on
  the gauge, divided by its width (corrected for the strip's averaging,
  sinc(pi/20)); independent of the gauge's threshold, but it reads the column's
  compression as a lower surface (~1-3 % at coefsound 10).

Both are given as 2 a1 / H (1 = the first-order piston transfer function,
Dean & Dalrymple 1991 eq. 6.22).  ~3 min per variant at dp = H/4 on 2 cores.

    python bench/nearfield_piston_variants.py \\
        --variant 'defaults:{}' --variant 'free-slip:{"visco_bound_factor": 0}' \\
        --variant 'finer:{"dp": 0.008333, "visco_bound_factor": 0}' ...

A variant's JSON holds NearField keywords (alpha, delta, coefsound,
visco_bound_factor, ...) and the case's own: ``height`` (m), ``dp`` (m),
``wavelengths`` (flume before the damping zone), ``damping_wavelengths``,
``periods``, ``gauges`` (list, in wavelengths), ``profile`` ('piston', or
'progressive': each layer moved with the linear progressive wave's particle
displacement at its depth instead of as one rigid paddle).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from wavecouple.services.nearfield.cases import piston_flume
from wavecouple.services.nearfield.wavemaker import piston_displacement, piston_stroke

DEPTH, KD, RAMP_PERIODS, OUTPUT_DT = 0.25, 1.0, 1.5, 0.01


def first_harmonic(t, y, omega, periods=2.0):
    """Amplitude of the first harmonic of y(t) over the last ``periods`` periods."""
    m = t >= t[-1] - periods * 2 * math.pi / omega
    tt = t[m]
    A = np.column_stack([np.ones(tt.size), np.cos(omega * tt), np.sin(omega * tt),
                         np.cos(2 * omega * tt), np.sin(2 * omega * tt)])
    c, *_ = np.linalg.lstsq(A, y[m], rcond=None)
    return math.hypot(c[1], c[2])


def run_variant(tag, spec, threads=2):
    spec = dict(spec)
    H = float(spec.pop("height", 0.05))
    dp = float(spec.pop("dp", H / 4))
    wl = float(spec.pop("wavelengths", 2.5))
    dwl = float(spec.pop("damping_wavelengths", 1.0))
    periods = float(spec.pop("periods", 8.0))
    gauges = np.asarray(spec.pop("gauges", [0.25, 0.5, 1.0, 1.5, 2.0]), float)
    profile = spec.pop("profile", "piston")
    spec.setdefault("coefsound", 10.0)
    d = DEPTH
    nf, T, L = piston_flume(depth=d, kd=KD, height=H, dp=dp, wavelengths=wl, damping_wavelengths=dwl,
                            threads=threads, **spec)
    k, omega, length = 2 * math.pi / L, 2 * math.pi / T, nf.x1
    zl = nf.layer_z["left"]
    if profile == "piston":
        shape, fac = np.ones_like(zl), 1.0
    elif profile == "progressive":
        shape = np.cosh(k * (np.minimum(zl, 0.0) + d)) / math.sinh(k * d)
        fac = (H / 2) / (0.5 * piston_stroke(H, T, d))
    else:
        raise ValueError(f"profile = {profile!r}: use 'piston' or 'progressive'")
    xg = gauges * L
    strip = L / 20
    ts, eta, vol, X, near, gap = [], [], [], [], [], []
    bands = np.linspace(-d, 0.0, 6)
    t0 = time.perf_counter()
    for i in range(1, int(round(periods * T / OUTPUT_DT)) + 1):
        t1 = i * OUTPUT_DT
        a = fac * float(piston_displacement(nf.t, H, T, d, RAMP_PERIODS))
        b = fac * float(piston_displacement(t1, H, T, d, RAMP_PERIODS))
        nf.advance(t1, left=(a * shape, b * shape))
        px, pz, _, _, rho = nf.particles("fluid")
        v = nf.mass / rho
        ts.append(t1)
        X.append(b)
        near.append(v[px < 0.25 * L].sum())
        # gap between the paddle's face (its front column) and the first fluid column, per depth band
        lx = nf.particles("layer")[0]
        face = lx[lx < 0.5 * length].max()
        gap.append([px[m].min() - face if (m := (pz >= lo) & (pz < hi) & (px < 0.3 * L)).any() else np.nan
                    for lo, hi in zip(bands[:-1], bands[1:])])
        eta.append(nf.surface_elevation(xg))
        vol.append([v[np.abs(px - x) < strip / 2].sum() / strip - d for x in xg])
    t, eta, vol, X, near, gap = map(np.array, (ts, eta, vol, X, near, gap))
    sinc = math.sin(math.pi / 20) / (math.pi / 20)
    print(f"{tag}: {json.dumps(spec)} height {H} dp {dp:g} profile {profile}; {nf.N} particles, "
          f"{time.perf_counter() - t0:.0f} s wall")
    for j, x in enumerate(gauges):
        per = [np.ptp(eta[(t >= n * T) & (t < (n + 1) * T), j]) / H for n in range(int(t[-1] / T))]
        g1 = 2 * first_harmonic(t, eta[:, j], omega) / H
        s1 = 2 * first_harmonic(t, vol[:, j], omega) / H / sinc
        print(f"  {x:.2f} L: per period " + " ".join(f"{h:.3f}" for h in per)
              + f" | first harmonic: gauge {g1:.3f}, strip {s1:.3f}")
    xa = first_harmonic(t, X, omega)
    print(f"  paddle: fluid volume in x < 0.25 L oscillates at {first_harmonic(t, near, omega) / (xa * d):.3f} of the "
          f"swept volume X d (the transfer function's progressive wave: {H / piston_stroke(H, T, d):.3f}); "
          "gap to the first fluid column, amplitude per depth band (bed to surface): "
          + ", ".join(f"{1e3 * first_harmonic(t, gap[:, j], omega):.2f}" for j in range(gap.shape[1])) + " mm")
    sys.stdout.flush()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variant", action="append", default=[], metavar="TAG:JSON")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--quick", action="store_true",
                    help="a smoke run (dp H/3, 4 T, for `wavecouple bench --quick`), not the figures")
    a = ap.parse_args(argv)
    for v in a.variant or ["defaults:{}"]:
        tag, _, js = v.partition(":")
        spec = json.loads(js or "{}")
        if a.quick:
            spec.update(dp=0.05 / 3, periods=4.0)
        run_variant(tag, spec, a.threads)


if __name__ == "__main__":
    sys.exit(main())
