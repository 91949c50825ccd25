"""The validation campaign's cases and presets: the paper's Table II waves and Table III figures, the
reference theory of each wave, the scene overrides of each preset (quick, fine, paper), and the scene of
a case at a preset with the reflection gauges added (:func:`preset_scene`).
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from . import EXPERIMENT_CASES as _EXPERIMENTS

__all__ = ["SCENES", "WAVE_CASES", "ALL_CASES", "EXPERIMENT_CASES", "TABLE_II", "PAPER_TABLE_III",
           "REFERENCE_THEORY", "SHIPPED", "PRESETS", "NOTES", "WEC_DURATION_S", "FINE_DP",
           "reflection_gauges", "wave_of", "preset_scene"]

SCENES = Path(str(resources.files("wavecouple.scenes")))   # the shipped scenes, installed with the package

WAVE_CASES = ("I", "II", "III", "IV")
ALL_CASES = WAVE_CASES + ("WEC",)
# against laboratory measurements: the case modules of wavecouple.services.validation
EXPERIMENT_CASES = tuple(_EXPERIMENTS)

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
# with the SPH measured then, plus 2.3x that for the WEC's stand-alone flume) does not fit CI.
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


def wave_of(scene_dict: dict, theory: str | None = None):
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
        wave = wave_of(data)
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
