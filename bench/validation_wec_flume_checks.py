"""Is the stand-alone WEC flume a steady reference? (issue 6, WEC case)

The campaign's stand-alone SPH piston flume (services.broker.validate.piston_flume) holds the body 6 m from
the piston, with the damping zone 1.5 m behind it, and one heave cycle in its window. The flume is rerun
here, at the campaign's dp and calibrated stroke, with each of these moved:

* ``gap3``: the damping zone 3 m behind the body instead of 1.5 m (its reflection at the body changes);
* ``far9``: the body 9 m from the piston, so that the window holds more cycles. The stroke is calibrated
  again in the empty flume at 9 m, since the SPH wave decays along the flume.

    python bench/validation_wec_flume_checks.py --campaign DIR [--checks gap3,far9] [--out runs/wec_flume]

DIR is a ``wavecouple validate`` folder with a WEC run. This takes ~5 min (gap3) and ~16 min (far9) on one
core at dp 0.03 m. Result: bench/RESULTS_validation.md, section "WEC flume checks".
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))


def main(argv=None) -> int:
    from services.broker import validate as V
    from validation_results import cached as _cached

    p = argparse.ArgumentParser()
    p.add_argument("--campaign", required=True)
    p.add_argument("--checks", default="gap3,far9")
    p.add_argument("--out", default="runs/wec_flume")
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    log = lambda m: print(time.strftime("%H:%M:%S"), m, flush=True)  # noqa: E731
    camp = json.loads((Path(a.campaign) / "validation.json").read_text())
    w, preset = (camp.get("results") or camp)["WEC"], camp.get("preset", "fine")
    _, data = V.preset_scene("WEC", preset)
    data.pop("_source")
    sa = w["standalone"]
    mass, scale0 = float(sa["mass_per_width"]), float((sa.get("calibration") or {}).get("stroke_scale", 1.0))
    H, T = float(data["wave"]["height"]), float(data["wave"]["period"])
    key = lambda **k: json.dumps(dict(zone=data["zones"][0], wave=data["wave"], mass=mass, **k), sort_keys=True)  # noqa: E731
    rows = [("campaign: body at 6 m, damping 1.5 m behind", sa["piston"], scale0)]
    checks = [c.strip() for c in a.checks.split(",") if c.strip()]
    if "gap3" in checks:
        r = _cached(out / "gap3.json", key(check="gap3", scale=scale0),
                    lambda: V.piston_flume(data, mass=mass, log=log, stroke_scale=scale0, damping_gap=3.0))
        rows.append(("damping 3 m behind the body", r, scale0))
    if "far9" in checks:
        cal = _cached(out / "far9_empty.json", key(check="far9_empty"),
                      lambda: V.piston_flume(data, mass=None, log=log, body_x=9.0, extra_gauges=[9.0]))
        a9, _, _ = V.heave_amplitude(cal["t"], np.asarray(cal["eta_extra"], float)[:, 0], T, cal["window"])
        s9 = (0.5 * H) / a9
        log(f"far9 calibration: {a9:.5f} m at 9 m with the Biesel stroke ({a9 / (0.5 * H):.3f} of H/2): x {s9:.3f}")
        r = _cached(out / "far9.json", key(check="far9", scale=s9),
                    lambda: V.piston_flume(data, mass=mass, log=log, stroke_scale=s9, body_x=9.0))
        rows.append((f"body at 9 m (empty-flume wave there {a9 / (0.5 * H):.3f} of H/2)", r, s9))
    ref = sa["piston"]["heave_amp"]
    lines = [f"Command: `python bench/validation_wec_flume_checks.py --campaign {a.campaign} --checks {a.checks}`; "
             f"dp {data['zones'][0]['dp']} m, mass {mass:.2f} kg/m, coupled heave {w['coupled']['heave_amp']:.5f} m.", "",
             "| stand-alone flume | stroke × | window (s) | heave cycles | heave amplitude (m) | vs the campaign's flume | coupled vs it | wall (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r, k in rows:
        hv = r["heave_amp"]
        lines.append(f"| {name} | {k:.3f} | {r['window'][0]:.1f}–{r['window'][1]:.1f} | {r.get('n_cycles')} | {hv:.5f} | "
                     f"{100 * (hv / ref - 1):+.1f} % | {100 * (w['coupled']['heave_amp'] / hv - 1):+.1f} % | {r['wall_s']:.0f} |")
    from validation_results import write_section
    print(write_section("WEC flume checks", "\n".join(lines)))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
