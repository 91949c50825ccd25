"""The WEC case's stand-alone references (the paper's section III.C): the heaving cylinder-hemisphere
(scenes/wec*.toml) run with :class:`wavecouple.services.nearfield.NearField` directly, at the coupled
zone's dp, and linear potential flow's view of the same section.

* a still-water run (equilibrium draft) and a free-decay run (released 1 dp below equilibrium; natural
  period and damping ratio from a least-squares damped cosine, ``wavecouple.services.waves.decay``);
* a stand-alone SPH piston flume (:func:`wec_piston_flume`: linear Biesel piston, damping zone at the
  far end, body 10 m from the paddle).  Its record ends before the paddle's re-reflection of the body's
  first radiated wave reaches the body: the body starts to move as soon as the front of the ramped
  train arrives (x_b / c_g), so that wave is back at 3 x_b / c_g, whatever the ramp; at 10 m this
  leaves 3 steady periods after the ramp, the travel and two periods of start-up (at 6 m, with the end
  reckoned from the full-height front, ramp + 3 x_b / c_g, the last 1.4 s of the window held the
  re-reflection).  The flume's stroke is calibrated first, as a wave flume's is: an empty-flume run
  measures the wave at the body's place and the stroke is scaled to make it H/2 (the Biesel stroke
  makes ~0.87 of it there at these dp);
* :func:`linear_wec_reference`: what linear potential flow says of the same section
  (services/waves/floating.py, a radiation–diffraction panel method, no SPH in it): natural period,
  radiation damping, heave per unit incident amplitude, and the same again with the damping of the
  SPH free decay beyond the radiation damping added as a linear damper.
"""
from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from wavecouple.services.broker.accuracy import group_velocity, steady_window
from wavecouple.services.logs import Progress
from wavecouple.services.waves.decay import fit_decay

from .analysis import heave_amplitude, reflection_analysis
from .presets import reflection_gauges
from .render import json_clean

_LOG = logging.getLogger("wavecouple.validation")

__all__ = ["run_wec_standalone", "wec_piston_flume", "flume_record_end", "linear_wec_reference",
           "WEC_FLUME_BODY_X", "WEC_FLUME_DAMPING_WAVELENGTHS", "COUPLING_ONLY_ZONE_KEYS"]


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
    if b.get("linear_damping"):
        out["linear_damping"] = dict(b["linear_damping"])
    out.update(upd)
    return out


# zone keys that only the coupling reads (the stand-alone SPH runs do not depend on them: their flumes
# have their own extent, and the body's position in them is their own)
COUPLING_ONLY_ZONE_KEYS = ("x", "relaxation", "velocity_relaxation", "velocity_relaxation_rate")


def _standalone_key(key: dict) -> str:
    """The reuse key of the WEC stand-alone result (zone, wave, depth, dt, durations) as a string, with
    the coupling-only zone keys left out; also applied to an older cache's key, which still holds them."""
    zone = {k: v for k, v in key["zone"].items() if k not in COUPLING_ONLY_ZONE_KEYS}
    return json.dumps({**key, "zone": zone}, sort_keys=True)


def run_wec_standalone(scene: dict, out_dir: Path, *, decay_time: float = 4.0, still_time: float = 1.5,
                       reuse: bool = True, log=_LOG.info, progress: bool = True) -> dict:
    """Equilibrium draft (still water), free decay and the stand-alone SPH piston flume
    of the WEC scene, with NearField directly at the zone's dp.  See the module doc.
    The result is kept in ``out_dir/standalone.json`` and reused (``reuse``) when the
    zone, wave and durations are the same: it does not depend on the coupling.
    ``progress``: each of the SPH runs' progress lines."""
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
    res = _wec_standalone(scene, decay_time, still_time, log, progress)
    cache.write_text(json.dumps(json_clean(dict(key=key, result=res))))
    return res


WEC_FLUME_BODY_X = 10.0  # m from the piston: the body's place in the stand-alone flume (3 clean periods)
# length of the stand-alone flume's damping zone, in wavelengths.  One wavelength (its first length) reflected
# enough of the body's transmitted and radiated wave to move the heave by ± 3 % with the zone's position
# (bench/validation_wec_flume_checks.py); two reflect Kr 0.006 in the piston bench (bench/RESULTS_nearfield.md)
WEC_FLUME_DAMPING_WAVELENGTHS = 2.0


def flume_record_end(body_x: float, period: float, depth: float) -> float:
    """End (s) of the stand-alone piston flume's record: half a period before the paddle's re-reflection
    of the body's first radiated wave reaches the body.  The body moves from the front of the ramped
    train on (x_b / c_g, whatever the ramp), so that wave is back at 3 x_b / c_g (c_g: linear, at
    ``depth``)."""
    return 3.0 * float(body_x) / group_velocity(period, depth) - 0.5 * float(period)


def wec_piston_flume(scene: dict, *, mass: float | None, log=_LOG.info, extra_gauges: list[float] | None = None,
                 stroke_scale: float = 1.0, body_x: float = WEC_FLUME_BODY_X, damping_gap: float = 1.5,
                 damping_wavelengths: float = WEC_FLUME_DAMPING_WAVELENGTHS, t_end: float | None = None,
                 progress: bool = True) -> dict:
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
    from wavecouple.services.nearfield.wavemaker import piston_stroke, wavenumber

    zone = scene["zones"][0]
    body = zone["bodies"][0]
    d = float(scene["flume"]["depth"])
    w = scene["wave"]
    H, T, ramp = float(w["height"]), float(w["period"]), float(w.get("ramp", 0.0) or 0.0)
    base = _nearfield_kwargs(zone, d, H)
    k = wavenumber(T, d)
    S = piston_stroke(H, T, d) * float(stroke_scale)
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

    def pose():  # (heave, pitch) of the body
        return tuple(nf.bodies_state()[0]["position"][1:3]) if mass is not None else (0.0, 0.0)

    dt_out = float(scene["farfield"]["dt"])
    tw = time.perf_counter()
    z0, th0 = pose()
    tp, zp, thp, eg, eu, ex = [0.0], [z0], [th0], [], [], []
    eg.append(nf.surface_elevation(gauges))
    eu.append(nf.surface_elevation(up))
    ex.append(nf.surface_elevation(extra) if extra else [])
    n = int(math.ceil(t_end / dt_out))
    bar = Progress(progress, label=f"WEC stand-alone piston flume{'' if mass is not None else ' (empty)'}",
                   logger=_LOG)
    for i in range(1, n + 1):
        t1 = i * dt_out
        nf.advance(t1, left=(paddle(t1 - dt_out), paddle(t1)))
        tp.append(nf.t)
        z1, th1 = pose()
        zp.append(z1)
        thp.append(th1)
        eg.append(nf.surface_elevation(gauges))
        eu.append(nf.surface_elevation(up))
        ex.append(nf.surface_elevation(extra) if extra else [])
        bar.update(i, n, t=nf.t, t_end=t_end)
    bar.close()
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
        if "pitch" in (body.get("dof") or ()):
            pr.update(pitch_amp=heave_amplitude(tp, np.asarray(thp), T, win)[0], pitch=list(thp))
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


def _released(nf, duration: float, dt: float = 0.01,
              bar: Progress | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Step ``nf`` (its first body released) for ``duration`` s: (t s, body z m, every ``dt``), wall s."""
    tw = time.perf_counter()
    t, z = [nf.t], [nf.bodies_state()[0]["position"][1]]
    n = int(round(duration / dt))
    for i in range(1, n + 1):
        nf.advance(i * dt)
        t.append(nf.t)
        z.append(nf.bodies_state()[0]["position"][1])
        if bar is not None:
            bar.update(i, n, t=nf.t, t_end=n * dt)
    if bar is not None:
        bar.close()
    return np.array(t), np.array(z), time.perf_counter() - tw


def _wec_standalone(scene: dict, decay_time: float, still_time: float, log, progress: bool = True) -> dict:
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
    ts, zs, still_wall = _released(nf, still_time, bar=Progress(progress, label="WEC still water", logger=_LOG))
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
    td, zd, decay_wall = _released(nf, decay_time, bar=Progress(progress, label="WEC free decay", logger=_LOG))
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
    # (the piston deficit of a coarse SPH paddle), so it is scaled until the wave at the body's place is H/2
    cal = wec_piston_flume(scene, mass=None, log=log, extra_gauges=[WEC_FLUME_BODY_X], progress=progress)
    a_body, _, n_cal = heave_amplitude(cal["t"], np.asarray(cal["eta_extra"], float)[:, 0], T, cal["window"])
    scale = (0.5 * H) / a_body if a_body > 0.2 * H else 1.0
    res["calibration"] = dict(amp_at_body=a_body, target=0.5 * H, waves=n_cal, stroke_nominal=cal["stroke"],
                              stroke_scale=scale, incident_amp_upstream=cal.get("incident_amp"),
                              Kr_damping=cal.get("Kr_body"), wall_s=cal["wall_s"])
    log(f"  piston calibration: {a_body:.5f} m at the body's place with the Biesel stroke "
        f"({a_body / (0.5 * H):.3f} of H/2): stroke x {scale:.3f}")
    res["piston"] = wec_piston_flume(scene, mass=mass, log=log, stroke_scale=scale, progress=progress)
    return res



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

