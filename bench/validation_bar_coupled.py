"""The submerged bar two-way coupled: an SPH zone on the bar's lee slope against the laboratory and the far field alone.

    python bench/validation_bar_coupled.py --out runs/bar_coupled      # ~10 min on 2 cores
    python bench/validation_bar_coupled.py --out runs/bar_coupled --set zones.0.dp=0.0125

Runs ``scenes/bar_coupled_quick.toml`` (the zone at 14–18 m, the SPH bed following the 1:10 slope) and the
same scene far field alone, then prints the first three harmonic amplitudes (mm, the last five periods) at the
laboratory's gauges: inside the zone the SPH surface (14.5, 15.7, 17.3 m), behind it the coupled run's far
field (19, 21 m), each beside the far field alone and the measured mean (wavecouple.services.validation.submerged_bar).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    from wavecouple.schemas.scene import load_scene
    from wavecouple.services.broker.reading import open_results
    from wavecouple.services.validation.campaign import run_farfield_inprocess
    from wavecouple.services.validation.submerged_bar import GAUGES, measured_harmonics, model_harmonics

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    out = Path(a.out)
    scene_file = ROOT / "scenes" / "bar_coupled_quick.toml"
    cmd = [sys.executable, "-m", "wavecouple.services.cli", "run", str(scene_file), "--out", str(out / "coupled"), "--quiet"]
    for s in a.set:
        cmd += ["--set", s]
    r = subprocess.run(cmd, cwd=ROOT)
    if r.returncode != 0:
        print(f"coupled run failed (exit {r.returncode})", file=sys.stderr)
        return 1
    alone, _ = load_scene(scene_file, list(a.set) + ["coupling.mode=none"])
    rc, wall_alone, why = run_farfield_inprocess(alone, out / "alone", print)
    if rc != 0:
        print(f"far field alone failed: {why}", file=sys.stderr)
        return 1
    ref = open_results(out / "alone" / "results.h5")
    ff_alone = model_harmonics(ref.gauge_time, ref.gauge_eta, ref.gauge_x)
    cp = open_results(out / "coupled" / "results.h5")
    ff_coupled = model_harmonics(cp.gauge_time, cp.gauge_eta, cp.gauge_x)
    with h5py.File(out / "coupled" / "results.h5", "r") as f:
        zone = next(iter(f["zones"]))
        z = f["zones"][zone]
        zt, zx, es = z["time"][()], z["x"][()], z["eta_sph"][()]
        wall = float(f.attrs["wall_time_s"])
    x0, x1 = float(zx[0]), float(zx[-1])
    inside = [x for x in GAUGES if x0 < x < x1]
    sph = model_harmonics(zt, np.column_stack([es[:, int(np.argmin(np.abs(zx - x)))] for x in inside]), inside)
    meas = measured_harmonics()
    print(f"coupled run {wall:.0f} s wall, far field alone {wall_alone:.0f} s; zone {zone} {x0:g}–{x1:g} m")
    print("| x (m) | series | A1 | A2 | A3 | far field alone A1 / A2 / A3 | measured A1 / A2 / A3 |")
    print("|---|---|---|---|---|---|---|")
    for x in GAUGES:
        if x in sph:
            series, h = "SPH surface", sph[x]
        elif x >= x1 and x in ff_coupled:
            series, h = "coupled far field", ff_coupled[x]
        else:
            continue
        m = np.mean(list(meas[x].values()), axis=0) if x in meas else None
        al = ff_alone[x]
        print(f"| {x:g} | {series} | " + " | ".join(f"{1e3 * v:.2f}" for v in h) + " | "
              + " / ".join(f"{1e3 * v:.2f}" for v in al) + " | "
              + (" / ".join(f"{1e3 * v:.2f}" for v in m) if m is not None else "–") + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
