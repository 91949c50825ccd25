"""Long waves of an irregular sea: first- against second-order generation, far field alone.

    python bench/farfield_long_waves.py                 # ~10 min on 2 cores

A JONSWAP sea (Hs 0.06 m, Tp 2 s, γ 3.3, 128 components over 0.5–3 fp) in 0.6 m of water, generated over
[0, 20] m of a 250 m flume and absorbed over [220, 250] m; the gauge stands at x = 40 m, 20 m from the
generation zone.  The flume is long so that no long wave reflected by the absorption zone (a 30 m zone
reflects them: bench/farfield_cold_start.py) is back at the gauge before the record ends (160 s at
√(gd) = 2.4 m/s).  The first-order components hold no energy below 0.5 fp: what the gauge records there is
the sea's bound long wave (the second-order difference terms, wavecouple.services.waves.second_order) and any free
long wave the generation made.  With ``wave.order = 1`` the relaxation zone imposes a linear sea, whose
missing set-down the nonlinear flume then makes as a free long wave; with ``wave.order = 2`` it imposes the
bound long wave itself.  Printed, at the gauge (mm): Hm0 below 0.5 fp for both, and the target's (the
second-order sea at the gauge over the same times: the bound long wave alone); the free long wave, Hm0
below 0.5 fp of the model's record less the target's (what is not the bound wave, in phase and amplitude);
Hm0 of the whole record.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from wavecouple.services.farfield.analysis import record_gauges
from wavecouple.services.farfield.solver import FarField
from wavecouple.services.waves import make_wave
from wavecouple.services.waves.sea_state import hm0, spectrum

SEA = dict(theory="jonswap", height=0.06, period=2.0, depth=0.6, gamma=3.3, seed=1)
FLUME = dict(length=250.0, dx=0.1, depth=0.6, levels=10, order=6, dt=0.05, generation=(0.0, 20.0),
             absorption=(220.0, 250.0), ramp=4.0)
GAUGE = 40.0


def low_pass(t, y, f_cut: float) -> np.ndarray:
    """y with its Fourier components at and above ``f_cut`` (Hz) removed (mean removed too)."""
    Y = np.fft.rfft(y - y.mean())
    Y[np.fft.rfftfreq(y.size, float(t[1] - t[0])) >= f_cut] = 0.0
    return np.fft.irfft(Y, y.size)


def run(order: int, duration: float, t_start: float) -> dict:
    wave = make_wave(order=order, **SEA)
    ff = FarField(wave=wave, solver="nonlinear", **FLUME)
    t0 = time.perf_counter()
    t, eta = record_gauges(ff, duration, [GAUGE])
    wall = time.perf_counter() - t0
    m = t >= t_start
    band = (0.0, 0.5 / SEA["period"])
    seg = 0.5 * (t[m][-1] - t[m][0])
    f, S = spectrum(t[m], eta[m, 0], segment_s=seg)
    target = make_wave(order=2, **SEA).eta(GAUGE, t[m])
    ft, St = spectrum(t[m], target, segment_s=seg)
    free = low_pass(t[m], eta[m, 0] - target, band[1])
    return dict(order=order, long_mm=1e3 * hm0(f, S, band), target_long_mm=1e3 * hm0(ft, St, band),
                free_mm=4e3 * float(np.std(free)),
                hm0_mm=4e3 * float(np.std(eta[m, 0])), target_hm0_mm=4e3 * float(np.std(target)), wall_s=wall,
                f_resolution=float(f[1] - f[0]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=160.0, help="record length, s")
    ap.add_argument("--start", type=float, default=30.0, help="analysis from this time, s (after the sea's arrival)")
    a = ap.parse_args(argv)
    rows = [run(order, a.duration, a.start) for order in (1, 2)]
    print(f"Gauge x = {GAUGE:g} m, t = {a.start:g}–{a.duration:g} s, long-wave band f < {0.5 / SEA['period']:g} Hz "
          f"(resolution {rows[0]['f_resolution']:.3f} Hz):")
    from wavecouple.services.bench import markdown_table
    print(markdown_table(
        ["generation", "Hm0 below 0.5 fp (mm)", "target's, the bound long wave (mm)",
         "free long wave: model − target below 0.5 fp (mm)", "Hm0 (mm)", "target Hm0 (mm)", "wall (s)"],
        [[f"wave.order = {r['order']}", f"{r['long_mm']:.2f}", f"{r['target_long_mm']:.2f}", f"{r['free_mm']:.2f}",
          f"{r['hm0_mm']:.1f}", f"{r['target_hm0_mm']:.1f}", f"{r['wall_s']:.0f}"] for r in rows]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
