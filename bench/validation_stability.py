"""Stability of a long coupled run: wave III, two-way, 50 periods.

Runs scenes/wave3_stokes3_quick.toml (+ the validation gauges) for ``--periods``
periods at ``--dp`` and checks, from results.h5 (wavecouple.services.validation.analysis.
stability_analysis): the run completes; η_SPH and the far-field gauges stay
finite and |η_SPH| < 2H (no blow-up); no particle is lost (``lost_particles``
of the zone) and the particle count is constant; the zone's fluid volume between
its layer stacks (the SPH's own Σ m/ρ, ``/zones/<z>/fluid_volume``), averaged over
each period, stays within 1 % of its first period's (the zone at rest). The
surface-based estimate ∫(d + η_SPH) dx plus the strips opened by the layers is
reported beside it as a cross-check.

    python bench/validation_stability.py [--dp 0.05] [--periods 50] [--out runs/validation_stability]

Result: bench/RESULTS_validation.md, section "stability" (+ the run folder).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path



def main(argv=None) -> int:
    from wavecouple.services.broker.reading import open_results
    from wavecouple.services.validation.analysis import analyse_wave_case, stability_analysis
    from wavecouple.services.validation.campaign import run_case_scene, run_farfield_inprocess
    from wavecouple.services.validation.presets import QUICK_OVERRIDES, preset_scene
    from wavecouple.services.validation.render import fmt, json_clean, strip_series

    p = argparse.ArgumentParser()
    p.add_argument("--dp", type=float, default=0.05)
    p.add_argument("--periods", type=float, default=50.0)
    p.add_argument("--out", default="runs/validation_stability")
    p.add_argument("--quick", action="store_true", help="10 periods")
    p.add_argument("--analyse-only", action="store_true", help="analyse the run already in --out (finished or not)")
    a = p.parse_args(argv)
    periods = 10.0 if a.quick else a.periods
    extra = [f"zones.0.dp={a.dp}", f"run.duration={periods * 2.0:g}"]
    scene, data = preset_scene("III", "quick", extra)
    data.pop("_source")
    out = Path(a.out)
    log = lambda m: print(time.strftime("%H:%M:%S"), m, flush=True)  # noqa: E731
    if a.analyse_only and (out / "coupled" / "results.h5").exists():
        r0 = open_results(out / "coupled" / "results.h5")
        rc, wall, why = (0 if r0.status.startswith("complete") else 1), float(r0.wall_time_s or 0.0), r0.status[:200]
    else:
        rc, wall, why = run_case_scene(scene, out / "coupled", log, reuse=True)
    res = open_results(out / "coupled" / "results.h5")
    st = stability_analysis(res, data)
    # the same long run as a wave-III accuracy and reflection measurement (steady window:
    # the last 5 periods), against a far-field-alone run of the same scene
    from wavecouple.schemas.scene import validate_scene
    ref_scene, _ = validate_scene({**json.loads(json.dumps(data)), "coupling": {**data["coupling"], "mode": "none"}})
    rc_r, wall_r, _ = run_case_scene(ref_scene, out / "reference", log, reuse=True)
    if rc_r != 0:
        rc_r, wall_r, _ = run_farfield_inprocess(ref_scene, out / "reference", log, reuse=True)
    try:
        acc = analyse_wave_case("III", data, res, open_results(out / "reference" / "results.h5"))
        st["accuracy"] = strip_series(acc)
    except Exception as e:  # noqa: BLE001
        st["accuracy_error"] = f"{type(e).__name__}: {e}"
    st.update(rc=rc, wall_s=wall, error=str(why).splitlines()[0] if why else "", dp=a.dp,
              overrides=[o for o in QUICK_OVERRIDES["III"] if o.split("=")[0] not in ("zones.0.dp", "run.duration")] + extra)
    (out / "stability.json").write_text(json.dumps(json_clean(st), indent=1))
    from validation_results import write_section
    lines = [f"Command: `python bench/validation_stability.py --dp {a.dp:g} --periods {periods:g}` "
             f"(wave III, two-way, scenes/wave3_stokes3_quick.toml with {' '.join(st['overrides'])}).", "",
             "| check | result | criterion |", "|---|---|---|",
             f"| status | {str(st.get('status')).splitlines()[0]} | complete |",
             f"| simulated | {st.get('t_end', 0):.1f} s = {st.get('periods') or 0:.1f} periods | 50 periods |",
             f"| η_SPH finite, far field finite | {st.get('finite')}, {st.get('farfield_finite')} | True |",
             f"| max abs(η_SPH) / H outside the relaxation lengths | {st.get('max_abs_eta_over_H', float('nan')):.2f} | < 2 |",
             f"| max abs(far-field gauge η) / H | {st.get('farfield_max_abs_eta_over_H') or float('nan'):.2f} | |",
             f"| lost particles at the end | {st.get('lost_particles_end')} | 0 |",
             f"| particle count constant | {st.get('particles_constant')} | True |",
             f"| zone fluid volume ({'Σ m/ρ between the layer stacks' if st.get('volume_measure') == 'particles' else 'from the SPH surface'}), "
             f"period-averaged, max abs(V − V0)/V0 | {100 * st.get('volume_rel_max', float('nan')):.3f} % "
             f"(end {100 * st.get('volume_rel_end', float('nan')):+.3f} %) | < 1 % |",
             f"| cross-check: volume from the SPH surface, ∫(d + η_SPH) dx + layer strips | "
             f"{100 * st.get('surface_volume_rel_max', float('nan')):.3f} % (end {100 * st.get('surface_volume_rel_end', float('nan')):+.3f} %) | |",
             f"| wall time | {wall:.0f} s ({wall / max(st.get('t_end') or 1, 1e-9):.1f} s per simulated s) | |",
             f"| **verdict** | **{'stable' if st.get('ok') else 'NOT shown stable'}** | |"]
    acc = st.get("accuracy") or {}
    rows = acc.get("rows") or {}
    if rows:
        lines += ["", "The same run as a wave-III measurement over its last 5 periods (stream-function reference; "
                  "far field alone run for the same 100 s):", "",
                  "| series | crest acc % | crest acc_h | trough acc % | trough acc_h |", "|---|---|---|---|---|"]
        for k, r in rows.items():
            lines.append(f"| {r.get('series', k)} | {fmt(r.get('crest_acc'))} | {fmt(r.get('crest_acc_h'), '.3f')} | "
                         f"{fmt(r.get('trough_acc'))} | {fmt(r.get('trough_acc_h'), '.3f')} |")
        u, dn = acc.get("upstream") or {}, acc.get("downstream") or {}
        lines += ["", f"Reflection (3-gauge separation): upstream Kr coupled {fmt(u.get('Kr'), '.3f')}, far field alone "
                  f"{fmt(u.get('Kr_ref'), '.3f')}, the zone's own Kr_zone {fmt(u.get('Kr_zone'), '.3f')}; downstream Kr "
                  f"coupled {fmt(dn.get('Kr'), '.3f')}, alone {fmt(dn.get('Kr_ref'), '.3f')}; transmission Kt "
                  f"{fmt(acc.get('Kt'), '.3f')}."]
    if st.get("why"):
        lines.append(f"\nNote: {st.get('why')}")
    write_section("stability", "\n".join(lines))
    print(json.dumps(json_clean({k: v for k, v in st.items() if k != 'volume_rel_series_every_period'})))
    return 0 if st.get("ok") else 1


if __name__ == "__main__":
    sys.exit(main())
