"""FLOAT: a floating ship section in beam-sea regular waves against the laboratory (``wavecouple validate
--cases FLOAT``).

The experiment: Sundsdal, Greco, Hanssen & Lugni (2025), the NTNU 2D Lewis-form section (beam 0.40 m, draft
0.20 m, depth of section 0.256 m, bilge radius 0.0512 m, KG 0.106 m, roll radius of gyration 0.144 m, GM
0.0629 m) 7.0 m from a flap wavemaker in 1.0 m of water, H = 0.024 m; sway restrained at the centre of mass,
free in heave and roll (their scenario C, runs 6PPH), repeated runs at 1.210 and 1.072 s; the calibration
waves without the model (runs 1PPH).  The records used are in ``data/sundsdal2025_runs.csv`` (``data/README.md``).

The model: ``scenes/floating_section.toml`` (the recommended resolution; ``_quick``: CI-sized), coupled two-way
(far field + an SPH zone round the body, dof heave and pitch), one run per wave period, and the same scene's far
field alone (the wave without the body).

Definitions, the same for model and experiment:

* **window**: whole periods after the incident wave's front reaches the body at the linear group velocity, plus
  the ramp, plus a settling time (the tank: the front leaves the flap at its start, ramp 5 periods, settling
  ``START_PERIODS``, the authors' own window, to their reflection time, the beach's reflection back at the
  body, 12 m of travel at c_g after the front; the model: the front leaves the generation zone's effective source,
  ramp 3 periods, settling ``MODEL_SETTLE_PERIODS``, the last whole periods of the record);
* **incident amplitude** a_I: the first-harmonic amplitude of the wave at the body's place *without the body*,
  over the window: the tank's from its calibration runs (1PPH, every repetition), the mean of the probes 1.5 m
  either side (WP_4 at 5.50 m and WP_6 at 8.50 m, each window shifted by 1.5 m / c_g); the model's from its
  far-field-alone run's gauge at the body;
* **response**: the first-harmonic amplitude of heave (m) and roll (rad) over the window (least squares of a
  mean, a linear drift, cos ωt and sin ωt); the RAO is response / a_I (m/m, rad/m);
* **phase**: of heave and roll against the incident wave's crest at the body, for the model and linear theory
  (the tank's, from its flap signal and the calibration runs' lag from the flap to 7 m, is kept in the result
  but not compared: its camera clock is "slightly out of phase" with the other sensors, and its repetitions
  differ by 20° and more).

Beside them: linear potential flow for the same section (services/waves/floating.py, the same KG, radius of
gyration, bilge radius and dof), the coupled run's reflection upstream and transmission downstream of the
zone (its far-field gauges against the far field alone), and the wave 1.5 m up and downstream of the body, where
the tank's probes stood, against theirs.
"""
from __future__ import annotations

import csv
import json
import logging
import math
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from wavecouple import scenes

from . import DATA

CASE = "FLOAT"
SCENES = {"quick": scenes.path("floating_section_quick"), "fine": scenes.path("floating_section"),
          "paper": scenes.path("floating_section")}
# the periods run per preset (s): the CI-sized one near the heave resonance; the recommended one also both sides
PERIODS = {"quick": (1.158,), "fine": (1.072, 1.158, 1.210), "paper": (1.072, 1.158, 1.210)}
# per period: the tank's period index, its sway-restrained runs (6PPH) and its calibration runs (1PPH), height 1
TANK = {1.210: dict(index="04", runs=("6041_1", "6041_2"), calibration=("1041", "1041_1")),
        1.158: dict(index="06", runs=("6061_1",), calibration=("1061", "1061_1")),
        1.072: dict(index="08", runs=("6081_1", "6081_2"), calibration=("1081_1",))}
TANK_RUNS_FREE = {1.158: ("3061_1", "3061_2")}   # free in sway on soft springs (3PPH): shown, not modelled
TANK_BODY_X = 7.0          # m from the flap
TANK_PROBES = (5.5, 8.5)   # WP_4, WP_6 (m from the flap)
_PROBES = (("WP_4", TANK_PROBES[0]), ("WP_6", TANK_PROBES[1]))
TANK_RAMP_PERIODS = 5.0
TANK_REFLECTION_TRAVEL = 12.0   # m at c_g after the front: the authors' reflection time (their table)
DEPTH = 1.0
START_PERIODS = 2.0        # periods of settling after the ramp, before the window
MODEL_RAMP_PERIODS = 3.0
MODEL_SETTLE_PERIODS = 6.0   # the roll near its resonance (1.21 s) still grew 4 % over a window after 3 (measured)
MODEL_WINDOW_PERIODS = 4
# the tolerances the case reports against (the test's own, justified in tests/validation/test_floating_section.py)
HEAVE_TOL, ROLL_TOL = 0.10, 0.15


# --------------------------------------------------------------------------- analysis helpers


def first_harmonic(t, y, period: float, window, trend: bool = True) -> dict:
    """Least-squares fit of y ≈ c0 + c1 (t − t̄) + a cos(ω t − φ) over ``window`` (whole periods best), ω = 2π/T;
    without ``trend`` no c1 (over a single period it is not separable from the sine).
    Returns amp (a, y's units), phase (φ, rad: the first maximum is at t = φ/ω), mean (c0), n (samples)."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    m = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9) & np.isfinite(y)
    if m.sum() < 8:
        raise ValueError(f"first_harmonic: {int(m.sum())} samples in the window {window[0]:.3g}–{window[1]:.3g} s "
                         f"(record {t[0]:.3g}–{t[-1]:.3g} s): too short")
    tt = t[m]
    w = 2 * math.pi / period
    cols = [np.ones(tt.size)] + ([tt - tt.mean()] if trend else []) + [np.cos(w * tt), np.sin(w * tt)]
    c = np.linalg.lstsq(np.column_stack(cols), y[m], rcond=None)[0]
    return dict(amp=float(math.hypot(c[-2], c[-1])), phase=float(math.atan2(c[-1], c[-2])), mean=float(c[0]),
                n=int(m.sum()))


def settling(t, y, period: float, window) -> float:
    """How far ``y``'s first harmonic still moves over ``window``: (max − min) / mean of its amplitude fitted per
    whole period (dimensionless; 0 for a steady oscillation)."""
    n = int(round((window[1] - window[0]) / period))
    amps = [first_harmonic(t, y, period, (window[0] + i * period, window[0] + (i + 1) * period), trend=False)["amp"]
            for i in range(n)]
    return float(np.ptp(amps) / np.mean(amps)) if n > 1 else 0.0


def _cg(period: float) -> float:
    from wavecouple.services.broker.accuracy import group_velocity
    return float(group_velocity(period, DEPTH))


def _wrap(a: float) -> float:
    return float((a + math.pi) % (2 * math.pi) - math.pi)


# --------------------------------------------------------------------------- the experiment


def load_tank_runs(path: Path | None = None) -> dict[str, dict[str, np.ndarray]]:
    """The derived tank records (``data/sundsdal2025_runs.csv``): run -> {t (s from the flap's start),
    WM_Position, WP_4, WP_6, Sway, Heave (m), Roll (rad)} (NaN where a run has no such column)."""
    path = Path(path or DATA / "sundsdal2025_runs.csv")
    rows: dict[str, list[list[float]]] = {}
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        hdr = next(r)
        for row in r:
            rows.setdefault(row[0], []).append([float(v) if v else math.nan for v in row[1:]])
    names = ["t"] + [h.rsplit("_", 1)[0] for h in hdr[2:]]
    return {run: {n: np.asarray(v)[:, i] for i, n in enumerate(names)} for run, v in rows.items()}


def tank_window(period: float, x: float = TANK_BODY_X) -> tuple[float, float]:
    """The tank's steady window at ``x`` (s from the flap's start): the front at c_g + the ramp + START_PERIODS,
    to the reflection time; whole periods."""
    cg = _cg(period)
    t0 = x / cg + (TANK_RAMP_PERIODS + START_PERIODS) * period
    t1 = x / cg + TANK_REFLECTION_TRAVEL / cg
    n = int(math.floor((t1 - t0) / period + 1e-9))
    if n < 2:
        raise ValueError(f"tank window at T = {period} s holds {n} period(s)")
    return t0, t0 + n * period


def tank_rao(period: float, runs=None, tank=None) -> dict:
    """The tank's incident amplitude, heave and roll RAOs at ``period`` (see the module doc), per run and their
    mean and spread.  ``runs``: the model runs (default the sway-restrained ones of :data:`TANK`)."""
    if period not in TANK:
        raise ValueError(f"no tank runs at T = {period} s: choose one of {sorted(TANK)}")
    tank = tank or load_tank_runs()
    spec = TANK[period]
    runs = tuple(runs or spec["runs"])
    w = 2 * math.pi / period
    win = tank_window(period)
    # incident wave at the body's place, without the body; and its phase lag from the flap's stroke
    inc, lag, cal = [], [], []
    for run in spec["calibration"]:
        d = tank[run]
        fits = [_probe_fit(d, p, x, period, win) for p, x in _PROBES]
        cal.append([f["amp"] for f in fits])
        inc.append(0.5 * (fits[0]["amp"] + fits[1]["amp"]))
        # the wave at 7 m midway: phases averaged (the probes' own phases, each in its own window: same ω t)
        ph7 = math.atan2(sum(math.sin(f["phase"]) for f in fits), sum(math.cos(f["phase"]) for f in fits))
        wm = first_harmonic(d["t"], d["WM_Position"], period, win)
        lag.append(_wrap(ph7 - wm["phase"]))
    a_i = float(np.mean(inc))
    lag_mean = math.atan2(np.mean(np.sin(lag)), np.mean(np.cos(lag)))
    per = []
    for run in runs:
        d = tank[run]
        h = first_harmonic(d["t"], d["Heave"], period, win)
        r = first_harmonic(d["t"], d["Roll"], period, win)
        wm = first_harmonic(d["t"], d["WM_Position"], period, win)
        ph_inc = wm["phase"] + lag_mean   # the incident crest at the body: t = ph_inc / ω
        per.append(dict(run=run, heave=h["amp"] / a_i, roll=r["amp"] / a_i, heave_amp=h["amp"], roll_amp=r["amp"],
                        heave_settling=settling(d["t"], d["Heave"], period, win),
                        roll_settling=settling(d["t"], d["Roll"], period, win),
                        heave_phase_deg=math.degrees(_wrap(h["phase"] - ph_inc)),
                        roll_phase_deg=math.degrees(_wrap(r["phase"] - ph_inc)), incident_phase=ph_inc))
    heave = np.array([p["heave"] for p in per])
    roll = np.array([p["roll"] for p in per])
    inc_a = np.asarray(inc)
    probes = tank_probes(period, runs, tank, calibration=np.mean(cal, axis=0))
    return dict(period=period, window=list(win), incident=a_i, incident_runs=list(map(float, inc)),
                incident_spread=float(np.ptp(inc_a) / a_i) if inc_a.size > 1 else None,
                heave=float(heave.mean()), roll=float(roll.mean()),
                heave_spread=float(np.ptp(heave) / heave.mean()) if heave.size > 1 else None,
                roll_spread=float(np.ptp(roll) / roll.mean()) if roll.size > 1 else None,
                runs=per, k=_k(period), omega=w, probes=probes)


def _probe_fit(d: dict, probe: str, x: float, period: float, win) -> dict:
    """The first harmonic of a tank run's probe at ``x`` (m from the flap) over the body's window ``win``
    shifted by the probe's distance from the body / c_g."""
    shift = (x - TANK_BODY_X) / _cg(period)
    return first_harmonic(d["t"], d[probe], period, (win[0] + shift, win[1] + shift))


def tank_probes(period: float, runs, tank, calibration=None) -> dict:
    """The wave the tank's probes 1.5 m either side of the model saw with it (WP_4 upstream, WP_6 downstream),
    each over its own amplitude in the calibration runs (``calibration``: those two amplitudes, when known):
    {"up": mean, "down": mean, "runs": {run: (up, down)}}."""
    win = tank_window(period)
    if calibration is None:
        calibration = np.mean([[_probe_fit(tank[r], p, x, period, win)["amp"] for p, x in _PROBES]
                               for r in TANK[period]["calibration"]], axis=0)
    per = {run: tuple(_probe_fit(tank[run], p, x, period, win)["amp"] / float(c)
                      for (p, x), c in zip(_PROBES, calibration)) for run in runs}
    return dict(up=float(np.mean([v[0] for v in per.values()])), down=float(np.mean([v[1] for v in per.values()])),
                runs=per, x=[x - TANK_BODY_X for _p, x in _PROBES])


def _k(period: float) -> float:
    from wavecouple.services.waves.linear import solve_dispersion
    return float(solve_dispersion(2 * math.pi / period, DEPTH))


def aligned_series(t, y, period: float, window, scale: float) -> dict:
    """(y − its mean) / ``scale`` over ``window`` against x = (t − t_max) / T, t_max the window's first maximum of the
    first harmonic:
    records aligned on their own phase, to compare amplitude and shape (the tank's camera clock makes its phases
    unreliable)."""
    t = np.asarray(t, float)
    f = first_harmonic(t, y, period, window)
    m = (t >= window[0]) & (t <= window[1])
    x = (t[m] - f["phase"] / (2 * math.pi / period)) / period
    x -= math.ceil(x[0] - 1e-9)    # 0 at the window's first maximum
    return dict(x=x.tolist(), y=((np.asarray(y, float)[m] - f["mean"]) / scale).tolist())


def tank_series(period: float, run: str, tank=None) -> dict:
    """A tank run's heave / a_I and roll / a_I over the window, each aligned on its own phase (aligned_series)."""
    tank = tank or load_tank_runs()
    r = tank_rao(period, tank=tank, runs=(run,))
    d = tank[run]
    return {q: aligned_series(d["t"], d[c], period, r["window"], r["incident"]) for q, c in (("heave", "Heave"), ("roll", "Roll"))}


# --------------------------------------------------------------------------- the model


def linear_reference(body: dict, period: float, depth: float = DEPTH) -> dict:
    """Linear potential flow (services/waves/floating.py) for the scene's body: heave and roll RAOs (m/m, rad/m)
    and phases against the incident crest at the body, natural periods, radiation damping ratios, and the moving
    body's |R|, |T|; with the body's own linear dampers (``linear_damping``: the rig's) beside the radiation's."""
    from wavecouple.services.waves.floating import Section, motion_response, natural_period_dof

    sec = Section(shape=str(body["shape"]), width=float(body["width"]), draft=float(body["draft"]),
                  bilge_radius=float(body.get("bilge_radius") or 0.0))
    kw = dict(mass=body.get("mass"), kg=body.get("kg"), radius_of_gyration=body.get("radius_of_gyration"))
    dofs = tuple(d for d in ("surge", "heave", "pitch") if d in body.get("dof", ["heave"]))
    r = motion_response(sec, omega=2 * math.pi / period, depth=depth, dofs=dofs, **kw)
    extra = {d: float(v) for d, v in (body.get("linear_damping") or {}).items() if d in dofs}
    x = r.rao(extra)
    out = dict(period=period, dofs=list(dofs), panels=r.panels, gm=r.gm, R=abs(r.reflection(extra)),
               T=abs(r.transmission(extra)), linear_damping=extra)
    for d, name in (("heave", "heave"), ("pitch", "roll"), ("surge", "sway")):
        if d in dofs:
            v = x[dofs.index(d)]
            # e^{−iωt} convention: ξ = Re{X e^{−iωt}} = |X| cos(ωt − arg X); the incident crest at x = 0 is at t = 0
            out[name] = float(abs(v))
            out[f"{name}_phase_deg"] = math.degrees(_wrap(float(np.angle(v))))
            if d in ("heave", "pitch"):
                tn, zeta = natural_period_dof(sec, d, depth=depth, **kw)
                out[f"T_n_{name}"], out[f"zeta_rad_{name}"] = tn, zeta
    return out


def scene_data(preset: str, period: float, extra: list[str] | None = None) -> tuple[dict, str]:
    """The scene dict of ``preset`` at ``period``: the ramp MODEL_RAMP_PERIODS periods, the record long enough for
    MODEL_WINDOW_PERIODS whole periods after the front, the ramp and MODEL_SETTLE_PERIODS, the reflection gauges
    and the gauge at the body added; ``extra``: further "key=value" overrides (as --set)."""
    from wavecouple.schemas.scene import apply_overrides, parse_set, read_scene_dict
    from wavecouple.services.broker.accuracy import effective_source

    from .presets import reflection_gauges

    if preset not in SCENES:
        raise ValueError(f"unknown preset {preset!r}: expected one of {', '.join(SCENES)}")
    path = SCENES[preset]
    data = read_scene_dict(path)
    moved = apply_overrides(data, parse_set(list(extra or [])))  # the body's place after the caller's overrides
    xb = float(moved["zones"][0]["bodies"][0]["x"])
    travel = (xb - effective_source(moved)) / _cg(period)
    dur = travel + (MODEL_RAMP_PERIODS + MODEL_SETTLE_PERIODS + MODEL_WINDOW_PERIODS) * period
    ovr = [f"wave.period={period:g}", f"wave.ramp={MODEL_RAMP_PERIODS * period:.4f}",
           f"run.duration={math.ceil(dur / 0.5) * 0.5:g}"]
    data = apply_overrides(data, parse_set(ovr + list(extra or [])))
    z = data["zones"][0]
    zx = (float(z["x"][0]), float(z["x"][1]))
    from wavecouple.services.waves.linear import solve_dispersion
    L = 2 * math.pi / float(solve_dispersion(2 * math.pi / float(data["wave"]["period"]), float(data["flume"]["depth"])))
    up, down = reflection_gauges(L, zx)
    gen, absn = data["farfield"].get("generation"), data["farfield"].get("absorption")
    up = [g for g in up if gen is None or g > float(gen[0])]
    down = [g for g in down if absn is None or g < float(absn[0])]
    data["run"]["gauges"] = sorted(set(float(v) for v in data["run"].get("gauges", [])) | set(up) | set(down) | {xb})
    return data, str(path)


def model_window(data: dict, t_end: float) -> tuple[float, float]:
    """The model's window (s): the last whole periods of the record after the front's arrival at the body (from
    the generation zone's effective source at c_g) + the ramp + MODEL_SETTLE_PERIODS; at least two."""
    from wavecouple.services.broker.accuracy import effective_source

    T = float(data["wave"]["period"])
    xb = float(data["zones"][0]["bodies"][0]["x"])
    t0 = (xb - effective_source(data)) / _cg(T) + float(data["wave"].get("ramp", 0.0)) + MODEL_SETTLE_PERIODS * T
    n = int(math.floor((t_end - t0) / T + 1e-6))
    if n < 2:
        raise ValueError(f"model window: the record ends at {t_end:.3g} s, {n} whole period(s) after {t0:.3g} s")
    return t_end - n * T, t_end


def _gauge(res, x: float) -> int:
    return int(np.argmin(np.abs(np.asarray(res.gauge_x) - x)))


def analyse_period(data: dict, coupled, alone, tank=None) -> dict:
    """Model against tank and linear theory at one period, from the coupled run's and the far-field-alone run's
    results (:class:`wavecouple.services.broker.reading.RunData`)."""
    from .analysis import reflection_analysis

    T = float(data["wave"]["period"])
    zone = data["zones"][0]
    body = zone["bodies"][0]
    xb = float(body["x"])
    zd = coupled.zones.get(zone["name"])
    if zd is None or not zd.bodies:
        raise ValueError(f"the coupled run has no body record (status {coupled.status})")
    pos = next(iter(zd.bodies.values()))
    tb = zd.time[:pos.shape[0]]
    pos = pos[:tb.size]
    win = model_window(data, float(tb[-1]))
    ia = _gauge(alone, xb)
    inc = first_harmonic(alone.gauge_time, alone.gauge_eta[:, ia], T, win)
    a_i = inc["amp"]
    h = first_harmonic(tb, pos[:, 1], T, win)
    r = first_harmonic(tb, pos[:, 2], T, win)
    out: dict[str, Any] = dict(period=T, window=list(win), incident=a_i, heave=h["amp"] / a_i, roll=r["amp"] / a_i,
                               heave_amp=h["amp"], roll_amp=r["amp"],
                               heave_phase_deg=math.degrees(_wrap(h["phase"] - inc["phase"])),
                               roll_phase_deg=math.degrees(_wrap(r["phase"] - inc["phase"])),
                               n_periods=int(round((win[1] - win[0]) / T)),
                               heave_settling=settling(tb, pos[:, 1], T, win), roll_settling=settling(tb, pos[:, 2], T, win),
                               sway_range=float(np.ptp(pos[:, 0])), heave_mean=h["mean"])
    # time series for the figure, each aligned on its own phase
    out["heave_series"] = aligned_series(tb, pos[:, 1], T, win, a_i)
    out["roll_series"] = aligned_series(tb, pos[:, 2], T, win, a_i)
    # the zone's reflection upstream (3-gauge separation, against the far field alone) and transmission
    zx = (float(zone["x"][0]), float(zone["x"][1]))
    gen = data["farfield"].get("generation")
    up = [x for x in coupled.gauge_x if x < zx[0] and (gen is None or x > float(gen[0]))][-3:]
    if len(up) == 3:
        try:
            iu = [_gauge(coupled, x) for x in up]
            rr = reflection_analysis(coupled.gauge_time, coupled.gauge_eta[:, iu], np.asarray(up), DEPTH, T, win[0],
                                     eta_ref=alone.gauge_eta[:, iu], t_ref=alone.gauge_time)
            out.update(Kr=rr["Kr"], Kr_alone=rr.get("Kr_ref"), incident_upstream=rr["a_I"])
        except ValueError as e:
            out.setdefault("notes", []).append(f"reflection: {e}")
    # the wave the body meets inside the zone: incident and reflected in the SPH surface between the upstream
    # relaxation and the body (the body's reflection leaves the zone through the relaxation only in part; what
    # the relaxation sends back adds to the incident wave)
    xq, es = zd.x, zd.eta_sph
    if xq is not None and es is not None:
        rl = float(zone.get("velocity_relaxation") or 0.3 * (zx[1] - zx[0]))
        sel = np.flatnonzero((xq >= zx[0] + max(rl, float(zone.get("relaxation", 0.5))) + 0.05)
                             & (xq <= xb - 0.5 * float(body["width"]) - 0.25))
        if sel.size >= 3:
            sel = sel[np.linspace(0, sel.size - 1, min(sel.size, 6)).round().astype(int)]
            try:
                rs = reflection_analysis(zd.time[:es.shape[0]], es[:, sel], xq[sel], DEPTH, T, win[0])
                out.update(incident_sph=rs["a_I"] / a_i, Kr_sph=rs["Kr"], x_sph=[float(xq[sel[0]]), float(xq[sel[-1]])])
            except ValueError as e:
                out.setdefault("notes", []).append(f"SPH incident: {e}")
    down = [x for x in coupled.gauge_x if x > zx[1] + 0.25]
    if down:
        xd = down[0]
        wd = _downstream_window(win, xd - xb, T, float(coupled.gauge_time[-1]))
        ac = first_harmonic(coupled.gauge_time, coupled.gauge_eta[:, _gauge(coupled, xd)], T, wd)["amp"]
        aa = first_harmonic(alone.gauge_time, alone.gauge_eta[:, _gauge(alone, xd)], T, wd)["amp"]
        out.update(Kt=ac / aa, x_down=float(xd))
    try:
        probes = _model_probes(zd, T, win, xb, a_i)
    except ValueError as e:
        probes = None
        out.setdefault("notes", []).append(f"the wave at the tank's probes: {e}")
    if probes:
        out["probes"] = probes
    out["linear"] = linear_reference(body, T, float(data["flume"]["depth"]))
    try:
        out["tank"] = tank_rao(T, tank=tank)
    except ValueError as e:
        out.setdefault("notes", []).append(str(e))
    tk = out.get("tank")
    if tk:
        out["heave_err"] = out["heave"] / tk["heave"] - 1
        out["roll_err"] = out["roll"] / tk["roll"] - 1
        out["heave_ok"] = abs(out["heave_err"]) <= HEAVE_TOL
        out["roll_ok"] = abs(out["roll_err"]) <= ROLL_TOL
        out["tank_series"] = tank_series(T, tk["runs"][0]["run"], tank=tank)
    return out


def _downstream_window(win, dx: float, period: float, t_end: float) -> tuple[float, float]:
    """The body's window shifted ``dx`` (m) downstream at c_g, cut at the record's end ``t_end``, whole periods."""
    shift = dx / _cg(period)
    t1 = min(win[1] + shift, t_end)
    return t1 - math.floor((t1 - win[0] - shift) / period + 1e-6) * period, t1


def _model_probes(zd, period: float, win, xb: float, a_i: float) -> dict | None:
    """The wave at the tank's probes' distances from the body (:data:`TANK_PROBES`), in the zone's surface (the
    coupled solution), over a_I: upstream over the body's window, downstream over it shifted by the distance / c_g
    to the record's end; None where the zone does not reach both."""
    xq, eq = zd.x, zd.eta
    if xq is None or eq is None:
        return None
    xq = np.asarray(xq, float)
    t = zd.time[:eq.shape[0]]
    out = {}
    for name, dx in (("up", TANK_PROBES[0] - TANK_BODY_X), ("down", TANK_PROBES[1] - TANK_BODY_X)):
        i = int(np.argmin(np.abs(xq - (xb + dx))))
        if abs(xq[i] - (xb + dx)) > 0.05 or not np.isfinite(eq[:, i]).all():
            return None
        w = _downstream_window(win, dx, period, float(t[-1])) if dx > 0 else win
        out[name] = first_harmonic(t, eq[:, i], period, w)["amp"] / a_i
    out["x"] = [TANK_PROBES[0] - TANK_BODY_X, TANK_PROBES[1] - TANK_BODY_X]
    return out


# --------------------------------------------------------------------------- running


def run_case(preset: str, out_dir, extra: list[str] | None = None,
             log=logging.getLogger("wavecouple.validation").info, reuse: bool = False,
             periods: tuple[float, ...] | None = None) -> dict:
    """Run the case at ``preset`` (quick | fine | paper) into ``out_dir/FLOAT/T<period>/{coupled,alone}`` and
    compare with the tank (see the module doc), at the preset's periods or ``periods`` (s).  Returns
    dict(ok, periods: {T: analysis}, wall_s, ...)."""
    from wavecouple.schemas.scene import validate_scene
    from wavecouple.services.broker.reading import open_results

    from .campaign import run_case_scene, run_farfield_inprocess

    out_dir = Path(out_dir)
    cdir = out_dir / CASE
    cdir.mkdir(parents=True, exist_ok=True)
    res: dict[str, Any] = dict(case=CASE, preset=preset, scene_file=str(SCENES.get(preset)), periods={},
                               overrides=list(extra or []), wall_s=0.0, walls={})
    tank = load_tank_runs()
    ok = True
    for T in (PERIODS[preset] if periods is None else periods):
        key = f"{T:.3f}"
        pdir = cdir / f"T{key}"
        try:
            data, src = scene_data(preset, T, extra)
            scene, _ = validate_scene(data, src)
            alone_d = json.loads(json.dumps(data))
            alone_d["coupling"] = {**alone_d.get("coupling", {}), "mode": "none"}
            alone_d.pop("zones", None)
            alone_scene, _ = validate_scene(alone_d, src)
            log(f"case {CASE}: T = {T} s, {src} (dp {data['zones'][0]['dp']} m, {data['run']['duration']} s)")
            rc_a, wall_a, why_a = run_farfield_inprocess(alone_scene, pdir / "alone", log, reuse)
            rc_c, wall_c, why_c = run_case_scene(scene, pdir / "coupled", log, reuse)
            res["walls"][key] = dict(alone_s=wall_a, coupled_s=wall_c)
            res["wall_s"] += wall_a + wall_c
            if rc_a or rc_c:
                raise RuntimeError(f"run failed: far field alone rc {rc_a} {why_a}; coupled rc {rc_c} {why_c}")
            cpl = open_results(pdir / "coupled" / "results.h5")
            alone = open_results(pdir / "alone" / "results.h5")
            a = analyse_period(data, cpl, alone, tank=tank)
            za = getattr(cpl.zones.get(data["zones"][0]["name"]), "attrs", {})
            a.update(dp=float(data["zones"][0]["dp"]), duration=float(data["run"]["duration"]), wall_coupled_s=wall_c,
                     particles=za.get("particles"), substeps=za.get("substeps"), sph=data["zones"][0].get("sph", {}))
            res["periods"][key] = a
            log(f"  T {T} s: heave/a {a['heave']:.3f} (tank {a.get('tank', {}).get('heave', float('nan')):.3f}), "
                f"roll/a {a['roll']:.2f} rad/m (tank {a.get('tank', {}).get('roll', float('nan')):.2f}), {wall_c:.0f} s")
        except Exception as e:  # noqa: BLE001 - one period's failure is reported, the others go on
            ok = False
            res["periods"][key] = dict(error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc())
            log(f"  T {T} s failed: {e}")
    try:
        p = _figure(res, cdir / "floating_section.png")
        if p:
            res["figure"] = f"{CASE}/{p.name}"
    except Exception as e:  # noqa: BLE001
        res["figure_error"] = f"{type(e).__name__}: {e}"
    res["ok"] = ok and bool(res["periods"])
    (cdir / "result.json").write_text(json.dumps(_clean(res), indent=1))
    return res


def _clean(v):
    if isinstance(v, dict):
        return {str(k): _clean(u) for k, u in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(u) for u in v]
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _figure(res: dict, path: Path) -> Path | None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    per = [(k, v) for k, v in sorted(res["periods"].items()) if "heave_series" in v]
    if not per:
        return None
    fig = Figure(figsize=(4.2 * len(per), 6.0))
    FigureCanvasAgg(fig)
    ax = np.atleast_2d(fig.subplots(2, len(per), squeeze=False))
    for j, (k, v) in enumerate(per):
        for i, (q, unit) in enumerate((("heave", "m/m"), ("roll", "rad/m"))):
            a = ax[i, j]
            a.plot(v[f"{q}_series"]["x"], v[f"{q}_series"]["y"], color="C0", label=f"coupled, dp {v.get('dp')} m")
            ts = (v.get("tank_series") or {}).get(q)
            if ts:
                a.plot(ts["x"], ts["y"], color="k", lw=1.0, label="tank (Sundsdal et al. 2025)")
            lin = (v.get("linear") or {}).get(q)
            if lin:
                a.axhline(lin, color="C3", lw=0.8, ls="--", label="linear potential flow, amplitude")
                a.axhline(-lin, color="C3", lw=0.8, ls="--")
            a.set_title(f"T = {float(k):.3f} s: {q} / a_I", fontsize=9)
            a.set_xlabel("periods (each record on its own phase)", fontsize=8)
            a.set_ylabel(unit, fontsize=8)
            a.grid(alpha=0.3)
            if i == 0 and j == 0:
                a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path


# --------------------------------------------------------------------------- report


def _f(v, spec=".3f") -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _pct(v) -> str:
    return "–" if v is None else f"{100 * v:+.1f} %"


def _dampers(result: dict) -> str:
    """The body's linear dampers (the rig's), as the model and linear theory both carry them."""
    first = next((v for v in result.get("periods", {}).values() if "linear" in v), None)
    damp = (first or {}).get("linear", {}).get("linear_damping") or {}
    if not damp:
        return ""
    units = {"surge": "N s/m²", "heave": "N s/m²", "pitch": "N m s/m per rad"}
    return (", with the rig's damping measured in the tank (" + ", ".join(f"{d} {v:g} {units[d]}" for d, v in damp.items())
            + " per metre of width; services/validation/data/README.md) on the body and in linear theory")


def render(result: dict) -> list[str]:
    """The case's section of validation.md."""
    L = ["## FLOAT: a floating section in regular waves against the laboratory", "",
         "Sundsdal, Greco, Hanssen & Lugni (2025), NTNU 2D Lewis-form section (beam 0.40 m, draft 0.20 m, bilge "
         "radius 0.0512 m, KG 0.106 m, roll radius of gyration 0.144 m) in 1.0 m of water, H = 0.024 m, sway "
         "restrained, free in heave and roll (runs 6PPH; services/validation/data/README.md). Model: "
         f"`scenes/{Path(result.get('scene_file') or '?').name}` "
         "two-way coupled, one run per period" + _dampers(result) + ". RAO = first-harmonic amplitude over the window / the incident "
         "amplitude at the body without it (the tank's calibration runs; the model's far field alone); the window: "
         f"whole periods from the front + the ramp + {MODEL_SETTLE_PERIODS:g} (model) / {START_PERIODS:g} (tank) "
         "periods to the record's end (model) or the beach's reflection (tank). Phases: of the motion's maximum "
         "after the incident crest at the body, model and linear theory only (the tank's camera clock is out of "
         "phase with its other sensors: its repetitions differ by 20° and more). Tolerances reported: heave "
         "±10 %, roll ±15 %. Kr: the reflection the far field sees upstream of the zone (3-gauge separation); Kt: "
         "the far field 0.5 m behind the zone against the far field alone; the body's incident wave in the SPH: the "
         "rightward wave between the zone's upstream relaxation and the body (separated as Kr), over a_I (the "
         "zone's upstream relaxation absorbs the body's reflection only in part and sends the rest back). The wave "
         "1.5 m up and downstream of the body: where the tank's probes WP_4 and WP_6 stood, the first harmonic "
         "with the body over the incident amplitude (the tank's: each probe's in its calibration runs; the model's: "
         "the zone's surface over a_I), the incident and reflected waves together upstream, the transmitted wave "
         "downstream.", ""]
    if result.get("overrides"):
        L += [f"Overrides: `{' '.join(result['overrides'])}`", ""]
    L += ["| T (s) | dp (m) | draft/dp | SPH | heave/a: model | tank (runs) | linear | model − tank | "
          "roll/a (rad/m): model | tank (runs) | linear | model − tank | heave / roll phase (°): model, linear | "
          "Kr / Kt (linear R / T) | the body's incident wave in the SPH / a_I (its Kr) | "
          "the wave 1.5 m up / downstream / a_I: model | tank | periods | wall (s) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    notes = []
    for k, v in sorted(result.get("periods", {}).items()):
        if "error" in v:
            L.append(f"| {k} | **failed**: {v['error'][:150]} |" + " |" * 17)
            continue
        tk, lin = v.get("tank") or {}, v.get("linear") or {}
        runs = ", ".join(f"{_f(p['heave'])}" for p in tk.get("runs", []))
        rruns = ", ".join(f"{_f(p['roll'], '.2f')}" for p in tk.get("runs", []))
        sph = v.get("sph") or {}
        mp, tp = v.get("probes") or {}, tk.get("probes") or {}
        L.append(f"| {float(k):.3f} | {_f(v.get('dp'), 'g')} | {0.2 / v['dp']:.0f} | {sph.get('boundary', 'dbc')}, "
                 f"alpha {sph.get('alpha', 0.01):g}"
                 f"{'' if sph.get('visco_bound_factor') is None else ', vbf ' + format(sph['visco_bound_factor'], 'g')} | "
                 f"**{_f(v['heave'])}** | {_f(tk.get('heave'))} ({runs}) | {_f(lin.get('heave'))} | "
                 f"**{_pct(v.get('heave_err'))}** | **{_f(v['roll'], '.2f')}** | {_f(tk.get('roll'), '.2f')} ({rruns}) | "
                 f"{_f(lin.get('roll'), '.2f')} | **{_pct(v.get('roll_err'))}** | "
                 f"{_f(v.get('heave_phase_deg'), '.0f')}/{_f(v.get('roll_phase_deg'), '.0f')}, "
                 f"{_f(lin.get('heave_phase_deg'), '.0f')}/{_f(lin.get('roll_phase_deg'), '.0f')} | "
                 f"{_f(v.get('Kr'), '.2f')} / {_f(v.get('Kt'), '.2f')} ({_f(lin.get('R'), '.2f')} / "
                 f"{_f(lin.get('T'), '.2f')}) | {_f(v.get('incident_sph'), '.3f')} ({_f(v.get('Kr_sph'), '.2f')}) | "
                 f"{_f(mp.get('up'), '.2f')} / {_f(mp.get('down'), '.2f')} | "
                 f"{_f(tp.get('up'), '.2f')} / {_f(tp.get('down'), '.2f')} | "
                 f"{v.get('n_periods')} | {_f(v.get('wall_coupled_s'), '.0f')} |")
        notes += [f"T {k} s: {n}" for n in v.get("notes", [])]
    first = next((v for v in result.get("periods", {}).values() if "linear" in v), None)
    if first:
        lin = first["linear"]
        L += ["", f"Linear potential flow (services/waves/floating.py, {lin.get('panels')} panels, the same section, "
              f"dof {', '.join(lin.get('dofs', []))}): GM {_f(lin.get('gm'), '.4f')} m (tank 0.0629 m), natural "
              f"periods heave {_f(lin.get('T_n_heave'))} s (tank 1.17 s), roll {_f(lin.get('T_n_roll'))} s (tank 1.28 s "
              f"with sway restrained), radiation damping ratios {_f(lin.get('zeta_rad_heave'))} / "
              f"{_f(lin.get('zeta_rad_roll'))}. The tank's incident amplitude at the body: "
              + "; ".join(f"{float(k):.3f} s {_f(1e3 * v['tank']['incident'], '.2f')} mm"
                          f"{'' if v['tank'].get('incident_spread') is None else ' (calibration runs ±' + format(50 * v['tank']['incident_spread'], '.1f') + ' %)'}"
                          for k, v in sorted(result.get("periods", {}).items()) if v.get("tank"))
              + "; the model's: " + "; ".join(f"{float(k):.3f} s {_f(1e3 * v['incident'], '.2f')} mm"
                                              for k, v in sorted(result.get("periods", {}).items()) if "incident" in v)
              + "."]
    per = sorted((k, v) for k, v in result.get("periods", {}).items() if "heave_settling" in v)
    if per:
        def tank_settling(v, dof):
            return np.mean([p[f"{dof}_settling"] for p in (v.get("tank") or {}).get("runs", [])] or [float("nan")])
        L += ["", "How settled each window is (the amplitude fitted per period: its max − min over its mean; a free "
              "oscillation still beating with the forced one moves it): " + "; ".join(
                  f"{float(k):.3f} s heave {100 * v['heave_settling']:.0f} % (tank {100 * tank_settling(v, 'heave'):.0f} %), "
                  f"roll {100 * v['roll_settling']:.0f} % (tank {100 * tank_settling(v, 'roll'):.0f} %)" for k, v in per) + "."]
    if result.get("figure"):
        L += ["", f"![FLOAT]({result['figure']})"]
    if notes:
        L += [""] + [f"- {n}" for n in notes]
    return L
