"""Long-run stability of the far field (issue 3): N periods of a wave in the
paper's 50 m flume (generation [0, 20] m, absorption [30, 50] m), wave height
at x = 22.5 m per period; drift between period 20 and the last.

    python bench/farfield_stability.py III --periods 200
    python bench/farfield_stability.py steep90 --periods 200 --dt 0.025 --smoothing --breaking-filter
    python bench/farfield_stability.py steep90 --box --ppw 50 --dt 0.02 --periods 200 \
        --smoothing --smoothing-every 10 --sg-window 13 --sg-degree 10

``--box``: a periodic box one wavelength long (``--ppw`` points per wavelength,
gauge at x = 0) instead of the flume; no relaxation zones.
``--smoothing-every n``: the Savitzky–Golay filter (``--sg-window``,
``--sg-degree``) every n-th step (OceanWave3D filters every few steps);
``--filter highorder``: the explicit filter 1 − sin^(2p)(k dx/2) instead
(window 2p + 1 = ``--sg-window``).

"III": stream function H 0.15 m, T 2 s, d 0.7 m.  "steep90": stream function,
T 2 s, d 0.7 m, H = 0.9 × the highest steady wave (Fenton's fit of Williams,
wavecouple.services.waves.stream.max_height) for its own wavelength, H ≈ 0.419 m.
Hot start (initial="wave").  Prints one line per 10 periods and a summary.
"""

import argparse
import time

import numpy as np

from wavecouple.services.broker.accuracy import crest_trough
from wavecouple.services.farfield.analysis import record_gauges
from wavecouple.services.farfield.solver import FarField
from wavecouple.services.waves import make_wave


def steep90(T=2.0, d=0.7):
    from wavecouple.services.waves.stream import max_height
    H = 0.3
    for _ in range(8):
        w = make_wave(theory="stream", height=H, period=T, depth=d)
        H = 0.9 * max_height(w.wavelength, d)
    return make_wave(theory="stream", height=H, period=T, depth=d)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("case", choices=["III", "steep90"])
    p.add_argument("--periods", type=int, default=200)
    p.add_argument("--dx", type=float, default=0.1)
    p.add_argument("--dt", type=float, default=0.05)
    p.add_argument("--levels", type=int, default=10)
    p.add_argument("--smoothing", action="store_true")
    p.add_argument("--breaking-filter", action="store_true")
    p.add_argument("--box", action="store_true")
    p.add_argument("--ppw", type=int, default=50)
    p.add_argument("--smoothing-every", type=int, default=1)
    p.add_argument("--sg-window", type=int, default=13)
    p.add_argument("--sg-degree", type=int, default=6)
    p.add_argument("--filter", choices=["savgol", "highorder"], default="savgol")
    a = p.parse_args()
    T = 2.0
    w = make_wave(theory="stream", height=0.15, period=T, depth=0.7) if a.case == "III" else steep90()
    filt = dict(smoothing=a.smoothing, breaking_filter=a.breaking_filter,
                smoothing_every=a.smoothing_every, smoothing_window=a.sg_window,
                smoothing_degree=a.sg_degree, smoothing_filter=a.filter)
    if a.box:
        a.dx = w.wavelength / a.ppw
        ff = FarField(length=w.wavelength, dx=a.dx, depth=0.7, levels=a.levels, dt=a.dt, wave=w,
                      walls=False, initial="wave", **filt)
        xg = 0.0
    else:
        ff = FarField(length=50.0, dx=a.dx, depth=0.7, levels=a.levels, dt=a.dt, wave=w,
                      generation=(0.0, 20.0), absorption=(30.0, 50.0), initial="wave", **filt)
        xg = 22.5
    print(f"case {a.case}: H = {w.height:.4f} m, L = {w.wavelength:.4f} m, H/L = "
          f"{w.height / w.wavelength:.4f}, {'periodic box' if a.box else 'flume'}, {filt}", flush=True)
    t0 = time.time()
    heights = []
    ts, es = [ff.t], [ff.surface(np.array([xg]))[0]]
    for n in range(1, a.periods + 1):
        try:
            t, e = record_gauges(ff, n * T, [xg])
        except FloatingPointError as ex:
            print(f"BLOW-UP in period {n}: {ex}; wall {time.time() - t0:.0f} s")
            return
        ts.extend(t[1:]); es.extend(e[1:])
        ts, es = ts[-int(3 * T / a.dt):], es[-int(3 * T / a.dt):]
        c, tr, _ = crest_trough(np.array(ts), np.array(es)[:, 0], T, last_periods=1)
        heights.append(c - tr)
        if n % 10 == 0 or n <= 5:
            print(f"period {n:4d}  H/H_theory - 1 = {(heights[-1] / w.height - 1) * 100:+.3f} %  "
                  f"wall {time.time() - t0:.0f} s", flush=True)
    H = np.array(heights)
    ref = H[19] if H.size >= 20 else H[0]
    print(f"case {a.case}: H = {w.height:.4f} m, dx {a.dx:.4g}, dt {a.dt}, levels {a.levels}, "
          f"{'periodic box' if a.box else 'flume'}, {filt}: {a.periods} periods, "
          f"no blow-up; H(last)/H(period 20) - 1 = {(H[-1] / ref - 1) * 100:+.3f} %, "
          f"max |H(n)/H(20) - 1| for n >= 20 = {np.max(np.abs(H[19:] / ref - 1)) * 100:.3f} %; "
          f"stats {ff.stats}; wall {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
