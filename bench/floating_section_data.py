"""Derive the compact records of services/validation/data/sundsdal2025_*.csv from the laboratory's raw files.

Source: Sundsdal, Greco, Hanssen & Lugni (2025), NTNU 2D Lewis-form section in beam-sea regular waves,
GitHub KRSundsdal1/2D-ship-cross-section-in-regular-waves @ 2465ceee234b7ad6973cb7d00d918546c57d8111, CC0 1.0,
files data/<X>PPH/<X><PP><H>[_<rep>].csv (200 Hz).  For each run named in :data:`RUNS` this keeps

* the time from the wavemaker's start (the first sample where the flap stroke leaves its rest value by more
  than 0.1 mm), from 1 s before it to ``KEEP_S`` after it (past the reflection-free window at 7 m);
* every 10th sample (20 Hz: the camera that gave sway, heave and roll ran at 20 frames per second; the
  wave probes' periods are 0.73 s and longer, 15 samples a period and more);
* the columns WM_Position, WP_4 (5.50 m), WP_6 (8.50 m) of every run, and Sway, Heave, Roll of the runs with the
  model (the model's centre was 7.00 m from the wavemaker, midway between WP_4 and WP_6), to 1 µm and 10 µrad.

    python bench/floating_section_data.py RAW_DATA_DIR   # the repository's data/ folder

writes services/validation/data/sundsdal2025_runs.csv (all runs, long format: run, t, columns).
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "services" / "validation" / "data" / "sundsdal2025_runs.csv"
# run -> (scenario folder); 6: sway restrained (heave + roll), 3: free in sway (soft springs), heave and roll,
# 1: the calibration waves without the model; period index 04 1.210 s, 06 1.158 s, 08 1.072 s; height index 1
RUNS = ["6041_1", "6041_2", "6061_1", "6081_1", "6081_2", "3061_1", "3061_2",
        "1041", "1041_1", "1061", "1061_1", "1081_1"]
KEEP_S = 26.0  # s: past the end of the reflection-free window at 7 m (20-23 s after the start)
EVERY = 10
COLUMNS = ["WM_Position", "WP_4", "WP_6", "Sway", "Heave", "Roll"]


def read_run(path: Path) -> dict[str, np.ndarray]:
    with open(path) as fh:
        hdr = next(csv.reader(fh))
    a = np.genfromtxt(path, delimiter=",", skip_header=1)
    if hdr[0] == "":  # the calibration files carry an unnamed row index first
        hdr, a = hdr[1:], a[:, 1:]
    return {h.split(" [")[0]: a[:, i] for i, h in enumerate(hdr)}


def derive(raw: Path) -> list[list[str]]:
    rows = []
    for run in RUNS:
        d = read_run(raw / f"{run[0]}PPH" / f"{run}.csv")
        t, wm = d["Time"], d["WM_Position"]
        i0 = int(np.argmax(np.abs(wm - np.mean(wm[:400])) > 1e-4))
        t0 = t[i0]
        keep = np.flatnonzero((t >= t0 - 1.0) & (t <= t0 + KEEP_S))[::EVERY]
        cols = [c for c in COLUMNS if c in d]
        for j in keep:
            rows.append([run, f"{t[j] - t0:.3f}"] + [(f"{d[c][j]:.5f}" if c == "Roll" else f"{d[c][j]:.6f}")
                                                      if c in d else "" for c in COLUMNS])
        print(f"{run}: wavemaker starts at {t0:.3f} s, {keep.size} samples, columns {cols}")
    return rows


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(__doc__)
        return 2
    rows = derive(Path(argv[0]))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    with open(OUT, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run", "t_s"] + [f"{c}_{'rad' if c == 'Roll' else 'm'}" for c in COLUMNS])
        w.writerows(rows)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
