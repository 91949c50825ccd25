"""The validation campaign's analysis of results on disk: the paper's Table III rows (crest and trough
at the zone centre against the reference theory), the reflection and transmission of the coupling
zone, the heave amplitude of a body, and the stability of a long coupled run.

Accuracy: the SPH surface ``/zones/<z>/eta_sph`` at the x_req nearest the zone centre, the coupled
run's far-field gauge there and the far-field-alone run's, their mean crest and trough
(``accuracy.crest_trough``) over the steady window (``accuracy.steady_window``, the travel from the
generation zone's effective source) against the finite-depth theory of
:data:`~wavecouple.services.validation.presets.REFERENCE_THEORY`; acc % is eq. 12, acc_h eq. 13 with
h = 1.2·√2·dp of the zone (DualSPHysics' smoothing length, the paper's).

Reflection (the paper's future work): three far-field gauges in front of the zone (the last at
``zone.x0 − 0.1 m``, spacings L/10 and L/4, Mansard & Funke's recommendation) and three behind it (the
first at ``zone.x1 + 0.5 m``).  In the paper's domain the generation zone ends where the SPH zone
begins (20 m): the upstream gauges then lie in the last 1.4 m of the generation zone, where the
relaxation weight (Engsig-Karup's exponential) is below 6e-5 per RK stage (< 0.5 %/s on a passing
wave), i.e. effectively free.  The separation
(``wavecouple.services.farfield.analysis.separate_incident_reflected``, least squares over the three
gauges) is done on a whole number of periods at the end of the record, after the wave reflected by
the zone has had time to reach the gauges, in the band 0.7–1.3 f_p.  Reported, for coupled and
far-field-alone runs:

* ``Kr_up`` = |Z_R|/|Z_I| upstream: the coupled run sees the zone's and the absorber's reflection;
  the far-field-alone run the absorber's alone;
* ``Kr_zone`` = |Z_R,coupled − Z_R,alone| / |Z_I,coupled| upstream: the zone's own reflection, by
  linear superposition (robust to the relative phase of the zone's and the absorber's reflections);
* ``Kr_down`` downstream (the absorber's reflection seen behind the zone, plus whatever the zone's
  tail sends back), and the transmission ``Kt`` = |Z_I,down,coupled| / |Z_I,down,alone| (1 = the zone
  passes the wave on as the far field alone would).

In the quick preset (18 s records) the absorber's reflection has not yet come back to the gauges, so
Kr_up of the coupled run is the zone's reflection alone.

Every function here reads a :class:`wavecouple.services.broker.reading.RunData`
(``open_results``).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from wavecouple.services.broker.accuracy import (acc_h, acc_percent, crest_trough, effective_source, group_velocity,
                                                 steady_window)
from wavecouple.services.coupling.interface import smoothing_length
from wavecouple.services.broker.reading import RunData

from .presets import REFERENCE_THEORY, wave_of

__all__ = ["steady_window_for", "accuracy_row", "reflection_analysis", "gauge_index", "analyse_wave_case",
           "heave_amplitude", "zone_volume", "stability_analysis"]


def steady_window_for(scene: dict, t: np.ndarray, x: float, period: float) -> tuple[float, float]:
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


def gauge_index(gx: np.ndarray, xs) -> list[int]:
    """Index in ``gx`` of the gauge nearest each x of ``xs``."""
    return [int(np.argmin(np.abs(gx - x))) for x in xs]


def analyse_wave_case(case: str, scene: dict, coupled: RunData, reference: RunData | None) -> dict:
    """Table III rows, reflection and transmission of one wave case (see the module doc)."""
    w = scene["wave"]
    T = float(w["period"])
    d = float(scene["flume"]["depth"])
    ref_theory = REFERENCE_THEORY.get(case, w["theory"])
    wave = wave_of(scene, ref_theory)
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
    if zd is not None and zd.time.size > 4 and zd.eta_sph is not None:
        xq = zd.x
        ic = int(np.argmin(np.abs(xq - xc)))
        try:
            win = steady_window_for(scene, zd.time, float(xq[ic]), T)
            out["rows"]["sph"] = dict(accuracy_row(zd.time, zd.eta_sph[:, ic], T, win, crest_th, trough_th, dp),
                                      x=float(xq[ic]), series="coupled: SPH surface η_SPH at the zone centre")
        except ValueError as e:
            out["notes"].append(f"SPH surface at the zone centre: no steady window ({e})")
        out["zone_attrs"] = zd.attrs
        out["sph_series"] = dict(t=zd.time, eta=zd.eta_sph[:, ic], x=float(xq[ic]))
        for k in ("fluid_volume", "lost_particles"):
            if k in zd.series:
                out.setdefault("zone_diag", {})[k] = zd.series[k]
    else:
        out["notes"].append(f"coupled run: no SPH surface for zone {zname!r} (status {coupled.status})")
    for label, res in (("ff_coupled", coupled), ("ff_alone", reference)):
        if res is None or res.gauge_time.size < 4 or res.gauge_x.size == 0:
            continue
        j = int(np.argmin(np.abs(res.gauge_x - xc)))
        out[label + "_series"] = dict(t=res.gauge_time, eta=res.gauge_eta[:, j], x=float(res.gauge_x[j]))
        try:
            win = steady_window_for(scene, res.gauge_time, float(res.gauge_x[j]), T)
        except ValueError as e:
            out["notes"].append(f"{label}: no steady window ({e})")
            continue
        out["rows"][label] = dict(accuracy_row(res.gauge_time, res.gauge_eta[:, j], T, win, crest_th, trough_th, dp),
                                  x=float(res.gauge_x[j]),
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
    gx = coupled.gauge_x
    if gx.size and coupled.gauge_time.size > 4:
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
                ic = gauge_index(gx, xs)
                kw = {}
                if reference is not None and reference.gauge_x.size and reference.gauge_time.size > 4:
                    ir = gauge_index(reference.gauge_x, xs)
                    kw = dict(eta_ref=reference.gauge_eta[:, ir], t_ref=reference.gauge_time)
                r = reflection_analysis(coupled.gauge_time, coupled.gauge_eta[:, ic], np.asarray(xs), d, T, t_start, **kw)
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



# --------------------------------------------------------------------------- bodies


def heave_amplitude(t, z, period: float, window) -> tuple[float, float, int]:
    """Mean heave amplitude (half the crest-to-trough of z, m), mean z (m) and the
    number of cycles, over ``window``: crest_trough of z − mean(z)."""
    t = np.asarray(t, float)
    z = np.asarray(z, float)
    m = (t >= window[0]) & (t <= window[1])
    zm = float(np.mean(z[m]))
    c, tr, n = crest_trough(t[m], z[m] - zm, period)
    return 0.5 * (c - tr), zm, n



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


def stability_analysis(res: RunData, scene: dict) -> dict:
    """Blow-up, particle loss and fluid volume of a long coupled run.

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
    if zd is None or zd.eta_sph is None or zd.time.size < 2:
        out["ok"] = False
        out["why"] = "no zone record"
        return out
    t = zd.time
    e = zd.eta_sph
    out["periods"] = float(t[-1] / T)
    out["t_end"] = float(t[-1])
    x0, x1 = float(z["x"][0]), float(z["x"][1])
    Lr = float(z.get("relaxation", 0.5) or 0.0)
    inner = (zd.x >= x0 + Lr) & (zd.x <= x1 - Lr)   # outside the relaxation lengths (eq. 5)
    out["finite"] = bool(np.all(np.isfinite(e[:, inner])))
    out["max_abs_eta_over_H"] = float(np.nanmax(np.abs(e[:, inner])) / H)
    out["max_abs_eta_edges_over_H"] = float(np.nanmax(np.abs(e)) / H)
    ff_ok = bool(res.gauge_eta.size == 0 or np.all(np.isfinite(res.gauge_eta)))
    out["farfield_finite"] = ff_ok
    out["farfield_max_abs_eta_over_H"] = float(np.nanmax(np.abs(res.gauge_eta)) / H) if res.gauge_eta.size else None
    lost = zd.series.get("lost_particles")
    out["lost_particles_end"] = int(np.asarray(lost)[-1]) if lost is not None and np.asarray(lost).size else None
    parts = zd.series.get("particles")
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
    V = zone_volume(zd.x, np.nan_to_num(ef, nan=0.0), d, x0, x1, zd.series.get("layer_left"), zd.series.get("layer_right"))
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(T / dt)))
    V0 = float(np.mean(V[:n]))
    out["volume_nominal_rel"] = V0 / ((x1 - x0) * d) - 1.0
    Vm = np.convolve(V, np.ones(n) / n, mode="valid")
    rel = (Vm - V0) / V0
    out["surface_volume_rel_max"] = float(np.max(np.abs(rel)))
    out["surface_volume_rel_end"] = float(rel[-1])
    out["volume_measure"] = "surface"
    fv = np.asarray(zd.series.get("fluid_volume", []), float)[: t.size]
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
