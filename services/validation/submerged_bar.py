"""Case BAR: regular waves over a submerged bar, the far field against the laboratory.

The experiment is Beji & Battjes (1993, *Experimental investigation of wave propagation over a
bar*, Coastal Eng. 19, 151–162), case A, and its repeat at twice the scale in the Delft flume
(Luth, Klopman & Kitou 1994; Dingemans 1994, Delft Hydraulics memo H1684, condition A).  At
Beji & Battjes' scale: 0.40 m deep, a 1:20 slope from x = 6 m to 12 m up to a crest 0.10 m deep
until 14 m, a 1:10 slope down to 0.40 m at 17 m; a regular wave H = 2 cm, T = 2.02 s.  Over the
crest the wave steepens and sheds free higher harmonics that travel on behind the bar: the
test of a wave model's nonlinearity and dispersion together.

Measured references (``data/``, provenance in ``data/README.md``):

* ``dingemans1994_condition_a.csv``: the Delft records (20 Hz, 60 s, six gauges), Froude-scaled
  to Beji & Battjes' flume: x → (x − 11.01)/2 + 6 m, η/2, t/√2;
* ``beji_battjes1993_case_a_digitised_{funwave,basilisk}.csv``: two independent digitisations of
  Beji & Battjes' published case-A records (about two periods at ten and eight gauges).

At each gauge the first three harmonic amplitudes are fitted to each source's record at the wave
period (wavecouple.services.waves.sea_state.harmonics); the reference is the mean over the sources and
their spread is the experiment's scatter.  The model is the shipped far-field scene
(``scenes/bar_farfield.toml``), run alone, its harmonics over its last five periods.
"""
from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np

from wavecouple.services.waves.sea_state import harmonics

from . import DATA

__all__ = ["PERIOD", "GAUGES", "measured_harmonics", "model_harmonics", "compare", "run_case", "render",
           "HOLDS_TO", "TOLERANCE_M"]

PERIOD = 2.02                      # s, case A
GAUGES = (10.5, 12.5, 13.5, 14.5, 15.7, 17.3, 19.0, 21.0)   # m, Beji & Battjes' stations on and behind the bar
N_HARMONICS = 3
DELFT_X = (3.04, 9.44, 20.04, 26.04, 30.44, 37.04)   # m, the Delft gauges (bar foot at 11.01 m)
DELFT_SCALE = 2.0                  # length scale of the Delft repeat
DELFT_WINDOW_PERIODS = 10          # the records' last ten periods: steady at every gauge
MODEL_WINDOW_PERIODS = 5
# The inviscid far field is held to the experiment up to this gauge, on the bar and 0.3 m behind
# its foot: further on the free harmonics shed over the crest travel on in 0.4 m of water, and
# the measured second and third harmonics fall below the model's by 0.3–0.8 mm at 19–21 m (the
# laboratory's friction; VALIDATION.md, BAR).
HOLDS_TO = 17.3                    # m
# |model − measured| allowed per harmonic (m) at x ≤ HOLDS_TO: the largest spread between the
# measured sources at those gauges (0.94 mm, the second harmonic at 15.7 m) plus the model's own
# change from the quick to the fine resolution (≤ 0.13 mm), 12 % of the incident amplitude.
TOLERANCE_M = 1.2e-3

PRESETS = {"quick": [], "fine": ["farfield.dx=0.025", "farfield.dt=0.0125", "farfield.levels=12"],
           "paper": ["farfield.dx=0.025", "farfield.dt=0.0125", "farfield.levels=12"]}


def _to_bb(x_delft: float) -> float:
    return (x_delft - 11.01) / DELFT_SCALE + 6.0


def measured_harmonics(data_dir: Path = DATA) -> dict[float, dict[str, np.ndarray]]:
    """x (m, Beji & Battjes' scale) → source name → (A1, A2, A3) (m), from every measured record
    (module docstring): the Delft records Froude-scaled, and the two digitisations."""
    out: dict[float, dict[str, np.ndarray]] = {}
    d = np.genfromtxt(Path(data_dir) / "dingemans1994_condition_a.csv", delimiter=",", names=True)
    t = d["time"] / math.sqrt(DELFT_SCALE)
    te = float(t[-1])
    for j, xd in enumerate(DELFT_X):
        eta = (d[f"x{j + 1}"] - 0.80) / DELFT_SCALE     # the file's datum: 0.80 m of water
        h = harmonics(t, eta, PERIOD, n=N_HARMONICS, window=(te - DELFT_WINDOW_PERIODS * PERIOD, te))
        out.setdefault(round(_to_bb(xd), 1), {})["Delft records"] = h["amp"]
    for name in ("funwave", "basilisk"):
        b = np.genfromtxt(Path(data_dir) / f"beji_battjes1993_case_a_digitised_{name}.csv", delimiter=",",
                          names=True)
        for x in np.unique(b["x_m"]):
            m = b["x_m"] == x
            h = harmonics(b["t_s"][m], b["eta_m"][m], PERIOD, n=N_HARMONICS)
            out.setdefault(round(float(x), 1), {})[f"digitised ({name})"] = h["amp"]
    return out


def model_harmonics(t, eta, gauges) -> dict[float, np.ndarray]:
    """x → (A1, A2, A3) (m) of the model's gauge records ``eta`` (nt, ng) at times ``t`` (s) over
    their last five periods."""
    t = np.asarray(t, float)
    te = float(t[-1])
    win = (te - MODEL_WINDOW_PERIODS * PERIOD, te)
    return {round(float(x), 1): harmonics(t, np.asarray(eta)[:, j], PERIOD, n=N_HARMONICS, window=win)["amp"]
            for j, x in enumerate(gauges)}


def compare(model: dict[float, np.ndarray], measured: dict[float, dict[str, np.ndarray]]) -> list[dict]:
    """One row per gauge of :data:`GAUGES` that both have: model, measured mean and spread (m) per
    harmonic, and whether the gauge is within :data:`HOLDS_TO` and every harmonic within
    :data:`TOLERANCE_M`."""
    rows = []
    for x in GAUGES:
        if x not in model or x not in measured:
            continue
        src = np.array(list(measured[x].values()))
        mean = src.mean(axis=0)
        spread = src.max(axis=0) - src.min(axis=0) if len(src) > 1 else np.full(N_HARMONICS, np.nan)
        err = model[x] - mean
        rows.append(dict(x=x, model=model[x].tolist(), measured=mean.tolist(), spread=spread.tolist(),
                         sources=sorted(measured[x]), error=err.tolist(), holds=x <= HOLDS_TO + 1e-9,
                         within=bool(np.all(np.abs(err) <= TOLERANCE_M))))
    return rows


def bar_scene(preset: str = "quick", extra: list[str] | None = None):
    """The shipped scene at the preset's resolution (``extra``: more ``key=value`` overrides)."""
    from wavecouple.schemas.scene import load_scene
    from .presets import SCENES

    if preset not in PRESETS:
        raise ValueError(f"BAR: unknown preset {preset!r}; one of {', '.join(PRESETS)}")
    scene, _ = load_scene(SCENES / "bar_farfield.toml", PRESETS[preset] + list(extra or []))
    return scene


def run_case(preset: str, out_dir: Path, extra: list[str] | None = None,
             log=logging.getLogger("wavecouple.validation").info, reuse: bool = False) -> dict:
    """Run the far field over the bar at the preset's resolution and compare (module docstring)."""
    from wavecouple.services.broker.reading import open_results

    from .campaign import run_farfield_inprocess

    scene = bar_scene(preset, extra)
    out = Path(out_dir) / "BAR"
    log(f"case BAR ({preset}): {scene.name}, dx {scene.farfield.dx:g} m, {scene.farfield.levels} levels")
    rc, wall, why = run_farfield_inprocess(scene, out, log, reuse=reuse)
    res = dict(case="BAR", preset=preset, scene_file="bar_farfield.toml", overrides=PRESETS[preset] + list(extra or []),
               wall_s=wall, status="complete" if rc == 0 else f"failed: {why}", ok=False)
    if rc != 0:
        return res
    r = open_results(out / "results.h5")
    rows = compare(model_harmonics(r.gauge_time, r.gauge_eta, r.gauge_x), measured_harmonics())
    held = [row for row in rows if row["holds"]]
    res.update(rows=rows, ok=bool(held) and all(row["within"] for row in held),
               farfield_path=r.farfield_path)
    (out / "bar.json").write_text(json.dumps(res, indent=1))
    return res


def render(res: dict) -> list[str]:
    """The case's section of validation.md."""
    L = ["## BAR: waves over a submerged bar against the laboratory (Beji & Battjes 1993, case A)", "",
         "The far field alone (scenes/bar_farfield.toml) against the measured first three harmonic amplitudes "
         "(mm) at the gauges on and behind the bar: the mean of the sources measured there (the Delft repeat's "
         "records at twice the scale, Froude-scaled; two digitisations of Beji & Battjes' records; "
         "services/validation/data/README.md) and their spread. "
         f"The comparison holds to x = {HOLDS_TO:g} m (see the module's docstring), each harmonic within "
         f"{TOLERANCE_M * 1e3:.1f} mm.", "",
         f"Status: {res.get('status')}; wall {res.get('wall_s', float('nan')):.0f} s; overrides "
         f"{' '.join(res.get('overrides', [])) or '–'}.", "",
         "| x (m) | A1 model | A1 measured (spread) | A2 model | A2 measured (spread) | A3 model | A3 measured (spread) "
         "| sources | within |", "|---|---|---|---|---|---|---|---|---|"]
    for r in res.get("rows", []):
        cells = [f"{r['x']:g}"]
        for j in range(N_HARMONICS):
            sp = r["spread"][j]
            cells += [f"{1e3 * r['model'][j]:.2f}",
                      f"{1e3 * r['measured'][j]:.2f}" + (f" ({1e3 * sp:.2f})" if np.isfinite(sp) else "")]
        cells += [str(len(r["sources"])), ("yes" if r["within"] else "no") + ("" if r["holds"] else " (behind)")]
        L.append("| " + " | ".join(cells) + " |")
    return L
