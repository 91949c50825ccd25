"""The far field's cold start: why the paper flume's mean level sloshes, and what removes it.

    python bench/farfield_cold_start.py            # waves II–IV, three starts each (~10 min on 2 cores)
    python bench/farfield_cold_start.py --waves III

The shipped scenes of waves II–IV (scenes/wave*_*.toml: a 50 m flume, generation [0, 20] m, absorption
[30, 50] m, dx 0.1 m, 10 levels), far field alone for 40 s, three ways:

* ``cold``: as shipped, from still water with the scene's 4 s ramp;
* ``hot``: ``farfield.initial = "wave"`` (the target wave in the whole flume at t = 0);
* ``long flume``: from still water in a flume 90 m long, the absorption zone at [70, 90] m, so that what the
  absorption zone reflects reaches x = 22.5 m only after the record ends.

Per start: crest and trough at x = 22.5 m over the last five periods (% of the reference theory: Stokes 2 for II,
the stream function for III and IV), the mean level there over the same window (mm), and the largest
period-mean level that passes x = 27.5 m (mm; the start-up's front).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from wavecouple.schemas.scene import load_scene
from wavecouple.services.broker.accuracy import crest_trough
from wavecouple.services.farfield.analysis import record_gauges
from wavecouple.services.farfield.build import farfield_from_scene
from wavecouple.services.waves import make_wave

SCENES = {"II": ("wave2_stokes2", "stokes2"), "III": ("wave3_stokes3", "stream"), "IV": ("wave4_stream", "stream")}
STARTS = {"cold": [], "hot": ["farfield.initial=wave"],
          "long flume": ["flume.length=90.0", "farfield.absorption=[70.0, 90.0]"]}
GAUGES = (22.5, 27.5)


def period_mean(t, eta, period):
    """The running mean of eta over one period (m) and its times (s)."""
    n = int(round(period / float(t[1] - t[0])))
    m = np.convolve(eta, np.ones(n) / n, mode="valid")
    return t[n // 2: n // 2 + m.size], m


def run(case: str, start: str, duration: float = 40.0) -> dict:
    from pathlib import Path

    name, ref_theory = SCENES[case]
    root = Path(__file__).resolve().parents[1]
    scene, _ = load_scene(root / "scenes" / f"{name}.toml",
                          ["coupling.mode=none", f"run.duration={duration}"] + STARTS[start])
    w = scene.wave
    ref = make_wave(theory=ref_theory, height=w.height, period=w.period, depth=scene.flume.depth)
    ff = farfield_from_scene(scene)
    t0 = time.perf_counter()
    t, eta = record_gauges(ff, duration, list(GAUGES))
    wall = time.perf_counter() - t0
    c, tr, _ = crest_trough(t, eta[:, 0], w.period, last_periods=5)
    win = t >= t[-1] - 5 * w.period - 1e-9
    _, m27 = period_mean(t, eta[:, 1], w.period)
    return dict(case=case, start=start, crest=100 * c / ref.crest, trough=100 * tr / ref.trough,
                mean_mm=1e3 * float(eta[win, 0].mean()), front_mm=1e3 * float(m27[np.argmax(np.abs(m27))]),
                wall_s=wall)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--waves", default="II,III,IV")
    ap.add_argument("--starts", default=",".join(STARTS))
    a = ap.parse_args(argv)
    print("| wave | start | crest % | trough % | mean level at 22.5 m, last 5 T (mm) | front's mean level at 27.5 m (mm) "
          "| wall (s) |")
    print("|---|---|---|---|---|---|---|")
    for case in a.waves.split(","):
        for start in a.starts.split(","):
            r = run(case, start)
            print(f"| {case} | {start} | {r['crest']:.1f} | {r['trough']:.1f} | {r['mean_mm']:+.2f} | "
                  f"{r['front_mm']:+.1f} | {r['wall_s']:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
