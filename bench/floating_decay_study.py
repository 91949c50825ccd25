"""Where the SPH's extra damping of a floating body comes from: free decay of the laboratory's section
(Sundsdal et al. 2025: beam 0.40 m, draft 0.20 m, depth of section 0.256 m, bilge radius 0.0512 m, KG 0.106 m,
roll radius of gyration 0.144 m; scenes/floating_section.toml) at halving dp, with DBC and mDBC and the body's
boundary treatment varied, against linear potential flow for the same section in the same tank depth
(services/waves/floating.py: the radiation damping ratio ζ_rad and the undamped natural period T_n).

Each run is ``wavecouple case decay`` (services/nearfield/cases.py): the body built ``offset`` above its rest
draft (heave) or rotated ``pitch_offset`` about its centre of mass (roll, sway held: the experiment's restrained
rig), the fluid at rest around it, released; a tank ``tank_length`` long, ``depth`` deep, with velocity-damping
zones ``damping_length`` long at both ends; one numba thread.  The record is fitted by waves.decay.fit_decay
(z_eq + A e^{-ζ ω_n t} cos(ω_d t + φ)).  Reported per run: ζ and ζ/ζ_rad, T_n and its error against linear
theory, the heave equilibrium's offset from Archimedes in dp, the wall time and the SPH work (particles ×
sub-steps).  Finished runs are kept in ``bench/floating_decay_study.json`` (keyed by their settings) and reused.

    python bench/floating_decay_study.py [--mode heave|roll|heel] [--dp 0.04 0.02 0.01] [--angles 0 0.02 ...]
        [--variant 'TAG:{"boundary": "mdbc", "visco_bound_factor": 0}' ...] [--no-base] [--write]

``--mode heel``: no decay, the static restoring moment of the section held at each heel angle (``--angles``,
rad; a variant may give its own "angles") against the hydrostatic one (wall-sided GZ).

A variant's JSON holds settings of the decay case (boundary, body_inset, visco_bound_factor, alpha, cfl, delta,
h_factor, coefsound, offset, pitch_offset, depth, tank_length, damping_length, duration, ...) and optionally
"dps": the dp values of that variant (default: --dp).  ``--write`` rewrites the
table of that mode in bench/RESULTS_floating.md (then ``wavecouple bench --merge-only`` for BENCHMARKS.md).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]

from wavecouple.services.bench import parse_variants  # noqa: E402
from wavecouple.services.validation.render import machine_description  # noqa: E402
from wavecouple.services.waves.decay import cycle_damping, fit_decay  # noqa: E402
from wavecouple.services.nearfield.cases import run_case  # noqa: E402
from wavecouple.services.waves.floating import Section, free_decay, natural_period_dof  # noqa: E402

CACHE = ROOT / "bench" / "floating_decay_study.json"
RESULTS = ROOT / "bench" / "RESULTS_floating.md"
# the laboratory's section (scenes/floating_section.toml)
SECTION = dict(shape="box", width=0.4, draft=0.2, height=0.256, bilge_radius=0.0512, kg=0.106,
               radius_of_gyration=0.144)
# tank: 0.6 m deep (kd 1.8 at the heave period: the decay costs (0.6/1.0)^1.5 = 0.46 of the flume's depth and
# linear theory is computed at the same depth), damping zones 1.0 m (half the radiated wavelength) at both ends
BASE = dict(depth=0.6, tank_length=3.6, damping_length=1.0, duration=4.0, output_dt=0.01, coefsound=10.0,
            threads=1)
MODES = dict(heave=dict(dof=["heave"]),                                      # offset: heave_offset(dp)
             roll=dict(offset=0.0, pitch_offset=0.1, dof=["heave", "pitch"]))  # 5.7 degrees, sway held


def heave_offset(dp: float) -> float:
    """The heave release: 0.02 m (0.1 draft) in whole dp, at least one: the fluid lattice then meets the built
    body's keel dp/2 below its outline, as at rest (measured: with mDBC a release of half a dp leaves a gap of a
    whole dp under the keel, and the body creeps down into it instead of oscillating)."""
    return dp * max(1, round(0.02 / dp))


def linear(mode: str, depth: float, cache: dict) -> dict:
    """Linear potential flow's undamped natural period and radiation damping ratio of the section (frequency
    domain, at ω_n), and its own free decay (Cummins' equation, floating.free_decay) released as the SPH's and
    fitted as the SPH's (fit_decay): T_n_decay, zeta_decay."""
    sec = Section(shape="box", width=SECTION["width"], draft=SECTION["draft"], bilge_radius=SECTION["bilge_radius"])
    dof = "heave" if mode == "heave" else "pitch"
    mass = dict(kg=SECTION["kg"], radius_of_gyration=SECTION["radius_of_gyration"])
    key = json.dumps(dict(linear=mode, depth=depth, **MODES[mode], **mass), sort_keys=True)
    if key not in cache or "zeta_cycles" not in cache[key]:
        tn, zeta = natural_period_dof(sec, dof, depth=depth, **mass)
        off = heave_offset(0.02) if mode == "heave" else MODES[mode]["pitch_offset"]
        t, x = free_decay(sec, dof, depth=depth, offset=off, duration=BASE["duration"], dt=BASE["output_dt"], **mass)
        fit = fit_decay(t, x)
        cache[key] = dict(T_n=tn, zeta_rad=zeta, T_n_decay=fit["T_n"], zeta_decay=fit["zeta"],
                          zeta_cycles=cycle_damping(t, x, fit["z_eq"], min_amplitude=0.1 * abs(off)))
        CACHE.write_text(json.dumps(cache, indent=1, sort_keys=True))
    return cache[key]


def cycles(mode: str, r: dict) -> str:
    """ζ of each whole cycle of the record (decay.cycle_damping), down to a tenth of the release."""
    if "y_series" not in r:  # a run cached before the records were kept: run it again for this column
        return "–"
    y0 = r["y_series"][0] - (r["z_eq"] if mode == "heave" else 0.0)
    z = cycle_damping(r["t_series"], r["y_series"], r["z_eq"] if mode == "heave" else 0.0,
                      min_amplitude=0.1 * abs(y0))
    return " / ".join(f"{v:.3f}" for v in z[:4])


def settings(mode: str, dp: float, spec: dict) -> dict:
    s = dict(SECTION, **BASE, **MODES[mode], dp=dp)
    if mode == "heave":
        s["offset"] = heave_offset(dp)
    s.update(spec)
    return s


def _case(s: dict) -> dict:
    """One ``wavecouple case decay`` run of settings ``s``: the body's record and the run's size and wall time."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        p = run_case("decay", s, tmp)
        wall = time.perf_counter() - t0
        with h5py.File(p) as f:
            b = f["case/bodies/0"]
            return dict(wall_s=wall, t=f["case/time"][:], pos=b["position"][:], force=b["force"][:],
                        z_rest=float(b.attrs["z_rest"]), mass=float(b.attrs["mass"]),
                        particles=int(f.attrs["particles"]), substeps=int(f.attrs.get("substeps", 0)))


def _keep(cache: dict, key: str, out: dict) -> dict:
    cache[key] = out
    CACHE.write_text(json.dumps(cache, indent=1, sort_keys=True))
    return out


def run_one(mode: str, dp: float, spec: dict, cache: dict, log=print) -> dict:
    s = settings(mode, dp, spec)
    key = json.dumps(dict(mode=mode, **s), sort_keys=True)
    if key in cache:
        return cache[key]
    r = _case(s)
    t, pos, z_rest = r["t"], r["pos"], r["z_rest"]
    y = pos[:, 1] if mode == "heave" else pos[:, 2]
    fit = fit_decay(t, y)
    k = max(1, int(round(0.02 / (t[1] - t[0]))))
    out = dict(fit, wall_s=r["wall_s"], particles=r["particles"], substeps=r["substeps"], t_series=t[::k].tolist(),
               y_series=y[::k].tolist(),
               eq_offset_dp=(fit["z_eq"] - z_rest) / dp if mode == "heave" else None,
               heave_mean_dp=(float(pos[t > 1.0, 1].mean()) - z_rest) / dp if mode == "roll" else None)
    log(f"  {mode} dp {dp} {spec}: zeta {fit['zeta']:.4f}, T_n {fit['T_n']:.4f} s, wall {r['wall_s']:.0f} s")
    return _keep(cache, key, out)


def table(mode: str, rows: list[tuple[str, float, dict, dict]], lin: dict) -> list[str]:
    L = [f"| variant | boundary | body_inset (dp) | visco_bound_factor | alpha | cfl | dp (m) | draft/dp | ζ | ζ / linear | "
         f"ζ by cycle | T_n (s) | T_n error | {'equilibrium − Archimedes (dp)' if mode == 'heave' else 'mean heave (dp)'} | "
         "particles | wall (s) | SPH work (10⁶ particle-steps) |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for tag, dp, spec, r in rows:
        s = settings(mode, dp, spec)
        b = s.get("boundary", "dbc")
        inset = s.get("body_inset")
        inset = (1.0 if b == "dbc" else 0.5) if inset is None else inset
        off = r["eq_offset_dp"] if mode == "heave" else r["heave_mean_dp"]
        L.append(f"| {tag} | {b} | {inset:g} | {s.get('visco_bound_factor', 1.0):g} | {s.get('alpha', 0.01):g} | {s.get('cfl', 0.2):g} | {dp:g} | "
                 f"{SECTION['draft'] / dp:.0f} | {r['zeta']:.3f} | {r['zeta'] / lin['zeta_decay']:.2f} | {cycles(mode, r)} | "
                 f"{r['T_n']:.3f} | {100 * (r['T_n'] / lin['T_n_decay'] - 1):+.1f} % | {off:+.2f} | {r['particles']} | "
                 f"{r['wall_s']:.0f} | {r['particles'] * r['substeps'] / 1e6:.0f} |")
    return L


# the static heel: the body held at pitch_offset by a huge inertia (its angle moves < 1e-6 rad in the record),
# heave free; the restoring moment averaged once the fluid has settled
HEEL = dict(offset=0.0, dof=["heave", "pitch"], radius_of_gyration=1000.0, duration=3.0)
HEEL_SETTLED_S = 1.5


def _metacentre() -> tuple[float, float]:
    """(BM, GM), m, of the section at rest: BM = W³ / (12 S), GM = BM + z_B − z_G (waves.floating.Section)."""
    sec = Section(shape="box", width=SECTION["width"], draft=SECTION["draft"], bilge_radius=SECTION["bilge_radius"])
    bm = sec.waterplane ** 3 / (12.0 * sec.area)
    return bm, bm + sec.buoyancy_centre - (SECTION["kg"] - SECTION["draft"])


def hydrostatic_moment(theta: float, mass: float, g: float = 9.81) -> float:
    """The section's restoring moment about its centre of mass, N m/m, at heel θ: −m g GZ with the wall-sided
    GZ = sin θ (GM + BM tan²θ / 2) (valid while neither the deck edge nor the bilge reaches the waterline:
    θ < 0.28 rad here)."""
    bm, gm = _metacentre()
    return -mass * g * math.sin(theta) * (gm + 0.5 * bm * math.tan(theta) ** 2)


def heel_one(theta: float, dp: float, spec: dict, cache: dict, log=print) -> dict:
    s = {**SECTION, **BASE, **HEEL, "dp": dp, "pitch_offset": theta}
    s.update(spec)
    key = json.dumps(dict(mode="heel", **s), sort_keys=True)
    if key in cache:
        return cache[key]
    r = _case(s)
    w = r["t"] > HEEL_SETTLED_S
    moment = r["force"][:, 2]
    out = dict(M=float(moment[w].mean()), M_sd=float(moment[w].std()), mass=r["mass"], wall_s=r["wall_s"],
               particles=r["particles"], pitch_moved=float(np.max(np.abs(r["pos"][:, 2] - theta))))
    log(f"  heel {theta} rad, dp {dp}: M {out['M']:.3f} N m/m, wall {r['wall_s']:.0f} s")
    return _keep(cache, key, out)


def heel_table(rows) -> list[str]:
    bm, gm = _metacentre()
    L = [f"Hydrostatics of the section: GM {gm:.4f} m, BM {bm:.4f} m; \"GM from the SPH\": the GM that the wall-sided "
         "formula needs to give the SPH's moment.", "",
         "| variant | dp (m) | draft/dp | heel θ (rad) | moment, SPH (N m/m) | its fluctuation (sd) | hydrostatic (N m/m) | "
         "SPH / hydrostatic | GM from the SPH (m) | wall (s) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for tag, dp, theta, r in rows:
        mh = hydrostatic_moment(theta, r["mass"])
        if theta:
            ratio = f"{r['M'] / mh:.3f}"
            gm_sph = f"{-r['M'] / (r['mass'] * 9.81 * math.sin(theta)) - 0.5 * bm * math.tan(theta) ** 2:.4f}"
        else:
            ratio = gm_sph = "–"
        L.append(f"| {tag} | {dp:g} | {SECTION['draft'] / dp:.0f} | {theta:g} | {r['M']:+.3f} | {r['M_sd']:.3f} | "
                 f"{mh:+.3f} | {ratio} | {gm_sph} | {r['wall_s']:.0f} |")
    return L


def write_section(mode: str, lines: list[str], command: str) -> None:
    """Replace this mode's block (between its markers) in bench/RESULTS_floating.md."""
    from wavecouple.services.bench import replace_section
    replace_section(RESULTS, f"decay-{mode}", "\n".join([f"Command: `{command}`", ""] + lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mode", choices=sorted(MODES) + ["heel"], default="heave")
    ap.add_argument("--angles", type=float, nargs="+", default=[0.0, 0.02, 0.05, 0.1, 0.2],
                    help="heel: the angles held, rad")
    ap.add_argument("--dp", type=float, nargs="+", default=[0.04, 0.02, 0.01])
    ap.add_argument("--variant", action="append", default=[], help="TAG:JSON of decay-case settings")
    ap.add_argument("--no-base", action="store_true", help="leave out the base (DBC defaults) run")
    ap.add_argument("--write", action="store_true", help="rewrite this mode's table in bench/RESULTS_floating.md")
    a = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    cache = json.loads(CACHE.read_text()) if CACHE.exists() else {}
    if a.mode == "heel":
        rows = []
        for tag, spec in parse_variants(a.variant, base=not a.no_base):
            spec = dict(spec)
            dps, angles = spec.pop("dps", a.dp), spec.pop("angles", a.angles)
            rows += [(tag, float(dp), float(th), heel_one(float(th), float(dp), spec, cache)) for dp in dps for th in angles]
        lines = heel_table(rows)
        print("\n".join(lines))
        if a.write:
            _write(a.mode, lines, argv)
        return 0
    lin = linear(a.mode, BASE["depth"], cache)
    print(f"linear potential flow, depth {BASE['depth']} m: T_n {lin['T_n']:.4f} s, zeta_rad {lin['zeta_rad']:.4f}; "
          f"its decay fitted: T_n {lin['T_n_decay']:.4f} s, zeta {lin['zeta_decay']:.4f}")
    rows = []
    for tag, spec in parse_variants(a.variant, base=not a.no_base):
        spec = dict(spec)
        for dp in spec.pop("dps", a.dp):
            rows.append((tag, float(dp), spec, run_one(a.mode, float(dp), spec, cache)))
    lines = [f"Linear potential flow for the same section and depth ({BASE['depth']} m; "
             f"{'heave' if a.mode == 'heave' else 'roll about the centre of mass, sway held'}): T_n {lin['T_n']:.3f} s, "
             f"ζ_rad {lin['zeta_rad']:.3f} at ω_n; its own free decay (Cummins' equation from the same coefficients, "
             f"released as the SPH's, fitted as the SPH's) T_n {lin['T_n_decay']:.3f} s, ζ {lin['zeta_decay']:.3f} "
             f"(by cycle: {' / '.join(f'{v:.3f}' for v in lin['zeta_cycles'][:4])}): the "
             "columns \"ζ / linear\" and \"T_n error\" are against this decay. \"ζ by cycle\": each whole cycle's "
             "logarithmic decrement (decay.cycle_damping), the first four, down to a tenth of the release: the same "
             "every cycle for a linear damping, growing as the motion decays for a loss of the same size each "
             "cycle (friction); – where the run's record was not kept.", ""] + table(a.mode, rows, lin)
    print("\n".join(lines))
    if a.write:
        _write(a.mode, lines, argv)
    return 0


def _write(mode: str, lines: list[str], argv) -> None:
    cmd = "python bench/floating_decay_study.py " + " ".join(
        f"'{x}'" if (" " in x or "{" in x) else x for x in (argv if argv is not None else sys.argv[1:]))
    machine = "; ".join(" ".join(x.split()) for x in machine_description().splitlines())
    write_section(mode, lines + ["", f"Machine: {machine} (shared: wall times are a loaded machine's)."], cmd)


if __name__ == "__main__":
    raise SystemExit(main())
