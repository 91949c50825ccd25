"""The validation campaign (issue 6): the paper's Table III, the WEC case, and the
reflection of the coupling zone.

``wavecouple validate [--preset quick|fine|paper] [--cases I,II,III,IV,WEC] [--reuse] --out DIR``
calls :func:`run_validation`, which writes ``DIR/validation.md`` and
``DIR/validation.json`` (+ ``DIR/fig8.png``, the paper's Fig. 8, and one run
folder per case with its own ``report.md``).

Waves (Table II)
----------------
For each wave the scene is run twice with :func:`wavecouple.services.broker.run.run_scene`:
the far field alone (``coupling.mode = "none"``, the paper's stand-alone
OceanWave3D reference) and two-way coupled.  At the zone centre we measure

* the SPH surface ``/zones/<z>/eta_sph`` at the x_req nearest the centre,
* the coupled run's far-field gauge there, and the far-field-alone run's,

and compare their mean crest and trough (``accuracy.crest_trough``) over the
steady window (``accuracy.steady_window``: after the ramp, the travel from the
generation zone's inner edge at the group velocity, and two periods of zone
start-up; the last five periods when the record allows, else all that is left)
with the finite-depth theory of :data:`REFERENCE_THEORY`: Airy for I, Stokes
2nd order for II, Fenton's stream function (the exact steady wave; Stokes 3rd
is only an approximation of it at kd = 0.93) for III and IV.  acc % is eq. 12,
acc_h eq. 13 with h = 1.2·√2·dp of the zone (DualSPHysics' smoothing length, the paper's; the shipped
wave scenes run their SPH with a wider kernel, h = 2·√2·dp, so acc_h here is the stricter measure).

Reflection (the paper's future work)
-------------------------------------
Three far-field gauges in front of the zone (the last at ``zone.x0 − 0.1 m``,
spacings L/10 and L/4, Mansard & Funke's recommendation) and three behind it
(the first at ``zone.x1 + 0.5 m``) are added to the scene's gauges.  In the
paper's domain the generation zone ends where the SPH zone begins (20 m): the
upstream gauges then lie in the last 1.4 m of the generation zone, where the
relaxation weight (Engsig-Karup's exponential) is below 6e-5 per RK stage
(< 0.5 %/s on a passing wave), i.e. effectively free.  The separation
(``wavecouple.services.farfield.analysis.separate_incident_reflected``, least squares over
the three gauges) is done on a whole number of periods at the end of the record,
after the wave reflected by the zone has had time to reach the gauges, in the
band 0.7–1.3 f_p.  Reported, for coupled and far-field-alone runs:

* ``Kr_up`` = |Z_R|/|Z_I| upstream: the coupled run sees the zone's and the
  absorber's reflection; the far-field-alone run the absorber's alone;
* ``Kr_zone`` = |Z_R,coupled − Z_R,alone| / |Z_I,coupled| upstream: the zone's
  own reflection, by linear superposition (robust to the relative phase of the
  zone's and the absorber's reflections);
* ``Kr_down`` downstream (the absorber's reflection seen behind the zone, plus
  whatever the zone's tail sends back), and the transmission
  ``Kt`` = |Z_I,down,coupled| / |Z_I,down,alone| (1 = the zone passes the wave on
  as the far field alone would).

In the quick preset (12 s records) the absorber's reflection has not yet come
back to the gauges, so Kr_up of the coupled run is the zone's reflection alone.

WEC (section III.C)
-------------------
The heaving cylinder-hemisphere (scenes/wec*.toml).  With
:class:`wavecouple.services.nearfield.NearField` directly, at the coupled zone's dp:
a still-water run (equilibrium draft), a free-decay run (released 1 dp below
equilibrium; natural period and damping ratio from a least-squares damped
cosine), and a stand-alone SPH piston flume (linear Biesel piston, damping zone
at the far end, body 10 m from the paddle).  Its record ends before the paddle's
re-reflection of the body's first radiated wave reaches the body: the body starts
to move as soon as the front of the ramped train arrives (x_b / c_g), so that wave
is back at 3 x_b / c_g, whatever the ramp; at 10 m this leaves 3 steady periods
after the ramp, the travel and two periods of start-up.  (At 6 m, with the end
reckoned from the full-height front, ramp + 3 x_b / c_g, the last 1.4 s of the
window held the re-reflection: bench/VALIDATION_HISTORY.md, addendum 8.)  The
flume's stroke is calibrated first, as a wave flume's is: an empty-flume run
measures the wave at the body's place and the stroke is scaled to make it H/2 (the
Biesel stroke makes ~0.87 of it there at these dp).  Their heave
amplitudes, the coupled run's, the difference and the cost ratio (coupled wall
time / stand-alone SPH wall time, per simulated second; the calibration, once per
wave, not counted) are reported.  Beside them stands what linear potential flow says of the same
section (services/waves/floating.py, a radiation–diffraction panel method, no SPH in it): natural
period, radiation damping, heave per unit incident amplitude, and the same again with the damping
of the SPH free decay beyond the radiation damping added as a linear damper.

Everything is computed from files on disk; a case that fails is reported as
failed and the campaign goes on (exit code 1 if any case failed).
"""

from __future__ import annotations

import json
import math
import platform
import subprocess
import time
import traceback
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .accuracy import SOURCE_CHI, acc_h, acc_percent, crest_trough, effective_source, group_velocity, steady_window
from .interface import smoothing_length

__all__ = ["run_validation", "TABLE_II", "PAPER_TABLE_III", "REFERENCE_THEORY", "WAVE_CASES",
           "reflection_gauges", "analyse_wave_case", "reflection_analysis", "fit_decay",
           "piston_stroke", "heave_amplitude", "preset_scene", "flume_record_end"]

SCENES = Path(str(resources.files("wavecouple.scenes")))   # the shipped scenes, installed with the package

WAVE_CASES = ("I", "II", "III", "IV")
ALL_CASES = WAVE_CASES + ("WEC",)
# against laboratory measurements: wavecouple.services.validation's case modules
EXPERIMENT_CASES = ("BAR", "FLOAT")

# Table II of the paper: theory, H (m), T (s), d (m), dp (m)
TABLE_II = {
    "I": dict(theory="airy", height=0.02, period=1.5, depth=1.0, dp=0.002),
    "II": dict(theory="stokes2", height=0.08, period=2.0, depth=1.0, dp=0.01),
    "III": dict(theory="stokes3", height=0.15, period=2.0, depth=0.7, dp=0.01),
    "IV": dict(theory="stream", height=0.06, period=2.0, depth=0.3, dp=0.005),
}
# Table III of the paper: (acc %, acc_h) for crest and trough
PAPER_TABLE_III = {
    "I": dict(crest=(93.0, 0.21), trough=(94.0, 0.18)),
    "II": dict(crest=(99.0, 0.03), trough=(89.0, 0.24)),
    "III": dict(crest=(103.0, 0.18), trough=(114.0, 0.53)),
    "IV": dict(crest=(103.0, 0.12), trough=(91.0, 0.24)),
}
# the finite-depth reference theory of each wave (make_wave names)
REFERENCE_THEORY = {"I": "airy", "II": "stokes2", "III": "stream", "IV": "stream"}

SHIPPED = {"I": "wave1_airy", "II": "wave2_stokes2", "III": "wave3_stokes3", "IV": "wave4_stream",
           "WEC": "wec"}

# Scene overrides per preset and case ("key=value" strings, as --set).  quick: the shipped
# *_quick scenes (coarse dp, coefsound 10, 12 s); see QUICK_NOTES.  paper: the shipped
# paper scenes (Table II dp, 40 s, the paper's domain).
# zones.0.sph.threads=1: numba's parallel kernels slow down ~8x when the 2 cores are shared
# (measured: dp 0.08 zone, 1.6 ms/step on 1 thread vs 13.9 ms on 2 under load 5)
_ONE_THREAD = ["zones.0.sph.threads=1"]
# dp: the scenes' own (I 0.04, II/III 0.05, IV 0.03, WEC 0.04); at the fine preset's dp (I 0.02,
# II/III 0.025, IV 0.015, WEC 0.03) the cost on 1 core (≈ 96, 49, 34, 68 and 20 s per simulated s
# with the session-4 SPH, plus 2.3x that for the WEC's stand-alone flume) does not fit CI.
# run.duration: the WEC's heave is steady from ~12 s (its wave travels from the generation zone's
# effective source, 8.7 m upstream, at c_g 1.50 m/s, after a 3.2 s ramp): 22 s leaves its last 5 periods
WEC_DURATION_S = 22.0
# the shipped 12 s end before the wave train is steady at the zone centre
# (effective_source + travel + start-up ≈ 10.7–11.9 s): 18 s leaves 3 whole periods.
QUICK_OVERRIDES: dict[str, list[str]] = {
    "I": ["zones.0.dp=0.04", "run.duration=18"] + _ONE_THREAD,
    "II": ["zones.0.dp=0.05", "run.duration=18"] + _ONE_THREAD,
    "III": ["zones.0.dp=0.05", "run.duration=18"] + _ONE_THREAD,
    "IV": ["zones.0.dp=0.03", "run.duration=18"] + _ONE_THREAD,
    "WEC": ["zones.0.dp=0.04", f"run.duration={WEC_DURATION_S:g}"] + _ONE_THREAD,
}
# fine: the quick scenes at half their SPH dp (WEC 3/4 of it: its stand-alone flume costs 2.3x the coupled
# run), the finest that fits this machine (the paper's Table II dp does not: see
# bench/validation_paper_cost.py); records as quick.  About 15–45 min per case on one core.
FINE_DP = {"I": 0.02, "II": 0.025, "III": 0.025, "IV": 0.015, "WEC": 0.03}
FINE_OVERRIDES: dict[str, list[str]] = {
    c: [f"zones.0.dp={FINE_DP[c]}", f"run.duration={WEC_DURATION_S if c == 'WEC' else 18:g}"] + _ONE_THREAD for c in ALL_CASES}
PAPER_OVERRIDES: dict[str, list[str]] = {c: [] for c in ALL_CASES}
PRESETS: dict[str, dict[str, list[str]]] = dict(quick=QUICK_OVERRIDES, fine=FINE_OVERRIDES, paper=PAPER_OVERRIDES)
QUICK_NOTES = ("quick preset: the shipped scenes/*_quick.toml — the paper's domain (50 m flume, "
               "generation 0–20 m, zone 20–25 m (WEC 20.5–24.5 m), absorption 30–50 m) and far field (dx 0.1 m, 10 σ levels, "
               "6th order, dt 0.05 s), but coarse SPH dp (I 0.04, II 0.05, III 0.05, IV 0.03, WEC 0.04 m instead "
               "of Table II's 0.002/0.01/0.01/0.005/0.01, for time on 2 shared cores; the fine preset halves them), coefsound 10 instead of 20, "
               "the wave scenes' SPH kernel h = 2·√2·dp with alpha 0.006 (the WEC's: DualSPHysics' 1.2·√2·dp, alpha 0.01), a 2 s ramp "
               "(WEC 3.2 s) and 18 s records (WEC 22 s) instead of 40 s (the shipped quick scenes' 12 s end "
               "before the wave is steady at the zone centre), so the steady window holds the last 3 waves, "
               "and the absorber's reflection does not come back to the zone within the record.")
FINE_NOTES = ("fine preset: the shipped scenes/*_quick.toml at SPH dp I 0.02, II 0.025, III 0.025, "
              "IV 0.015, WEC 0.03 m (twice as fine as the quick preset, the WEC 4/3; 2–10× coarser than Table II's "
              "0.002/0.01/0.01/0.005/0.01, the finest that fits this machine; the paper preset's measured cost "
              "is in bench/validation_paper_cost.json), in the paper's domain (50 m flume, generation 0–20 m, "
              "zone 20–25 m (WEC 20.5–24.5 m), absorption 30–50 m) and far field (dx 0.1 m, 10 σ levels, 6th order, dt 0.05 s); "
              "coefsound 10 instead of 20, the wave scenes' SPH kernel h = 2·√2·dp with alpha 0.006 (the WEC's: "
              "DualSPHysics' 1.2·√2·dp, alpha 0.01), a 2 s ramp (WEC 3.2 s) and 18 s records (WEC 22 s) instead of 40 s, "
              "so the steady window holds the last 3 waves and the absorber's reflection does not come back "
              "to the zone within the record.")
NOTES = dict(quick=QUICK_NOTES, fine=FINE_NOTES)


# --------------------------------------------------------------------------- small helpers


def _json_clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (np.floating,)):
        return _json_clean(float(v))
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.ndarray):
        return _json_clean(v.tolist())
    if isinstance(v, (list, tuple)):
        return [_json_clean(u) for u in v]
    if isinstance(v, dict):
        return {str(k): _json_clean(u) for k, u in v.items()}
    if isinstance(v, Path):
        return str(v)
    return v


def _f(v, spec=".1f") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return format(v, spec)


def machine_description() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        lines = [ln for ln in out.splitlines() if ln.split(":")[0].strip() in
                 ("Architecture", "CPU(s)", "Model name", "Thread(s) per core", "Core(s) per socket",
                  "Socket(s)", "Hypervisor vendor")]
        if lines:
            return "\n".join(lines)
    except Exception:  # noqa: BLE001
        pass
    return f"{platform.machine()} {platform.processor()} ({platform.platform()})"


# --------------------------------------------------------------------------- scenes


def reflection_gauges(wavelength: float, zone_x: tuple[float, float], *, gap_up: float = 0.1,
                      gap_down: float = 0.5) -> tuple[list[float], list[float]]:
    """Three upstream and three downstream far-field gauges (m) for the separation
    method: spacings L/10 and L/4 (Mansard & Funke 1980: x12 = L/10, L/6 < x13 < L/3,
    x13 ≠ L/5, 3L/10); upstream ending ``gap_up`` before the zone, downstream starting
    ``gap_down`` behind it.  Rounded to mm."""
    x0, x1 = zone_x
    L = float(wavelength)
    up_last = x0 - gap_up
    up = [up_last - L / 4, up_last - L / 4 + L / 10, up_last]
    d0 = x1 + gap_down
    down = [d0, d0 + L / 10, d0 + L / 4]
    r = lambda v: [round(float(a), 3) for a in v]  # noqa: E731
    return r(up), r(down)


def _wave_of(scene_dict: dict, theory: str | None = None):
    from wavecouple.services.waves import make_wave

    w = scene_dict["wave"]
    return make_wave(theory=theory or w["theory"], height=float(w["height"]), period=float(w["period"]),
                     depth=float(scene_dict["flume"]["depth"]))


def preset_scene(case: str, preset: str, extra: list[str] | None = None) -> tuple[Any, dict]:
    """(Scene, its dict) for a case and preset, with the reflection gauges and the
    zone-centre gauge added to ``run.gauges``; ``extra``: further "key=value" overrides."""
    from wavecouple.schemas.scene import apply_overrides, parse_set, read_scene_dict, validate_scene

    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}: expected one of {', '.join(PRESETS)}")
    name = SHIPPED[case] + ("" if preset == "paper" else "_quick")
    own = SCENES / "validation" / f"{name}.toml"
    path = own if own.exists() else SCENES / f"{name}.toml"
    data = read_scene_dict(path)
    ovr = PRESETS[preset].get(case, [])
    data = apply_overrides(data, parse_set(list(ovr) + list(extra or [])))
    if data.get("zones"):
        z = data["zones"][0]
        zx = (float(z["x"][0]), float(z["x"][1]))
        wave = _wave_of(data)
        up, down = reflection_gauges(wave.wavelength, zx)
        gen = (data.get("farfield") or {}).get("generation")
        absn = (data.get("farfield") or {}).get("absorption")
        up = [g for g in up if gen is None or g > float(gen[0])]
        down = [g for g in down if absn is None or g < float(absn[0])]
        g = set(float(v) for v in data["run"].get("gauges", []))
        g.update(up)
        g.update(down)
        g.add(round(0.5 * (zx[0] + zx[1]), 6))
        data["run"]["gauges"] = sorted(g)
    scene, _ = validate_scene(data, str(path))
    data["_source"] = str(path)
    return scene, data


# --------------------------------------------------------------------------- results


@dataclass
class Results:
    """What the campaign reads from a results.h5."""
    status: str = "missing"
    wall_time_s: float | None = None
    gt: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gx: np.ndarray = field(default_factory=lambda: np.zeros(0))
    geta: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    zones: dict[str, dict] = field(default_factory=dict)


def read_results(path: Path) -> Results:
    import h5py

    r = Results()
    path = Path(path)
    if not path.exists():
        r.status = f"failed: {path} not found"
        return r
    with h5py.File(path, "r", locking=False) as f:
        st = f.attrs.get("status", "unknown")
        r.status = st.decode() if isinstance(st, bytes) else str(st)
        if "wall_time_s" in f.attrs:
            r.wall_time_s = float(f.attrs["wall_time_s"])
        if "gauges" in f:
            g = f["gauges"]
            t = np.asarray(g["time"][()], float)
            e = np.asarray(g["eta"][()], float)
            n = min(t.size, e.shape[0])
            ok = np.isfinite(t[:n]) & np.all(np.isfinite(e[:n]), axis=1)
            n = int(np.flatnonzero(ok)[-1] + 1) if ok.any() else 0
            r.gt, r.geta, r.gx = t[:n], e[:n], np.asarray(g["x"][()], float)
        for name, zg in (f["zones"].items() if "zones" in f else []):
            z: dict[str, Any] = {"attrs": {k: (v.item() if hasattr(v, "item") else v) for k, v in zg.attrs.items()}}
            for k in ("time", "x", "eta_sph", "eta"):
                if k in zg:
                    z[k] = np.asarray(zg[k][()], float)
            for k in zg:
                if k not in ("time", "x", "eta_sph", "eta", "bodies") and hasattr(zg[k], "shape"):
                    z[k] = np.asarray(zg[k][()])
            if "time" in z:
                n = z["time"].size
                for k in ("eta_sph", "eta"):
                    if k in z:
                        n = min(n, z[k].shape[0])
                t = z["time"][:n]
                ok = np.isfinite(t)
                if "eta_sph" in z:
                    ok &= np.any(np.isfinite(z["eta_sph"][:n]), axis=1)
                n = int(np.flatnonzero(ok)[-1] + 1) if ok.any() else 0
                z["time"] = z["time"][:n]
                for k in ("eta_sph", "eta"):
                    if k in z:
                        z[k] = z[k][:n]
            z["bodies"] = {}
            if "bodies" in zg:
                for bi, bg in zg["bodies"].items():
                    if "position" in bg:
                        z["bodies"][bi] = np.asarray(bg["position"][()], float)
            r.zones[name] = z
    return r


# --------------------------------------------------------------------------- wave analysis


def _window_for(scene: dict, t: np.ndarray, x: float, period: float) -> tuple[float, float]:
    """The steady window (accuracy.steady_window) with the travel measured from
    :func:`effective_source`, not from the generation zone's inner edge."""
    dist = max(float(x) - effective_source(scene), 0.0)
    ramp = float((scene.get("wave") or {}).get("ramp", 0.0) or 0.0)
    return steady_window(t, period, ramp, distance=dist, depth=float(scene["flume"]["depth"]) if dist > 0 else None)


def accuracy_row(t, eta, period: float, window, crest_th: float, trough_th: float, dp: float | None) -> dict:
    """Mean crest and trough over ``window`` and their acc % (eq. 12) and acc_h (eq. 13)."""
    c, tr, n = crest_trough(np.asarray(t, float), np.asarray(eta, float), period, window=window)
    row = dict(crest=c, trough=tr, n_waves=n, window=list(window), crest_theory=crest_th, trough_theory=trough_th,
               crest_acc=float(acc_percent(c, crest_th)), trough_acc=float(acc_percent(tr, trough_th)))
    if dp:
        row.update(crest_acc_h=float(acc_h(c, crest_th, dp)), trough_acc_h=float(acc_h(tr, trough_th, dp)))
    return row


def _whole_periods(t: np.ndarray, t_start: float, period: float, min_periods: int = 1):
    """Index mask of the last whole number of periods of t after t_start (for an FFT
    whose bins fall on f_p), and that number; (None, 0) if fewer than ``min_periods``."""
    t = np.asarray(t, float)
    if t.size < 4:
        return None, 0
    dt = float(np.median(np.diff(t)))
    te = float(t[-1])
    n = int(math.floor((te - t_start) / period + 1e-9))
    if n < min_periods:
        return None, 0
    ns = int(round(n * period / dt))   # samples in n periods
    m = np.zeros(t.size, bool)
    m[t.size - ns:] = True
    return m, n


def reflection_analysis(t, eta_up, x_up, depth: float, period: float, t_start: float,
                        eta_ref=None, t_ref=None, g: float = 9.81) -> dict:
    """Incident/reflected separation at the peak frequency over the last whole
    periods after ``t_start``.  ``eta_up``: (nt, ng) at ``x_up``.  With a far-field-
    alone record (``eta_ref`` at the same gauges, ``t_ref``) also the difference of
    the reflected amplitudes, Kr_zone = |Z_R − Z_R,ref| / |Z_I|.
    Returns dict(Kr, a_I, a_R, n_periods[, Kr_ref, a_I_ref, Kr_zone])."""
    from wavecouple.services.farfield.analysis import separate_incident_reflected

    def sep(tt, ee):
        tt = np.asarray(tt, float)
        ee = np.asarray(ee, float)
        m, n = _whole_periods(tt, t_start, period)
        if m is None:
            raise ValueError(f"record ends at {tt[-1]:.3g} s: not one whole period after {t_start:.3g} s")
        fp = 1.0 / period
        f, ZI, ZR, used = separate_incident_reflected(tt[m], ee[m], x_up, depth, g,
                                                      (0.7 * fp, 1.3 * fp))
        if not used.any():
            raise ValueError("no usable frequency in 0.7–1.3 f_p (gauge spacing singular)")
        i = int(np.argmin(np.where(used, np.abs(f - fp), np.inf)))
        # the band's energy for Kr, the peak bin's complex amplitudes for the difference
        EI = float(np.sum(np.abs(ZI[used]) ** 2))
        ER = float(np.sum(np.abs(ZR[used]) ** 2))
        return dict(Kr=math.sqrt(ER / EI) if EI > 0 else float("nan"), a_I=float(abs(ZI[i])),
                    a_R=float(abs(ZR[i])), ZI=ZI[i], ZR=ZR[i], n_periods=n, t_window=[float(tt[m][0]), float(tt[m][-1])])

    out = sep(t, eta_up)
    if eta_ref is not None:
        r = sep(t if t_ref is None else t_ref, eta_ref)
        out.update(Kr_ref=r["Kr"], a_I_ref=r["a_I"], a_R_ref=r["a_R"],
                   Kr_zone=float(abs(out["ZR"] - r["ZR"]) / abs(out["ZI"])) if abs(out["ZI"]) > 0 else float("nan"),
                   ZI_ref=r["ZI"], ZR_ref=r["ZR"])
    return out


def _gauge_idx(gx: np.ndarray, xs) -> list[int]:
    return [int(np.argmin(np.abs(gx - x))) for x in xs]


def analyse_wave_case(case: str, scene: dict, coupled: Results, reference: Results | None) -> dict:
    """Table III rows, reflection and transmission of one wave case (see the module doc)."""
    w = scene["wave"]
    T = float(w["period"])
    d = float(scene["flume"]["depth"])
    ref_theory = REFERENCE_THEORY.get(case, w["theory"])
    wave = _wave_of(scene, ref_theory)
    crest_th, trough_th = float(wave.crest), float(wave.trough)
    z = scene["zones"][0]
    zx = (float(z["x"][0]), float(z["x"][1]))
    dp = float(z["dp"])
    xc = 0.5 * (zx[0] + zx[1])
    out: dict[str, Any] = dict(case=case, theory_generated=w["theory"], theory_reference=ref_theory,
                               H=float(w["height"]), T=T, d=d, dp=dp, h=smoothing_length(dp),
                               zone=list(zx), crest_theory=crest_th, trough_theory=trough_th,
                               wavelength=float(wave.wavelength), rows={}, notes=[])
    zname = z["name"]
    zd = coupled.zones.get(zname)
    if zd is not None and zd.get("time") is not None and zd["time"].size > 4 and "eta_sph" in zd:
        xq = zd["x"]
        ic = int(np.argmin(np.abs(xq - xc)))
        try:
            win = _window_for(scene, zd["time"], float(xq[ic]), T)
            out["rows"]["sph"] = dict(accuracy_row(zd["time"], zd["eta_sph"][:, ic], T, win, crest_th, trough_th, dp),
                                      x=float(xq[ic]), series="coupled: SPH surface η_SPH at the zone centre")
        except ValueError as e:
            out["notes"].append(f"SPH surface at the zone centre: no steady window ({e})")
        out["zone_attrs"] = zd.get("attrs", {})
        out["sph_series"] = dict(t=zd["time"], eta=zd["eta_sph"][:, ic], x=float(xq[ic]))
        for k in ("fluid_volume", "lost_particles"):
            if k in zd:
                out.setdefault("zone_diag", {})[k] = zd[k]
    else:
        out["notes"].append(f"coupled run: no SPH surface for zone {zname!r} (status {coupled.status})")
    for label, res in (("ff_coupled", coupled), ("ff_alone", reference)):
        if res is None or res.gt.size < 4 or res.gx.size == 0:
            continue
        j = int(np.argmin(np.abs(res.gx - xc)))
        out[label + "_series"] = dict(t=res.gt, eta=res.geta[:, j], x=float(res.gx[j]))
        try:
            win = _window_for(scene, res.gt, float(res.gx[j]), T)
        except ValueError as e:
            out["notes"].append(f"{label}: no steady window ({e})")
            continue
        out["rows"][label] = dict(accuracy_row(res.gt, res.geta[:, j], T, win, crest_th, trough_th, dp),
                                  x=float(res.gx[j]),
                                  series=("coupled: far-field gauge at the zone centre" if label == "ff_coupled"
                                          else "far field alone: gauge at the zone centre"))
    # coupled against the far field alone over the same window: independent of how
    # steady the incident wave is (both runs share it)
    a = out["rows"].get("ff_alone")
    for key in ("sph", "ff_coupled"):
        r = out["rows"].get(key)
        if r and a and a.get("n_waves") and r.get("n_waves"):
            r["crest_vs_alone"] = 100.0 * r["crest"] / a["crest"]
            r["trough_vs_alone"] = 100.0 * r["trough"] / a["trough"]
    # reflection / transmission
    gen = (scene.get("farfield") or {}).get("generation")
    absn = (scene.get("farfield") or {}).get("absorption")
    gx = coupled.gx
    if gx.size and coupled.gt.size > 4:
        up = [x for x in gx if x < zx[0] and (gen is None or x > float(gen[0]))][-3:]
        down = [x for x in gx if x > zx[1] and (absn is None or x < float(absn[0]))][:3]
        cg = group_velocity(T, d)
        ramp = float(w.get("ramp", 0.0) or 0.0)
        edge = effective_source(scene)
        for side, xs in (("upstream", up), ("downstream", down)):
            if len(xs) < 2:
                out["notes"].append(f"reflection {side}: fewer than 2 gauges")
                continue
            # the incident train reaches the zone, the reflected wave comes back to the
            # farthest gauge; one more period for the zone's start-up
            if side == "upstream":
                path = max(zx[0] - edge, 0.0) + (zx[0] - min(xs))
            else:
                path = max(max(xs) - edge, 0.0)
            t_start = ramp + path / cg + 2.0 * T
            try:
                ic = _gauge_idx(gx, xs)
                kw = {}
                if reference is not None and reference.gx.size and reference.gt.size > 4:
                    ir = _gauge_idx(reference.gx, xs)
                    kw = dict(eta_ref=reference.geta[:, ir], t_ref=reference.gt)
                r = reflection_analysis(coupled.gt, coupled.geta[:, ic], np.asarray(xs), d, T, t_start, **kw)
                r["x"] = [float(x) for x in xs]
                out[side] = r
            except Exception as e:  # noqa: BLE001
                out["notes"].append(f"reflection {side}: {type(e).__name__}: {e}")
        if "downstream" in out and "a_I_ref" in out["downstream"] and out["downstream"]["a_I_ref"] > 0:
            out["Kt"] = out["downstream"]["a_I"] / out["downstream"]["a_I_ref"]
    for side in ("upstream", "downstream"):
        if side in out:
            for k in ("ZI", "ZR", "ZI_ref", "ZR_ref"):
                v = out[side].pop(k, None)
                if v is not None:
                    out[side][k] = [float(np.real(v)), float(np.imag(v))]
    return out


# --------------------------------------------------------------------------- WEC helpers


def heave_amplitude(t, z, period: float, window) -> tuple[float, float, int]:
    """Mean heave amplitude (half the crest-to-trough of z, m), mean z (m) and the
    number of cycles, over ``window``: crest_trough of z − mean(z)."""
    t = np.asarray(t, float)
    z = np.asarray(z, float)
    m = (t >= window[0]) & (t <= window[1])
    zm = float(np.mean(z[m]))
    c, tr, n = crest_trough(t[m], z[m] - zm, period)
    return 0.5 * (c - tr), zm, n


def fit_decay(t, z) -> dict:
    """Least-squares fit z(t) = z_eq + A e^{−ζ ω_n t} cos(ω_d t + φ), ω_d = ω_n √(1−ζ²).

    Start from zero-crossings (period) and the logarithmic decrement of the peaks;
    refined by scipy.optimize.least_squares.  Returns z_eq (m), T_d (s, damped
    period), T_n (s, undamped natural period), zeta (damping ratio), A (m), rms
    residual (m)."""
    from scipy.optimize import least_squares

    t = np.asarray(t, float)
    z = np.asarray(z, float)
    t0 = t[0]
    tt = t - t0
    z_eq0 = float(np.mean(z[tt > 0.5 * (tt[-1])])) if tt[-1] > 0 else float(z[-1])
    y = z - z_eq0
    s = np.sign(y)
    cross = np.flatnonzero(s[:-1] * s[1:] < 0)
    if cross.size >= 3:
        tc = tt[cross]
        Td0 = 2.0 * float(np.median(np.diff(tc)))
    else:
        Td0 = max(tt[-1] / 2, 1e-3)
    A0 = float(y[0]) if y[0] != 0 else float(np.max(np.abs(y)))

    def model(p):
        zeq, A, zeta, wd, phi = p
        wn = wd / math.sqrt(max(1e-12, 1 - zeta * zeta))
        return zeq + A * np.exp(-zeta * wn * tt) * np.cos(wd * tt + phi)

    best = None
    for zeta0 in (0.05, 0.15, 0.3):
        p0 = [z_eq0, A0, zeta0, 2 * math.pi / Td0, 0.0]
        try:
            r = least_squares(lambda p: model(p) - z, p0,
                              bounds=([-np.inf, -np.inf, 0.0, 0.1, -math.pi], [np.inf, np.inf, 0.95, 100.0, math.pi]))
        except Exception:  # noqa: BLE001
            continue
        if best is None or r.cost < best.cost:
            best = r
    zeq, A, zeta, wd, phi = best.x
    wn = wd / math.sqrt(1 - zeta * zeta)
    return dict(z_eq=float(zeq), A=float(A), zeta=float(zeta), T_d=float(2 * math.pi / wd),
                T_n=float(2 * math.pi / wn), rms=float(np.sqrt(np.mean(best.fun ** 2))))


def piston_stroke(height: float, period: float, depth: float, g: float = 9.81) -> tuple[float, float]:
    """Linear (Biesel) piston wavemaker: stroke S (m, peak to peak) giving waves of
    height H, from H/S = 2 (cosh 2kd − 1) / (sinh 2kd + 2kd); returns (S, k)."""
    from wavecouple.services.waves import solve_dispersion

    k = float(solve_dispersion(2 * math.pi / period, depth, g))
    kd2 = 2 * k * depth
    ratio = 2.0 * (math.cosh(kd2) - 1.0) / (math.sinh(kd2) + kd2)
    return height / ratio, k


def _nearfield_kwargs(zone: dict, depth: float, height: float) -> dict:
    kw = dict(dp=float(zone["dp"]), depth=depth, wave_height=height)
    kw.update(dict(zone.get("sph") or {}))   # every NearField option of the zone (coefsound, threads, ...)
    return kw


def _body_dict(b: dict, **upd) -> dict:
    out = {k: b[k] for k in ("shape", "x", "width", "draft") if k in b}
    for k in ("height", "mass", "bilge_radius", "kg", "radius_of_gyration"):
        if b.get(k) is not None:
            out[k] = b[k]
    out["dof"] = list(b.get("dof", ["heave"]))
    out.update(upd)
    return out


# zone keys that only the coupling reads (the stand-alone SPH runs do not depend on them: their flumes
# have their own extent, and the body's position in them is their own)
_COUPLING_ONLY_ZONE_KEYS = ("x", "relaxation", "velocity_relaxation", "velocity_relaxation_rate")


def _standalone_key(key: dict) -> str:
    """The reuse key of the WEC stand-alone result (zone, wave, depth, dt, durations) as a string, with
    the coupling-only zone keys left out; also applied to an older cache's key, which still holds them."""
    zone = {k: v for k, v in key["zone"].items() if k not in _COUPLING_ONLY_ZONE_KEYS}
    return json.dumps({**key, "zone": zone}, sort_keys=True)


def run_wec_standalone(scene: dict, out_dir: Path, *, decay_time: float = 4.0, still_time: float = 1.5,
                       reuse: bool = True, log=print) -> dict:
    """Equilibrium draft (still water), free decay and the stand-alone SPH piston flume
    of the WEC scene, with NearField directly at the zone's dp.  See the module doc.
    The result is kept in ``out_dir/standalone.json`` and reused (``reuse``) when the
    zone, wave and durations are the same: it does not depend on the coupling."""
    from wavecouple.services.nearfield import NearField

    out_dir.mkdir(parents=True, exist_ok=True)
    key = _standalone_key(dict(zone=scene["zones"][0], wave=scene["wave"], depth=scene["flume"]["depth"],
                               dt=scene["farfield"]["dt"], decay_time=decay_time, still_time=still_time, version=4,
                               damping_wavelengths=WEC_FLUME_DAMPING_WAVELENGTHS))
    cache = out_dir / "standalone.json"
    if reuse and cache.exists():
        try:
            old = json.loads(cache.read_text())
            if _standalone_key(json.loads(old["key"])) == key:
                log(f"  WEC stand-alone: reusing {cache}")
                return old["result"]
        except (ValueError, KeyError, TypeError):
            pass
    res = _wec_standalone(scene, decay_time, still_time, log)
    cache.write_text(json.dumps(_json_clean(dict(key=key, result=res))))
    return res


WEC_FLUME_BODY_X = 10.0  # m from the piston: the body's place in the stand-alone flume (3 clean periods)
# length of the stand-alone flume's damping zone, in wavelengths.  One wavelength (sessions 8-15) reflected
# enough of the body's transmitted and radiated wave to move the heave by ± 3 % with the zone's position
# (bench/validation_wec_flume_checks.py); two reflect Kr 0.006 in the piston bench (bench/RESULTS_nearfield.md)
WEC_FLUME_DAMPING_WAVELENGTHS = 2.0


def flume_record_end(body_x: float, period: float, depth: float) -> float:
    """End (s) of the stand-alone piston flume's record: half a period before the paddle's re-reflection
    of the body's first radiated wave reaches the body.  The body moves from the front of the ramped
    train on (x_b / c_g, whatever the ramp), so that wave is back at 3 x_b / c_g (c_g: linear, at
    ``depth``)."""
    return 3.0 * float(body_x) / group_velocity(period, depth) - 0.5 * float(period)


def piston_flume(scene: dict, *, mass: float | None, log=print, extra_gauges: list[float] | None = None,
                 stroke_scale: float = 1.0, body_x: float = WEC_FLUME_BODY_X, damping_gap: float = 1.5,
                 damping_wavelengths: float = WEC_FLUME_DAMPING_WAVELENGTHS, t_end: float | None = None) -> dict:
    """The WEC scene's stand-alone SPH piston flume (module doc): linear Biesel piston at x = 0, the
    body at x = 10 m (``mass`` per unit width; None: the empty flume, the same wave without the body),
    damping zone from 1.5 m behind it to the end, ``damping_wavelengths`` long; run until the paddle's re-reflection of the body's first radiated
    wave would reach the body (``t_end`` = 3 x_b / c_g − T/2 unless given: a later end lets it in).
    ``stroke_scale`` multiplies the Biesel stroke (a calibration, :func:`_wec_standalone`); ``body_x`` (m from
    the piston) and ``damping_gap`` (m from the body to the damping zone) move them (the flume's own checks).
    Returns the run's record: heave (with the body), the separation of the incident wave at the gauges
    1.5–2.4 m upstream of the body (its ``Kr_body``: in the empty flume, the damping zone's reflection), and
    ``extra_gauges`` (m) recorded as ``eta_extra``."""
    from wavecouple.services.nearfield import NearField

    zone = scene["zones"][0]
    body = zone["bodies"][0]
    d = float(scene["flume"]["depth"])
    w = scene["wave"]
    H, T, ramp = float(w["height"]), float(w["period"]), float(w.get("ramp", 0.0) or 0.0)
    base = _nearfield_kwargs(zone, d, H)
    S, k = piston_stroke(H, T, d)
    S *= float(stroke_scale)
    L = 2 * math.pi / k
    xb = float(body_x)
    x1 = xb + damping_gap + float(damping_wavelengths) * L
    gauges = [xb + o for o in (body.get("gauges") or [-1.1, -0.7, -0.35, 1.3])]
    up, _ = reflection_gauges(L, (xb - 1.5, xb + 1.5), gap_up=0.0)
    extra = list(extra_gauges or [])
    if t_end is None:
        t_end = flume_record_end(xb, T, d)
    nf = NearField(x0=0.0, x1=x1, bodies=[_body_dict(body, x=xb, mass=mass)] if mass is not None else [],
                   damping=[dict(x_start=xb + damping_gap, x_end=x1)], **base)
    om = 2 * math.pi / T

    def paddle(t):
        if t <= 0:
            return 0.0
        r = 0.5 * (1 - math.cos(math.pi * t / ramp)) if (ramp > 0 and t < ramp) else 1.0
        return 0.5 * S * r * math.sin(om * t)

    def heave():
        return nf.bodies_state()[0]["position"][1] if mass is not None else 0.0

    dt_out = float(scene["farfield"]["dt"])
    tw = time.perf_counter()
    tp, zp, eg, eu, ex = [0.0], [heave()], [], [], []
    eg.append(nf.surface_elevation(gauges))
    eu.append(nf.surface_elevation(up))
    ex.append(nf.surface_elevation(extra) if extra else [])
    n = int(math.ceil(t_end / dt_out))
    for i in range(1, n + 1):
        t1 = i * dt_out
        nf.advance(t1, left=(paddle(t1 - dt_out), paddle(t1)))
        tp.append(nf.t)
        zp.append(heave())
        eg.append(nf.surface_elevation(gauges))
        eu.append(nf.surface_elevation(up))
        ex.append(nf.surface_elevation(extra) if extra else [])
        if i % 50 == 0:
            log(f"  piston flume t = {nf.t:.2f}/{t_end:.2f} s, {time.perf_counter() - tw:.0f} s wall")
    pist_wall = time.perf_counter() - tw
    tp, zp, eg, eu = np.array(tp), np.array(zp), np.array(eg), np.array(eu)
    diag = nf.diagnostics()
    win = steady_window(tp, T, ramp, distance=xb, depth=d, n_periods=5)
    pr = dict(x_body=xb, damping_from=xb + damping_gap, damping_wavelengths=float(damping_wavelengths), length=x1, stroke=S, t_end=t_end, window=list(win), wall_s=pist_wall,
              particles=diag["particles"], substeps=diag["substeps"], gauges=gauges, t=tp.tolist(),
              eta_gauges=eg.tolist(), wall_per_sim_s=pist_wall / t_end, separation_gauges=list(up))
    if mass is not None:
        amp, zmean, ncyc = heave_amplitude(tp, zp, T, win)
        pr.update(heave_amp=amp, n_cycles=ncyc, z=zp.tolist())
    if extra:
        pr.update(extra_gauges=extra, eta_extra=np.array(ex).tolist())
    try:
        sep = reflection_analysis(tp, eu, np.asarray(up), d, T, win[0])
        pr["incident_amp"] = sep["a_I"]
        pr["Kr_body"] = sep["Kr"]
    except Exception as e:  # noqa: BLE001
        pr["note"] = f"separation failed: {e}"
    log(f"  piston flume{'' if mass is not None else ' (empty)'}: "
        + (f"heave amp {pr['heave_amp']:.5f} m, " if mass is not None else "")
        + f"incident amp {pr.get('incident_amp', float('nan')):.5f} m, {pist_wall:.0f} s wall")
    return pr


def _wec_standalone(scene: dict, decay_time: float, still_time: float, log) -> dict:
    from wavecouple.services.nearfield import NearField

    zone = scene["zones"][0]
    body = zone["bodies"][0]
    d = float(scene["flume"]["depth"])
    w = scene["wave"]
    H, T = float(w["height"]), float(w["period"])
    dp = float(zone["dp"])
    draft0 = float(body["draft"])
    res: dict[str, Any] = dict(dp=dp, draft_nominal=draft0)
    base = _nearfield_kwargs(zone, d, H)
    # ---- still water: the body released at its nominal draft (mass = displaced mass)
    zl = (-2.0, 2.0)
    nf = NearField(x0=zl[0], x1=zl[1], bodies=[_body_dict(body, x=0.0)],
                   damping=[dict(x_start=zl[0] + 1.0, x_end=zl[0]), dict(x_start=zl[1] - 1.0, x_end=zl[1])],
                   **base)
    st0 = nf.bodies_state()[0]
    mass = st0["mass"]
    z_nom = st0["position"][1]
    tw = time.perf_counter()
    ts, zs = [0.0], [z_nom]
    n = int(round(still_time / 0.01))
    for i in range(1, n + 1):
        nf.advance(i * 0.01)
        ts.append(nf.t)
        zs.append(nf.bodies_state()[0]["position"][1])
    still_wall = time.perf_counter() - tw
    ts, zs = np.array(ts), np.array(zs)
    res["mass_per_width"] = mass
    res["still"] = dict(t=ts.tolist(), z=zs.tolist(), wall_s=still_wall)
    log(f"  WEC still water: {still_wall:.0f} s wall")
    # ---- free decay: released dp below its nominal equilibrium, with the nominal mass
    delta = dp
    nf = NearField(x0=zl[0], x1=zl[1], bodies=[_body_dict(body, x=0.0, draft=draft0 + delta, mass=mass)],
                   damping=[dict(x_start=zl[0] + 1.0, x_end=zl[0]), dict(x_start=zl[1] - 1.0, x_end=zl[1])],
                   **base)
    z_start = nf.bodies_state()[0]["position"][1]
    z_nominal_eq = z_start + delta    # where the centroid is at the nominal draft
    tw = time.perf_counter()
    td, zd = [0.0], [z_start]
    n = int(round(decay_time / 0.01))
    for i in range(1, n + 1):
        nf.advance(i * 0.01)
        td.append(nf.t)
        zd.append(nf.bodies_state()[0]["position"][1])
    decay_wall = time.perf_counter() - tw
    td, zd = np.array(td), np.array(zd)
    fit = fit_decay(td, zd)
    res["decay"] = dict(t=td.tolist(), z=zd.tolist(), wall_s=decay_wall, release_offset=-delta, **fit)
    # equilibrium draft: from the decay's fitted rest position, 4 s long (the 1.5 s still-water
    # run, released at the nominal draft, is the check: it may not have settled)
    res["draft_eq"] = draft0 - (fit["z_eq"] - z_nominal_eq)
    res["draft_eq_still"] = draft0 - (float(np.mean(zs[ts >= 0.5 * still_time])) - z_nom)
    log(f"  WEC decay: T_n {fit['T_n']:.3f} s, zeta {fit['zeta']:.3f}, draft {res['draft_eq']:.4f} m "
        f"({decay_wall:.0f} s wall)")
    # ---- stand-alone SPH piston flume, its stroke calibrated first in the empty flume (as a wave flume is
    # before the model goes in): the linear Biesel stroke makes ~0.9 of the wave at the body at these dp
    # (the piston deficit, issue 4), so it is scaled until the wave at the body's place is H/2
    cal = piston_flume(scene, mass=None, log=log, extra_gauges=[WEC_FLUME_BODY_X])
    a_body, _, n_cal = heave_amplitude(cal["t"], np.asarray(cal["eta_extra"], float)[:, 0], T, cal["window"])
    scale = (0.5 * H) / a_body if a_body > 0.2 * H else 1.0
    res["calibration"] = dict(amp_at_body=a_body, target=0.5 * H, waves=n_cal, stroke_nominal=cal["stroke"],
                              stroke_scale=scale, incident_amp_upstream=cal.get("incident_amp"),
                              Kr_damping=cal.get("Kr_body"), wall_s=cal["wall_s"])
    log(f"  piston calibration: {a_body:.5f} m at the body's place with the Biesel stroke "
        f"({a_body / (0.5 * H):.3f} of H/2): stroke x {scale:.3f}")
    res["piston"] = piston_flume(scene, mass=mass, log=log, stroke_scale=scale)
    return res


# --------------------------------------------------------------------------- running


def _reusable(scene, out: Path) -> float | None:
    """Wall time of a finished run in ``out`` of exactly this scene (validation_scene.json
    written beside its results.h5), else None."""
    try:
        stored = json.loads((out / "validation_scene.json").read_text())
        if not _same_scene(stored.get("scene"), scene.model_dump(mode="json")):
            return None
        r = read_results(out / "results.h5")
        return float(stored["wall_s"]) if r.status.startswith("complete") else None
    except (OSError, ValueError, KeyError):
        return None


def _same_scene(old, new) -> bool:
    """Equal, except that a key the stored scene lacks (or holds as None) may take any
    value in the new one: a field the schema gained after the run, at its default."""
    if isinstance(old, dict) and isinstance(new, dict):
        return all(_same_scene(old.get(k), v) if old.get(k) is not None else True for k, v in new.items()) \
            and all(k in new for k in old if old[k] is not None)
    if isinstance(old, list) and isinstance(new, list):
        return len(old) == len(new) and all(_same_scene(a, b) for a, b in zip(old, new))
    return old == new


def _mark(scene, out: Path, wall: float) -> None:
    (out / "validation_scene.json").write_text(json.dumps(dict(scene=scene.model_dump(mode="json"), wall_s=wall)))


def _run_scene(scene, out: Path, log, reuse: bool = False) -> tuple[int, float, str]:
    from wavecouple.services.broker.run import run_scene

    out.mkdir(parents=True, exist_ok=True)
    if reuse:
        w = _reusable(scene, out)
        if w is not None:
            log(f"  {out.name}: reusing the finished run in {out} ({w:.0f} s wall)")
            return 0, w, ""
    t0 = time.perf_counter()
    try:
        rc = int(run_scene(scene, out, progress=False, report=False))
        why = ""
    except Exception as e:  # noqa: BLE001
        rc = 1
        why = f"{type(e).__name__}: {e}"
        (out / "validation_error.txt").write_text(traceback.format_exc())
    wall = time.perf_counter() - t0
    log(f"  {out.name}: rc {rc}, {wall:.0f} s wall {why}")
    if rc == 0:
        _mark(scene, out, wall)
    return rc, wall, why


def run_farfield_inprocess(scene, out: Path, log, reuse: bool = False) -> tuple[int, float, str]:
    """The far-field-alone run in this process (FarField + analysis.record_gauges), writing
    a results.h5 with the /gauges layout; the fallback when ``run_scene`` in mode
    ``none`` fails.  Same solver, same scene."""
    import h5py

    from wavecouple.services.farfield.analysis import record_gauges
    from wavecouple.services.farfield.build import farfield_from_scene

    out.mkdir(parents=True, exist_ok=True)
    if reuse:
        w = _reusable(scene, out)
        if w is not None:
            log(f"  {out.name}: reusing the finished run in {out} ({w:.0f} s wall)")
            return 0, w, ""
    t0 = time.perf_counter()
    try:
        ff = farfield_from_scene(scene)
        xg = np.asarray(scene.run.gauges, float)
        t, eta = record_gauges(ff, float(scene.run.duration), xg)
        wall = time.perf_counter() - t0
        with h5py.File(out / "results.h5", "w") as f:
            f.attrs["status"] = "complete"
            f.attrs["scene"] = json.dumps(scene.model_dump(mode="json"))
            f.attrs["wall_time_s"] = wall
            f.attrs["mode"] = "none (in-process FarField, validate.run_farfield_inprocess)"
            f.attrs["farfield_path"] = ff.path.path
            f.attrs["farfield_path_reason"] = ff.path.reason
            g = f.create_group("gauges")
            g.create_dataset("time", data=t).attrs["units"] = "s"
            g.create_dataset("x", data=xg).attrs["units"] = "m"
            g.create_dataset("eta", data=eta).attrs["units"] = "m"
        log(f"  {out.name} (in-process far field): {wall:.0f} s wall")
        _mark(scene, out, wall)
        return 0, wall, ""
    except Exception as e:  # noqa: BLE001
        (out / "validation_error.txt").write_text(traceback.format_exc())
        return 1, time.perf_counter() - t0, f"{type(e).__name__}: {e}"


def run_wave_case(case: str, preset: str, out_dir: Path, extra: list[str] | None = None, log=print,
                  reuse: bool = False) -> dict:
    from wavecouple.schemas.scene import validate_scene

    scene, data = preset_scene(case, preset, extra)
    src = data.pop("_source")
    d_ref = {**json.loads(json.dumps(data)), "coupling": {**data.get("coupling", {}), "mode": "none"}}
    ref_scene, _ = validate_scene(d_ref, src)
    cdir = out_dir / case
    info: dict[str, Any] = dict(scene_file=src, overrides=list(PRESETS[preset].get(case, [])) + list(extra or []),
                                duration=float(data["run"]["duration"]))
    log(f"case {case}: {src} {' '.join(info['overrides'])}")
    rc_r, wall_r, why_r = _run_scene(ref_scene, cdir / "reference", log, reuse)
    if rc_r != 0:
        info["reference_fallback"] = f"run_scene in mode none failed ({why_r or 'rc 1'}): far field run in-process"
        rc_r, wall_r, why_r = run_farfield_inprocess(ref_scene, cdir / "reference", log, reuse)
    rc_c, wall_c, why_c = _run_scene(scene, cdir / "coupled", log, reuse)
    info.update(rc_reference=rc_r, rc_coupled=rc_c, wall_reference_s=wall_r, wall_coupled_s=wall_c,
                error_reference=why_r, error_coupled=why_c)
    try:
        from wavecouple.services.broker.report import write_report
        write_report(cdir / "coupled", reference=cdir / "reference" / "results.h5")
    except Exception as e:  # noqa: BLE001
        info["report_error"] = f"{type(e).__name__}: {e}"
    ref = read_results(cdir / "reference" / "results.h5")
    cpl = read_results(cdir / "coupled" / "results.h5")
    info["status_reference"], info["status_coupled"] = ref.status, cpl.status
    try:
        info.update(analyse_wave_case(case, data, cpl, ref))
    except Exception as e:  # noqa: BLE001
        info["analysis_error"] = f"{type(e).__name__}: {e}"
        info["traceback"] = traceback.format_exc()
    info["ok"] = (rc_c == 0 and rc_r == 0 and "sph" in info.get("rows", {}) and "analysis_error" not in info)
    return info


def linear_wec_reference(scene: dict, decay: dict | None = None) -> dict:
    """What linear potential flow says of the scene's first body (services/waves/floating.py: a
    radiation–diffraction panel method, independent of SPH): natural period, radiation damping ratio,
    heave per incident amplitude at the wave's period, and the freely heaving body's |R| and |T|.
    With a free ``decay`` fit (T_n, ζ of an SPH free-decay run) the same again with the damping the
    decay shows beyond the radiation damping added as a linear damper, b_extra = 2 (ζ − ζ_rad)(m + a) ω_n."""
    from wavecouple.services.waves.floating import Section, heave_response, natural_period

    body = scene["zones"][0]["bodies"][0]
    sec = Section(shape=str(body["shape"]), width=float(body["width"]), draft=float(body["draft"]))
    depth, rho, g = float(scene["flume"]["depth"]), 1000.0, 9.81
    omega = 2 * math.pi / float(scene["wave"]["period"])
    Tn, zeta = natural_period(sec, depth=depth, rho=rho, g=g)
    r = heave_response(sec, omega=omega, depth=depth, rho=rho, g=g)
    out = dict(period=2 * math.pi / omega, T_n=Tn, zeta_rad=zeta, rao=abs(r.rao()), added_mass=r.added_mass, damping=r.damping,
               mass=r.mass, stiffness=r.stiffness, R=abs(r.reflection()), T=abs(r.transmission()),
               R_fixed=abs(r.reflection_fixed), panels=r.panels)
    if decay and decay.get("zeta") is not None and float(decay["zeta"]) > zeta:
        wn = 2 * math.pi / Tn
        b_extra = 2 * (float(decay["zeta"]) - zeta) * r.stiffness / wn  # (m + a(ω_n)) ω_n² = C at resonance
        out.update(zeta_decay=float(decay["zeta"]), b_extra=b_extra, rao_damped=abs(r.rao(b_extra)),
                   R_damped=abs(r.reflection(b_extra)), T_damped=abs(r.transmission(b_extra)))
    return out


def run_wec_case(preset: str, out_dir: Path, extra: list[str] | None = None, log=print,
                 reuse: bool = False) -> dict:
    scene, data = preset_scene("WEC", preset, extra)
    src = data.pop("_source")
    cdir = out_dir / "WEC"
    info: dict[str, Any] = dict(scene_file=src, duration=float(data["run"]["duration"]),
                                overrides=list(PRESETS[preset].get("WEC", [])) + list(extra or []))
    log(f"case WEC: {src} {' '.join(info['overrides'])}")
    rc, wall, why = _run_scene(scene, cdir / "coupled", log, reuse)
    info.update(rc_coupled=rc, wall_coupled_s=wall, error_coupled=why)
    try:
        from wavecouple.services.broker.report import write_report
        write_report(cdir / "coupled")
    except Exception as e:  # noqa: BLE001
        info["report_error"] = f"{type(e).__name__}: {e}"
    cpl = read_results(cdir / "coupled" / "results.h5")
    info["status_coupled"] = cpl.status
    w = data["wave"]
    T = float(w["period"])
    zone = data["zones"][0]
    body = zone["bodies"][0]
    zd = cpl.zones.get(zone["name"])
    if zd is not None and zd.get("bodies"):
        pos = next(iter(zd["bodies"].values()))
        tb = zd["time"][:pos.shape[0]]
        pos = pos[:tb.size]
        try:
            win = _window_for(data, tb, float(body["x"]), T)
            amp, zm, nc = heave_amplitude(tb, pos[:, 1], T, win)
            info["coupled"] = dict(heave_amp=amp, z_mean=zm, n_cycles=nc, window=list(win),
                                   t=tb.tolist(), z=pos[:, 1].tolist())
        except Exception as e:  # noqa: BLE001
            info.setdefault("notes", []).append(f"coupled heave: {e}")
        # incident amplitude from the upstream far-field gauges
        try:
            d = float(data["flume"]["depth"])
            zx = (float(zone["x"][0]), float(zone["x"][1]))
            gen = data["farfield"].get("generation")
            up = [x for x in cpl.gx if x < zx[0] and (gen is None or x > float(gen[0]))][-3:]
            cg = group_velocity(T, d)
            t_start = float(w.get("ramp", 0)) + (zx[0] - effective_source(data) + (zx[0] - min(up))) / cg + 2 * T
            r = reflection_analysis(cpl.gt, cpl.geta[:, _gauge_idx(cpl.gx, up)], np.asarray(up), d, T, t_start)
            info["coupled"]["incident_amp"] = r["a_I"]
            info["coupled"]["Kr_upstream"] = r["Kr"]
        except Exception as e:  # noqa: BLE001
            info.setdefault("notes", []).append(f"coupled incident separation: {e}")
    else:
        info.setdefault("notes", []).append(f"coupled WEC run has no body record (status {cpl.status})")
    try:
        info["standalone"] = run_wec_standalone(data, cdir / "standalone", reuse=reuse, log=log)
    except Exception as e:  # noqa: BLE001
        info["standalone_error"] = f"{type(e).__name__}: {e}"
        info["traceback"] = traceback.format_exc()
    try:
        info["linear"] = linear_wec_reference(data, (info.get("standalone") or {}).get("decay"))
    except Exception as e:  # noqa: BLE001
        info.setdefault("notes", []).append(f"linear reference: {type(e).__name__}: {e}")
    c, s = info.get("coupled"), info.get("standalone", {}).get("piston")
    if c and s:
        info["heave_diff_percent"] = 100.0 * (c["heave_amp"] - s["heave_amp"]) / s["heave_amp"]
        info["cost_ratio"] = info["wall_coupled_s"] / s["wall_s"] * (s["t_end"] / info["duration"])
        # the SPH work (particles x sub-steps per simulated s): the share of the cost that does not depend
        # on how loaded the machine was when each run was timed (the far field's ~1 s/s is not in it)
        za = (cpl.zones.get(zone["name"]) or {}).get("attrs", {})
        if za.get("particles") and za.get("substeps") and s.get("particles") and s.get("substeps"):
            info["work_ratio"] = (za["particles"] * za["substeps"] / info["duration"]) / (
                s["particles"] * s["substeps"] / s["t_end"])
    info["ok"] = bool(c) and bool(s) and rc == 0
    return info


# --------------------------------------------------------------------------- output


def _fig8(results: dict, path: Path) -> Path | None:
    cases = [c for c in WAVE_CASES if c in results and results[c].get("rows")]
    if not cases:
        return None
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from wavecouple.services.waves import make_wave

    fig = Figure(figsize=(10, 2.4 * len(cases) + 0.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(cases), 1, squeeze=False)[:, 0]
    for ax, c in zip(axes, cases):
        r = results[c]
        win = (r["rows"].get("sph") or r["rows"].get("ff_alone") or {}).get("window")
        for key, lab, sty in (("ff_alone_series", "far field alone", dict(color="C1", lw=1.0)),
                              ("sph_series", "2-way coupled (SPH, zone centre)", dict(color="C0", lw=1.3))):
            s = r.get(key)
            if s is not None:
                ax.plot(s["t"], s["eta"], label=lab, **sty)
        s = r.get("sph_series") or r.get("ff_alone_series")
        if s is not None:
            wv = make_wave(theory=r["theory_reference"], height=r["H"], period=r["T"], depth=r["d"])
            tt = np.linspace(s["t"][0], s["t"][-1], 3000)
            ax.plot(tt, np.asarray(wv.eta(s["x"], tt)), "k--", lw=0.9, label=f"theory ({r['theory_reference']})")
        if win:
            ax.set_xlim(win[0] - r["T"], win[1])
            ax.axvspan(*win, color="0.92", zorder=0)
        ax.set_ylabel(f"{c}: η (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3, loc="upper left")
    axes[0].set_title("Fig. 8: surface elevation at the zone centre (shaded: steady window)")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _wec_fig(r: dict, path: Path) -> Path | None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    sa = r.get("standalone") or {}
    fig = Figure(figsize=(10, 7))
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 1)
    c = r.get("coupled")
    if c:
        ax[0].plot(c["t"], np.asarray(c["z"]) - c["z_mean"], label="2-way coupled", color="C0")
    p = sa.get("piston")
    if p:
        z = np.asarray(p["z"])
        t = np.asarray(p["t"])
        m = (t >= p["window"][0]) & (t <= p["window"][1])
        ax[0].plot(t, z - z[m].mean(), label="stand-alone SPH piston flume", color="C1")
    ax[0].set_ylabel("heave − mean (m)")
    ax[0].set_xlabel("t (s)")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3)
    ax[0].set_title("WEC heave in the regular wave H 0.04 m, T 1.6 s")
    dcy = sa.get("decay")
    if dcy:
        ax[1].plot(dcy["t"], dcy["z"], color="C2", label="free decay (SPH)")
        tt = np.asarray(dcy["t"])
        wn = 2 * math.pi / dcy["T_n"]
        wd = 2 * math.pi / dcy["T_d"]
        ax[1].axhline(dcy["z_eq"], color="0.5", lw=0.8)
        ax[1].set_title(f"free decay: T_n = {dcy['T_n']:.3f} s, ζ = {dcy['zeta']:.3f} (fit rms {dcy['rms']:.1e} m)")
        _ = (tt, wn, wd)
    ax[1].set_xlabel("t (s)")
    ax[1].set_ylabel("z (m)")
    ax[1].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _strip_series(v):
    if isinstance(v, dict):
        return {k: _strip_series(u) for k, u in v.items() if not k.endswith("_series")}
    if isinstance(v, list):
        return [_strip_series(u) for u in v]
    return v


def render_markdown(preset: str, results: dict, meta: dict) -> str:
    L = [f"# Validation campaign — preset `{preset}`", ""]
    L += ["Command: `" + meta.get("command", f"wavecouple validate --preset {preset}") + "`", "",
          f"Wall time: {meta.get('runs_wall_s', meta.get('wall_s', 0)):.0f} s, the sum over every run of the campaign "
          f"(reused runs count at their original wall time; this invocation took {meta.get('wall_s', 0):.0f} s). "
          "Machine:", "", "```", meta.get("machine", "?"), "```", ""]
    if preset in NOTES:
        L += [NOTES[preset], ""]
    L += ["Method: crest and trough are the means over the steady window (wavecouple.services.broker.accuracy."
          "steady_window: ramp + travel from the generation zone's edge at c_g + 2 periods of zone start-up; "
          "the last 5 periods when the record allows) of the SPH surface η_SPH at the x_req nearest the zone "
          "centre, of the coupled run's far-field gauge there, and of the far-field-alone run's; the theory is "
          "the finite-depth reference named in each row (stream function for III and IV). acc % (eq. 12) = "
          "100·a/a_theory; acc_h (eq. 13) = |a − a_theory|/h, h = 1.2·√2·dp of the zone (the paper's "
          "smoothing length; where a zone runs a wider kernel, as the shipped wave scenes' h = 2·√2·dp, this "
          "is the stricter measure).", ""]
    waves = [c for c in WAVE_CASES if c in results]
    if waves:
        L += ["## Table III: accuracy at the zone centre", "",
              "| wave | series | dp (m) | waves | crest acc % | crest acc_h | trough acc % | trough acc_h | "
              "crest / alone % | trough / alone % | paper crest | paper trough | wall (s) | wall / sim s |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for c in waves:
            r = results[c]
            p = PAPER_TABLE_III[c]
            rows = r.get("rows", {})
            if not rows:
                why = r.get('error_coupled') or r.get('analysis_error') or next(iter(r.get('notes', [])), None) \
                    or r.get('status_coupled')
                L.append(f"| {c} | **no result**: {str(why)[:160]} (see Notes) | | | | | | | | | | | | |")
                continue
            for key, lab in (("sph", "coupled, SPH η_SPH"), ("ff_coupled", "coupled, far-field gauge"),
                             ("ff_alone", "far field alone")):
                row = rows.get(key)
                if not row:
                    continue
                wall = r.get("wall_reference_s") if key == "ff_alone" else r.get("wall_coupled_s")
                paper = (f"{p['crest'][0]:.0f} % / {p['crest'][1]:.2f}", f"{p['trough'][0]:.0f} % / {p['trough'][1]:.2f}") \
                    if key == "sph" else ("", "")
                L.append(f"| {c} ({r.get('theory_reference')}) | {lab} | {r.get('dp', 0):g} | {row.get('n_waves')} | "
                         f"{_f(row.get('crest_acc'))} | {_f(row.get('crest_acc_h'), '.3f')} | "
                         f"{_f(row.get('trough_acc'))} | {_f(row.get('trough_acc_h'), '.3f')} | "
                         f"{_f(row.get('crest_vs_alone'))} | {_f(row.get('trough_vs_alone'))} | {paper[0]} | {paper[1]} | "
                         f"{_f(wall, '.0f')} | {_f(wall / r['duration'] if wall else None, '.2f')} |")
        L += ["", "Theory crest/trough (m): " + "; ".join(
            f"{c}: {results[c].get('crest_theory', float('nan')):+.5f} / {results[c].get('trough_theory', float('nan')):+.5f}"
            for c in waves if "crest_theory" in results[c]), ""]
        L += ["## Reflection and transmission of the SPH zone (separation, 3 far-field gauges each side)", "",
              "| wave | upstream gauges (m) | Kr up, coupled | Kr up, far field alone | Kr of the zone | "
              "downstream gauges (m) | Kr down, coupled | Kr down, alone | Kt |",
              "|---|---|---|---|---|---|---|---|---|"]
        for c in waves:
            r = results[c]
            u, d = r.get("upstream", {}), r.get("downstream", {})
            L.append(f"| {c} | {', '.join(f'{x:g}' for x in u.get('x', []))} | {_f(u.get('Kr'), '.3f')} | "
                     f"{_f(u.get('Kr_ref'), '.3f')} | {_f(u.get('Kr_zone'), '.3f')} | "
                     f"{', '.join(f'{x:g}' for x in d.get('x', []))} | {_f(d.get('Kr'), '.3f')} | "
                     f"{_f(d.get('Kr_ref'), '.3f')} | {_f(r.get('Kt'), '.3f')} |")
        L += ["", "Kr of the zone = |Z_R,coupled − Z_R,alone| / |Z_I| at the peak frequency (the zone's own "
              "reflection, the absorber's removed by superposition); Kt = incident amplitude behind the zone, "
              "coupled / far field alone.", ""]
        if meta.get("fig8"):
            L += [f"![Fig. 8]({meta['fig8']})", ""]
    if "WEC" in results:
        r = results["WEC"]
        sa = r.get("standalone") or {}
        c = r.get("coupled") or {}
        p = sa.get("piston") or {}
        dcy = sa.get("decay") or {}
        # heave per unit incident amplitude (separation), each model's own
        per_wave = lambda d: d["heave_amp"] / d["incident_amp"] if d.get("heave_amp") and d.get("incident_amp") else None  # noqa: E731
        rc_, rs_ = per_wave(c), per_wave(p)
        L += ["## WEC (section III.C)", "",
              "| quantity | coupled (2-way) | stand-alone SPH | difference |", "|---|---|---|---|",
              f"| dp (m) | {sa.get('dp', '–')} | {sa.get('dp', '–')} | |",
              f"| equilibrium draft (m), nominal {sa.get('draft_nominal', 0.3232)} | | {_f(sa.get('draft_eq'), '.4f')} "
              f"(still-water run: {_f(sa.get('draft_eq_still'), '.4f')}) | |",
              f"| free decay natural period T_n (s) | | {_f(dcy.get('T_n'), '.3f')} | |",
              f"| free decay damping ratio ζ | | {_f(dcy.get('zeta'), '.3f')} | |",
              f"| incident wave amplitude (m), separation | {_f(c.get('incident_amp'), '.5f')} | "
              f"{_f(p.get('incident_amp'), '.5f')} | |",
              f"| heave amplitude in the regular wave (m) | {_f(c.get('heave_amp'), '.5f')} | "
              f"{_f(p.get('heave_amp'), '.5f')} | {_f(r.get('heave_diff_percent'), '+.1f')} % |",
              f"| heave amplitude / incident amplitude | {_f(rc_, '.3f')} | {_f(rs_, '.3f')} | |",
              f"| wall time (s) / simulated (s) | {_f(r.get('wall_coupled_s'), '.0f')} / {r.get('duration')} | "
              f"{_f(p.get('wall_s'), '.0f')} / {_f(p.get('t_end'), '.1f')} | cost ratio "
              f"(coupled / stand-alone, per simulated s) {_f(r.get('cost_ratio'), '.2f')} |",
              f"| SPH work (particles × sub-steps per simulated s) | | | ratio {_f(r.get('work_ratio'), '.2f')} (does not "
              "depend on the machine's load when each run was timed) |", ""]
        cal = sa.get("calibration") or {}
        if cal:
            L.insert(len(L) - 1, f"| stand-alone wave at the body's place, empty flume, Biesel stroke (m) | | "
                                 f"{_f(cal.get('amp_at_body'), '.5f')} ({_f(cal['amp_at_body'] / cal['target'] if cal.get('target') else None, '.3f')} "
                                 f"of H/2): stroke × {_f(cal.get('stroke_scale'), '.3f')} | |")
        if p:
            L += [f"Stand-alone flume: {p.get('length', 0):.2f} m long, piston (linear Biesel"
                  + (f" × {cal['stroke_scale']:.3f}, calibrated in the empty flume ({cal.get('wall_s', 0):.0f} s wall, not in the cost)"
                     if cal.get("stroke_scale") else "")
                  + f", stroke {p.get('stroke', 0) * 1000:.1f} mm) at x = 0, body at x = {p.get('x_body')} m, damping zone from "
                  f"x = {p.get('damping_from', p.get('x_body', 0) + 1.5):g} m to the end"
                  + (f" ({p['damping_wavelengths']:g} wavelengths" + (f"; its reflection in the empty flume, by the separation "
                     f"1.5–2.4 m in front of the body's place: Kr {cal['Kr_damping']:.3f}" if cal.get("Kr_damping") is not None else "")
                     + ")" if p.get("damping_wavelengths") else "")
                  + f"; {p.get('particles')} particles; window "
                  f"{p.get('window', [0, 0])[0]:.2f}–{p.get('window', [0, 0])[1]:.2f} s (ends before the paddle's "
                  "re-reflection of the body's first radiated wave reaches the body).", ""]
        lin = r.get("linear") or {}
        if lin:
            ref = lin.get("rao_damped")
            pct = lambda v: _f(100.0 * (v - ref) / ref if (v is not None and ref) else None, "+.1f")  # noqa: E731
            L += ["Linear potential flow, as an independent reference (services/waves/floating.py: a 2D "
                  f"radiation–diffraction panel method, {lin.get('panels')} panels; no viscosity, no separation, "
                  "linear wave): ", "",
                  "| quantity | linear potential flow | with the SPH free decay's damping | coupled | stand-alone SPH |",
                  "|---|---|---|---|---|",
                  f"| natural period T_n (s) | {_f(lin.get('T_n'), '.3f')} | | | {_f(dcy.get('T_n'), '.3f')} (free decay) |",
                  f"| damping ratio ζ | {_f(lin.get('zeta_rad'), '.3f')} (radiation) | {_f(lin.get('zeta_decay'), '.3f')} | | |",
                  f"| heave / incident amplitude at T = {_f(lin.get('period'), 'g')} s"
                  f" | {_f(lin.get('rao'), '.3f')} | {_f(ref, '.3f')} | {_f(rc_, '.3f')} ({pct(rc_)} %) | "
                  f"{_f(rs_, '.3f')} ({pct(rs_)} %) |",
                  f"| heaving body's reflection / transmission | {_f(lin.get('R'), '.2f')} / {_f(lin.get('T'), '.2f')} | "
                  f"{_f(lin.get('R_damped'), '.2f')} / {_f(lin.get('T_damped'), '.2f')} | | |", ""]
        for k in ("notes",):
            for n in r.get(k, []):
                L.append(f"- {n}")
        if r.get("standalone_error"):
            L.append(f"- stand-alone SPH failed: {r['standalone_error']}")
        if meta.get("wec_fig"):
            L += ["", f"![WEC]({meta['wec_fig']})", ""]
    for c in EXPERIMENT_CASES:
        if c in results:
            from wavecouple.services.validation import case_module
            try:
                L += case_module(c).render(results[c]) + [""]
            except Exception as e:  # noqa: BLE001 - one case's rendering must not lose the others
                L += [f"## {c}", "", f"(rendering failed: {type(e).__name__}: {e})", ""]
    L += ["## Runs", "", "| case | scene | overrides | status (reference / coupled) | wall (s) reference / coupled |",
          "|---|---|---|---|---|"]
    for c, r in results.items():
        if c in EXPERIMENT_CASES:
            continue
        L.append(f"| {c} | {Path(r.get('scene_file', '?')).name} | {' '.join(r.get('overrides', [])) or '–'} | "
                 f"{r.get('status_reference', '–')} / {r.get('status_coupled', '–')} | "
                 f"{_f(r.get('wall_reference_s'), '.0f')} / {_f(r.get('wall_coupled_s'), '.0f')} |")
    notes = [(c, n) for c, r in results.items() for n in r.get("notes", [])]
    errs = [(c, r[k]) for c, r in results.items() for k in ("error_coupled", "error_reference", "analysis_error",
                                                             "report_error") if r.get(k)]
    if notes or errs:
        L += ["", "## Notes", ""] + [f"- {c}: {n}" for c, n in notes + errs]
    return "\n".join(L) + "\n"


def run_validation(preset: str = "quick", cases: list[str] | None = None, out_dir: Path = Path("validation"), *,
                   extra: dict[str, list[str]] | None = None, command: str | None = None, log=print,
                   reuse: bool = False) -> int:
    """Run the campaign (see the module doc); returns 0 when every case ran and was
    analysed, 1 otherwise, 2 for bad arguments.  ``extra``: per-case "key=value"
    overrides on top of the preset's (bench scripts: e.g. a coarser dp for ``paper``).
    ``reuse``: keep a finished run of exactly the same scene found in ``out_dir``
    (re-analysis without re-running)."""
    import os

    for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(k, "1")   # children inherit: no BLAS oversubscription on shared cores
    out_dir = Path(out_dir)
    if preset not in PRESETS:
        log(f"validate: unknown preset {preset!r} ({', '.join(PRESETS)})")
        return 2
    known = ALL_CASES + EXPERIMENT_CASES
    cases = list(cases) if cases else list(known)
    bad = [c for c in cases if c not in known]
    if bad:
        log(f"validate: unknown case(s) {bad}: expected some of {','.join(known)}")
        return 2
    out_dir.mkdir(parents=True, exist_ok=True)
    extra = extra or {}
    t0 = time.perf_counter()
    results: dict[str, dict] = {}
    for c in cases:
        try:
            if c == "WEC":
                results[c] = run_wec_case(preset, out_dir, extra.get(c), log=log, reuse=reuse)
            elif c in EXPERIMENT_CASES:
                from wavecouple.services.validation import case_module
                results[c] = case_module(c).run_case(preset, out_dir, extra.get(c), log=log, reuse=reuse)
            else:
                results[c] = run_wave_case(c, preset, out_dir, extra.get(c), log=log, reuse=reuse)
        except Exception as e:  # noqa: BLE001
            results[c] = dict(ok=False, analysis_error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc())
            log(f"case {c} failed: {e}")
    runs_wall = 0.0
    for r in results.values():
        for k in ("wall_reference_s", "wall_coupled_s", "wall_s"):
            runs_wall += float(r.get(k) or 0.0)
        sa = r.get("standalone") or {}
        for k in ("still", "decay", "piston"):
            runs_wall += float((sa.get(k) or {}).get("wall_s") or 0.0)
    meta = dict(wall_s=time.perf_counter() - t0, runs_wall_s=runs_wall, machine=machine_description(),
                command=command or f"wavecouple validate --preset {preset} --cases {','.join(cases)} --out {out_dir}")
    try:
        p = _fig8(results, out_dir / "fig8.png")
        if p:
            meta["fig8"] = p.name
    except Exception as e:  # noqa: BLE001
        meta["fig8_error"] = f"{type(e).__name__}: {e}"
    if "WEC" in results:
        try:
            p = _wec_fig(results["WEC"], out_dir / "wec.png")
            if p:
                meta["wec_fig"] = p.name
        except Exception as e:  # noqa: BLE001
            meta["wec_fig_error"] = f"{type(e).__name__}: {e}"
    (out_dir / "validation.md").write_text(render_markdown(preset, results, meta))
    (out_dir / "validation.json").write_text(json.dumps(_json_clean(dict(
        preset=preset, meta=meta, paper_table_iii=PAPER_TABLE_III, table_ii=TABLE_II,
        results=_strip_series(results))), indent=1))
    ok = all(r.get("ok") for r in results.values())
    log(f"validation {'complete' if ok else 'finished with failures'}: {out_dir / 'validation.md'}")
    return 0 if ok else 1


# --------------------------------------------------------------------------- stability


def zone_volume(x_req, eta_sph, depth: float, x0: float, x1: float, layer_left=None, layer_right=None) -> np.ndarray:
    """Fluid volume per unit width (m²) between the zone's layers, per step, from the SPH
    surface: ∫ (d + η_SPH) dx over [x0, x1] (trapezoid on x_req, extended to x0 and x1
    with the end values), plus the strips the layers have opened (mean layer
    displacement × the water column there: left moves +x shrink it, right moves +x grow it)."""
    xq = np.asarray(x_req, float)
    e = np.asarray(eta_sph, float)
    xs = np.concatenate([[x0], xq, [x1]])
    es = np.concatenate([e[:, :1], e, e[:, -1:]], axis=1)
    V = np.trapezoid(depth + es, xs, axis=1)
    if layer_left is not None:
        V -= np.mean(np.asarray(layer_left, float), axis=1) * (depth + es[:, 0])
    if layer_right is not None:
        V += np.mean(np.asarray(layer_right, float), axis=1) * (depth + es[:, -1])
    return V


def stability_analysis(res: Results, scene: dict) -> dict:
    """Blow-up, particle loss and fluid volume of a long coupled run (issue 6, Show).

    The fluid volume criterion (< 1 %) is on the SPH's own count, ``/zones/<z>/fluid_volume``
    (Σ m/ρ of the fluid particles between the layer stacks, written every step), averaged over
    each period (running mean over one period) and compared with its first period's mean:
    it drops if a particle is lost or gets past a layer, and moves with the mean density.
    The surface-based estimate :func:`zone_volume` (∫ (d + η_SPH) dx plus the layers' strips)
    is reported beside it (``surface_volume_rel_max``): it over-counts the strips (the mean
    displacement of the whole stack, layers above the water included) and carries the gauge's
    ±0.1 dp, so it is a cross-check, not the criterion.  Runs written before the particle
    volume was recorded fall back to the surface estimate."""
    z = scene["zones"][0]
    zd = res.zones.get(z["name"])
    T = float(scene["wave"]["period"])
    d = float(scene["flume"]["depth"])
    H = float(scene["wave"]["height"])
    out: dict[str, Any] = dict(status=res.status, duration=float(scene["run"]["duration"]), periods=None)
    if zd is None or "eta_sph" not in zd or zd["time"].size < 2:
        out["ok"] = False
        out["why"] = "no zone record"
        return out
    t = zd["time"]
    e = zd["eta_sph"]
    out["periods"] = float(t[-1] / T)
    out["t_end"] = float(t[-1])
    x0, x1 = float(z["x"][0]), float(z["x"][1])
    Lr = float(z.get("relaxation", 0.5) or 0.0)
    inner = (zd["x"] >= x0 + Lr) & (zd["x"] <= x1 - Lr)   # outside the relaxation lengths (eq. 5)
    out["finite"] = bool(np.all(np.isfinite(e[:, inner])))
    out["max_abs_eta_over_H"] = float(np.nanmax(np.abs(e[:, inner])) / H)
    out["max_abs_eta_edges_over_H"] = float(np.nanmax(np.abs(e)) / H)
    ff_ok = bool(res.geta.size == 0 or np.all(np.isfinite(res.geta)))
    out["farfield_finite"] = ff_ok
    out["farfield_max_abs_eta_over_H"] = float(np.nanmax(np.abs(res.geta)) / H) if res.geta.size else None
    lost = zd.get("lost_particles")
    out["lost_particles_end"] = int(np.asarray(lost)[-1]) if lost is not None and np.asarray(lost).size else None
    parts = zd.get("particles")
    out["particles_constant"] = bool(np.all(np.asarray(parts) == np.asarray(parts)[0])) if parts is not None and np.asarray(parts).size else None
    # columns where the gauge finds no surface (NaN, at the layer faces) take their
    # neighbour's value; the gauge's bias next to the layers is the same at rest, so the
    # volume is compared with its own mean over the first period (the zone at rest: the
    # wave reaches it only after ramp + travel), not with the nominal (x1 − x0)·d
    ef = np.array(e, float)
    for j in range(ef.shape[1]):
        bad = ~np.isfinite(ef[:, j])
        if bad.any():
            k = j + 1 if j + 1 < ef.shape[1] else j - 1
            ef[bad, j] = ef[bad, k]
    V = zone_volume(zd["x"], np.nan_to_num(ef, nan=0.0), d, x0, x1, zd.get("layer_left"), zd.get("layer_right"))
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(T / dt)))
    V0 = float(np.mean(V[:n]))
    out["volume_nominal_rel"] = V0 / ((x1 - x0) * d) - 1.0
    Vm = np.convolve(V, np.ones(n) / n, mode="valid")
    rel = (Vm - V0) / V0
    out["surface_volume_rel_max"] = float(np.max(np.abs(rel)))
    out["surface_volume_rel_end"] = float(rel[-1])
    out["volume_measure"] = "surface"
    fv = np.asarray(zd.get("fluid_volume", []), float)[: t.size]
    if fv.size >= n and np.all(np.isfinite(fv)) and fv[0] > 0:
        P0 = float(np.mean(fv[:n]))
        out["particle_volume_nominal_rel"] = P0 / ((x1 - x0) * d) - 1.0
        rel = (np.convolve(fv, np.ones(n) / n, mode="valid") - P0) / P0
        out["volume_measure"] = "particles"
    out["volume_rel_max"] = float(np.max(np.abs(rel)))
    out["volume_rel_end"] = float(rel[-1])
    out["volume_rel_series_every_period"] = rel[::n].tolist()
    ok = (res.status.startswith("complete") and out["finite"] and ff_ok and out["max_abs_eta_over_H"] < 2.0
          and (out["lost_particles_end"] in (0, None)) and out["volume_rel_max"] < 0.01)
    out["ok"] = bool(ok)
    return out
