"""The wave that reaches the WEC, with the body taken out (the WEC case): coupled against stand-alone.

The campaign's WEC comparison (VALIDATION.md) sets the coupled heave beside the stand-alone SPH piston
flume's.  Their incident waves were measured differently (the coupled run's by separation on far-field
gauges upstream of the zone, the stand-alone's by separation 1.5-2.4 m upstream of the body), so the heave
per unit incident wave is only as good as those two measurements.  This bench measures, at the same dp and
over the same windows, the wave at the body's position with no body in the water -- the calibration a
wave flume makes before the model goes in:

* coupled: the WEC scene with ``zones.0.bodies=[]`` (two-way, as the campaign), η_SPH at the x_req nearest
  the body's x;
* stand-alone: the same piston flume (wavecouple.services.validation.wec_flume.wec_piston_flume) without the body, η at the
  body's x (and the separation at the stand-alone's own gauges, to compare with its body run).

Amplitudes are half the mean crest-to-trough over the steady window (validation.analysis.heave_amplitude).  With
``--campaign DIR`` (a ``wavecouple validate`` folder holding a WEC run) it also gives each model's heave per
unit incident wave at the body.

    python bench/validation_wec_incident.py [--preset fine] [--campaign DIR] [--out runs/wec_incident]

~200 s (coupled) + ~600 s (stand-alone) on one core at the fine preset's dp 0.03 m.
Result: bench/RESULTS_validation.md, section "WEC incident wave".
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np



def main(argv=None) -> int:
    from wavecouple.services.broker.reading import open_results
    from wavecouple.services.validation.analysis import heave_amplitude, steady_window_for
    from wavecouple.services.validation.campaign import run_case_scene
    from wavecouple.services.validation.presets import preset_scene
    from wavecouple.services.validation.render import json_clean
    from wavecouple.services.validation.wec_flume import WEC_FLUME_BODY_X, flume_record_end, wec_piston_flume

    p = argparse.ArgumentParser()
    p.add_argument("--preset", default="fine")
    p.add_argument("--campaign", default=None, help="a `wavecouple validate` folder with a WEC run (its heaves)")
    p.add_argument("--out", default="runs/wec_incident")
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    log = lambda m: print(time.strftime("%H:%M:%S"), m, flush=True)  # noqa: E731

    _, data = preset_scene("WEC", a.preset)
    data.pop("_source")
    zone = data["zones"][0]
    xb_c = float(zone["bodies"][0]["x"])
    T = float(data["wave"]["period"])
    H = float(data["wave"]["height"])

    # coupled, the zone without its body
    scene_e, data_e = preset_scene("WEC", a.preset, ["zones.0.bodies=[]"])
    data_e.pop("_source")
    rc, wall_c, why = run_case_scene(scene_e, out / "coupled_empty", log, reuse=True)
    if rc != 0:
        raise SystemExit(f"the coupled run without the body failed: {why}")
    res = open_results(out / "coupled_empty" / "results.h5")
    zd = res.zones[zone["name"]]
    xq = np.asarray(zd.x, float)
    j = int(np.argmin(np.abs(xq - xb_c)))
    tz = np.asarray(zd.time, float)
    eta = np.asarray(zd.eta_sph, float)[:, j]
    win_c = steady_window_for(data, tz, xb_c, T)
    a_c, _, n_c = heave_amplitude(tz, eta, T, win_c)
    log(f"coupled, no body: amplitude {a_c:.5f} m at x = {xq[j]:.2f} m over {n_c} waves")

    # stand-alone piston flume, no body
    cache = out / "standalone_empty.json"
    key = json.dumps(dict(zone=zone, wave=data["wave"], depth=data["flume"]["depth"], dt=data["farfield"]["dt"],
                          x_body=WEC_FLUME_BODY_X,
                          t_end=flume_record_end(WEC_FLUME_BODY_X, T, float(data["flume"]["depth"]))), sort_keys=True)
    from validation_results import cached
    pr = cached(cache, key, lambda: wec_piston_flume(data, mass=None, log=log, extra_gauges=[WEC_FLUME_BODY_X]))
    tp = np.asarray(pr["t"], float)
    a_s, _, n_s = heave_amplitude(tp, np.asarray(pr["eta_extra"], float)[:, 0], T, pr["window"])
    log(f"stand-alone, no body: amplitude {a_s:.5f} m at x = {pr['x_body']} m over {n_s} waves, "
        f"separation upstream {pr.get('incident_amp', float('nan')):.5f} m")

    heave = {}
    if a.campaign:
        w = json.loads((Path(a.campaign) / "validation.json").read_text())
        w = (w.get("results") or w)["WEC"]
        heave = dict(coupled=w["coupled"]["heave_amp"], standalone=w["standalone"]["piston"]["heave_amp"],
                     inc_c=w["coupled"].get("incident_amp"), inc_s=w["standalone"]["piston"].get("incident_amp"),
                     # a campaign whose stand-alone stroke was calibrated (validation.wec_flume.run_wec_standalone): its body
                     # saw this flume's wave times the stroke factor (linear in the stroke)
                     stroke_scale=(w["standalone"].get("calibration") or {}).get("stroke_scale", 1.0))
    st = dict(preset=a.preset, coupled_amp=a_c, coupled_x=float(xq[j]), coupled_window=list(win_c), coupled_waves=n_c,
              coupled_wall_s=wall_c, standalone_amp=a_s, standalone_window=pr["window"], standalone_waves=n_s,
              standalone_sep_amp=pr.get("incident_amp"), standalone_wall_s=pr["wall_s"], target=H / 2, heave=heave)
    (out / "wec_incident.json").write_text(json.dumps(json_clean(st), indent=1))

    f = lambda v, spec=".5f": "–" if v is None else format(v, spec)  # noqa: E731
    lines = [f"Command: `python bench/validation_wec_incident.py --preset {a.preset}"
             + (f" --campaign {a.campaign}" if a.campaign else "") + "`; "
             f"dp {zone['dp']} m, wave H {H} m, T {T} s (target amplitude {H / 2:.4f} m).", "",
             "| wave at the body's position, no body | coupled (2-way, SPH η) | stand-alone SPH flume |",
             "|---|---|---|",
             f"| amplitude (m) | {f(a_c)} (waves: {n_c}, {win_c[0]:.1f}–{win_c[1]:.1f} s) | {f(a_s)} (waves: {n_s}, "
             f"{pr['window'][0]:.1f}–{pr['window'][1]:.1f} s) |",
             f"| / target H/2 | {a_c / (H / 2):.3f} | {a_s / (H / 2):.3f} |",
             f"| the campaign's incident estimate (with the body, separation) | {f(heave.get('inc_c'))} | "
             f"{f(heave.get('inc_s'))} (this flume without the body: {f(pr.get('incident_amp'))}) |",
             f"| wall (s) | {wall_c:.0f} | {pr['wall_s']:.0f} |"]
    if heave:
        k = heave["stroke_scale"]
        rc_, rs_ = heave["coupled"] / a_c, heave["standalone"] / (a_s * k)
        lines += [f"| heave amplitude with the body (campaign, m) | {f(heave['coupled'])} | {f(heave['standalone'])}"
                  + (f" (stroke × {k:.3f}: the wave at the body {a_s * k:.5f} m)" if k != 1.0 else "") + " |",
                  f"| heave / amplitude at the body without it | {rc_:.3f} | {rs_:.3f} |", "",
                  f"Per unit wave at the body, the coupled heave is {100 * (rc_ / rs_ - 1):+.1f} % of the "
                  f"stand-alone's (the campaign's heave difference: "
                  f"{100 * (heave['coupled'] / heave['standalone'] - 1):+.1f} %)."]
    from validation_results import publish
    return publish("WEC incident wave", lines)


if __name__ == "__main__":
    raise SystemExit(main())
