"""Where the FLOAT case's roll deficit comes from: the coupled run against the same section in a stand-alone SPH
flume, the wave loads on the section held fixed, and the damping a linear model needs to give the SPH's roll.

Per period, at a preset's dp (scenes/floating_section*.toml, through services/validation/floating_section.py):

* **coupled**: the FLOAT case itself (heave and roll per unit incident amplitude, as `wavecouple validate`);
* **stand-alone SPH**: the same section, dp and SPH options in an SPH-only flume (services/validation/wec_flume.py:
  a piston 6 m upstream, its stroke calibrated in the empty flume to the incident amplitude at the body, a damping
  zone two wavelengths long 1.5 m behind it, the record ended before the paddle's re-reflection comes back): no far
  field, no relaxation zones;
* **fixed body**: the coupled case with the section held (``dof = []``): the first harmonics of the fluid's
  horizontal and vertical force and of its moment about the centre of mass, per unit incident amplitude, against
  linear potential flow's excitation (services/waves/floating.py, the same section and depth);
* **equivalent roll damping**: the extra linear roll damping (in units of linear theory's radiation damping b55)
  that makes linear theory's roll, with its excitation scaled to the SPH's (the fixed body's moment ratio), equal
  the coupled roll; beside it what the free decay at that dp shows beyond radiation (bench/floating_decay_study.py:
  the whole-record ζ / ζ_lin − 1 of mDBC, alpha 0.005).

    python bench/floating_roll_budget.py [--preset quick] [--periods 1.158 1.210] [--out DIR] [--no-alone] [--write]

Runs are kept under ``--out`` (default a folder in the system's temporary directory) and reused; ``--write``
rewrites the table in bench/RESULTS_floating.md (then ``wavecouple bench --merge-only`` for BENCHMARKS.md).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[1]

from wavecouple.services.nearfield.geometry import BodySpec  # noqa: E402
from wavecouple.services.validation import floating_section as F  # noqa: E402
from wavecouple.services.validation.analysis import heave_amplitude  # noqa: E402
from wavecouple.services.validation.wec_flume import wec_piston_flume  # noqa: E402
from wavecouple.services.waves.floating import Section, motion_response  # noqa: E402

RESULTS = ROOT / "bench" / "RESULTS_floating.md"
ALONE_BODY_X = 6.0  # m from the piston: 4.7 clean periods at 1.210 s before the re-reflection (flume_record_end)


def decay_excess(dp: float) -> float:
    """The free roll decay's damping beyond radiation at ``dp``: ζ / ζ_linear − 1 of the decay study's mDBC, alpha
    0.005 run (bench/floating_decay_study.py, its kept result; run when it is not there)."""
    import floating_decay_study as D

    cache = json.loads(D.CACHE.read_text()) if D.CACHE.exists() else {}
    r = D.run_one("roll", dp, {"boundary": "mdbc", "alpha": 0.005}, cache)
    return r["zeta"] / D.linear("roll", D.BASE["depth"], cache)["zeta_decay"] - 1.0


def _section(body: dict) -> Section:
    return Section(shape=str(body["shape"]), width=float(body["width"]), draft=float(body["draft"]),
                   bilge_radius=float(body.get("bilge_radius") or 0.0))


def _linear(body: dict, period: float, dofs=("surge", "heave", "pitch")):
    return motion_response(_section(body), omega=2 * math.pi / period, depth=F.DEPTH, dofs=dofs, kg=body.get("kg"),
                           radius_of_gyration=body.get("radius_of_gyration"))


def coupled(preset: str, period: float, out: Path) -> dict:
    """The FLOAT case at one period (reused when run before)."""
    v = F.run_case(preset, out / "coupled", reuse=True, periods=(period,))["periods"][f"{period:.3f}"]
    if "error" in v:
        raise RuntimeError(v["error"])
    return v


def fixed(preset: str, period: float, out: Path) -> dict:
    """The coupled case with the body held: force and moment first harmonics per unit incident amplitude."""
    from wavecouple.services.broker.reading import open_results

    extra = ["zones.0.bodies.0.dof=[]"]
    F.run_case(preset, out / "fixed", extra=extra, reuse=True, periods=(period,))  # its RAO analysis is moot (no motion)
    data, _ = F.scene_data(preset, period, extra)
    pdir = out / "fixed" / F.CASE / f"T{period:.3f}"
    with h5py.File(pdir / "coupled" / "results.h5") as h:
        t = h["zones/section/time"][:]
        f = h["zones/section/bodies/0/force"][:]
    n = min(len(t), len(f))
    t, f = t[:n], f[:n]
    alone = open_results(pdir / "alone" / "results.h5")
    w = F.model_window(data, float(data["run"]["duration"]))
    body = data["zones"][0]["bodies"][0]
    gauge = np.asarray(alone.gauge_eta)[:, F._gauge(alone, float(body["x"]))]  # the incident wave at the body
    a = F.first_harmonic(np.asarray(alone.gauge_time), gauge, period, w)["amp"]
    lin = _linear(body, period)
    out_d = dict(a_I=a)
    for i, name in enumerate(("Fx", "Fz", "My")):
        amp = F.first_harmonic(t, f[:, i], period, w)["amp"] / a
        out_d[name] = amp
        out_d[f"{name}_linear"] = float(abs(lin.excitation[i]))
    return out_d


def alone(preset: str, period: float, out: Path) -> dict:
    """The stand-alone SPH flume (module doc), its stroke calibrated to the incident amplitude at the body."""
    cache = out / "alone" / f"T{period:.3f}.json"
    data, _ = F.scene_data(preset, period)
    key = json.dumps(dict(zone=data["zones"][0], wave=data["wave"], x=ALONE_BODY_X), sort_keys=True)
    if cache.exists():
        old = json.loads(cache.read_text())
        if old.get("key") == key:
            return old["result"]
    body = data["zones"][0]["bodies"][0]
    a0 = 0.5 * float(data["wave"]["height"])
    mass = BodySpec.from_any(dict(body)).mass_properties(float(data["zones"][0]["dp"]))[0]
    cal = wec_piston_flume(data, mass=None, extra_gauges=[ALONE_BODY_X], body_x=ALONE_BODY_X, progress=False)
    a_cal = heave_amplitude(cal["t"], np.asarray(cal["eta_extra"], float)[:, 0], period, cal["window"])[0]
    r = wec_piston_flume(data, mass=mass, body_x=ALONE_BODY_X, stroke_scale=a0 / a_cal, progress=False)
    t, w = np.asarray(r["t"]), r["window"]
    res = dict(heave=F.first_harmonic(t, np.asarray(r["z"]), period, w)["amp"] / a0,
               roll=F.first_harmonic(t, np.asarray(r["pitch"]), period, w)["amp"] / a0,
               window=[float(x) for x in w], stroke_scale=a0 / a_cal, wall_s=cal["wall_s"] + r["wall_s"])
    cache.parent.mkdir(parents=True, exist_ok=True)
    cache.write_text(json.dumps(dict(key=key, result=res)))
    return res


def equivalent_roll_damping(body: dict, period: float, roll: float, excitation_ratio: float) -> float | None:
    """Extra roll damping / b55 with which linear theory, its excitation scaled by ``excitation_ratio``, gives
    ``roll`` (rad/m); None when no damping ≥ 0 does (the SPH's roll above linear theory's)."""
    return _extra_damping(_linear(body, period, dofs=("heave", "pitch")), "pitch", roll, scale=excitation_ratio)


def _extra_damping(r, dof: str, target: float, own: dict | None = None, scale: float = 1.0) -> float | None:
    """The extra damping, in units of linear theory's radiation damping of ``dof``, beside the dampers ``own``,
    with which ``scale`` × linear theory's amplitude of ``dof`` (response ``r``) is ``target``; None where no
    damping ≥ 0 does."""
    own = dict(own or {})
    i = r.dofs.index(dof)
    b = float(r.damping[i, i])

    def f(x):
        return scale * r.amplitude(dof, {**own, dof: own.get(dof, 0.0) + x * b}) - target

    return None if f(0.0) < 0 else brentq(f, 0.0, 50.0)


def equivalent_damping(body: dict, period: float, heave: float, roll: float) -> dict:
    """The extra linear damping, heave / b33 and roll / b55 (beside the body's own ``linear_damping``: the rig's),
    with which linear theory gives the coupled run's heave and roll (m/m, rad/m), and linear theory's reflection
    and transmission of the section moving so (None where no damping ≥ 0 gives the motion: the SPH's above linear
    theory's).  Heave and roll are uncoupled for a symmetric section with sway held, so each is fitted alone."""
    r = _linear(body, period, dofs=("heave", "pitch"))
    own = {d: float(v) for d, v in (body.get("linear_damping") or {}).items() if d in ("heave", "pitch")}
    out = {dof: _extra_damping(r, dof, target, own) for dof, target in (("heave", heave), ("pitch", roll))}
    if None in out.values():
        return dict(heave=out["heave"], pitch=out["pitch"], R=None, T=None)
    extra = {d: own.get(d, 0.0) + out[d] * float(r.damping[i, i]) for i, d in enumerate(("heave", "pitch"))}
    return dict(heave=out["heave"], pitch=out["pitch"], R=abs(r.reflection(extra)), T=abs(r.transmission(extra)),
                R_rig=abs(r.reflection(own)), T_rig=abs(r.transmission(own)))


def energy_row(T: float, dp: float, c: dict, body: dict) -> str:
    """One row of the energy table: the SPH's motions, the damping that gives them in linear theory, the waves
    linear theory then sends away against the SPH's (its body's reflection inside the zone, Kt behind it)."""
    e = equivalent_damping(body, T, c["heave"], c["roll"])
    kr, kt = c.get("Kr_sph", float("nan")), c.get("Kt", float("nan"))

    def ff(v, spec=".3f"):
        return "–" if v is None or not math.isfinite(v) else format(v, spec)

    lin = "– | – | –" if e["R"] is None else f"{e['R']:.3f} | {e['T']:.3f} | {e['R'] ** 2 + e['T'] ** 2:.2f}"
    rig = "–" if e["R"] is None else f"{e['R_rig'] ** 2 + e['T_rig'] ** 2:.2f}"
    return (f"| {T:.3f} | {dp:g} | {c['heave']:.3f} | {c['roll']:.2f} | {ff(e['heave'], '.2f')} | "
            f"{ff(e['pitch'], '.2f')} | {lin} | {ff(kr)} | {ff(kt)} | {ff(kr * kr + kt * kt, '.2f')} | {rig} |")


def _f(v: float, spec: str) -> str:
    return "–" if not math.isfinite(v) else format(v, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="quick", choices=("quick", "fine"))
    ap.add_argument("--periods", type=float, nargs="+", default=[1.158, 1.210])
    ap.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "wavecouple-roll-budget")
    ap.add_argument("--no-alone", action="store_true", help="leave out the stand-alone SPH flume (its cost grows "
                    "with the flume's 12 m: about 5 x the coupled zone's)")
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    out = a.out / a.preset
    tank = F.load_tank_runs()
    L = ["| T (s) | dp (m) | heave/a: coupled | stand-alone SPH | tank | roll/a (rad/m): coupled | stand-alone SPH | "
         "tank | linear | fixed body, SPH / linear: Fx | Fz | My | equivalent extra roll damping (b55) | "
         "free decay's excess (b55) |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    E = ["| T (s) | dp (m) | heave/a: coupled | roll/a (rad/m) | the extra damping that gives them in linear theory: "
         "heave (b33) | roll (b55) | linear theory with it: R | T | R² + T² | the SPH: R (in the zone) | T (behind "
         "it) | R² + T² | linear theory, the rig's damper alone: R² + T² |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for T in a.periods:
        c, fx = coupled(a.preset, T, out), fixed(a.preset, T, out)
        al = dict(heave=float("nan"), roll=float("nan")) if a.no_alone else alone(a.preset, T, out)
        tk = F.tank_rao(T, tank=tank)
        data, _ = F.scene_data(a.preset, T)
        body, dp = data["zones"][0]["bodies"][0], float(data["zones"][0]["dp"])
        ratio = fx["My"] / fx["My_linear"]
        eq = equivalent_roll_damping(body, T, c["roll"], ratio)
        lin = _linear(body, T, dofs=("heave", "pitch")).amplitude("pitch")
        row = (f"| {T:.3f} | {dp:g} | {c['heave']:.3f} | {_f(al['heave'], '.3f')} | {tk['heave']:.3f} | {c['roll']:.2f} | "
               f"{_f(al['roll'], '.2f')} | {tk['roll']:.2f} | {lin:.2f} | {fx['Fx'] / fx['Fx_linear']:.3f} | "
               f"{fx['Fz'] / fx['Fz_linear']:.3f} | {ratio:.3f} | {'–' if eq is None else f'{eq:.2f}'} | "
               f"{_f(decay_excess(dp), '.2f')} |")
        print(row, flush=True)
        L.append(row)
        E.append(energy_row(T, dp, c, body))
        print(E[-1], flush=True)
    print("\n".join(L + [""] + E))
    if a.write:
        from wavecouple.services.bench import write_table
        cmd = "python bench/floating_roll_budget.py " + " ".join(argv if argv is not None else sys.argv[1:])
        write_table(RESULTS, f"roll-budget-{a.preset}", cmd, L)
        write_table(RESULTS, f"energy-budget-{a.preset}", cmd, E)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
