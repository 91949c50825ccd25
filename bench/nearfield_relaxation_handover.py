"""Where the coupled zone's SPH wave loses height: the hand-over at the upstream velocity relaxation's
inner edge.

The coupled campaign finds the SPH wave at ~100 % of the far field's inside the zone's upstream
velocity relaxation and 4-5 % lower half a metre past its inner edge (wave I), whatever the dp and the
relaxation's rate. This takes the far field out: the coupled run's zone (20-25 m, the wave's depth,
``velocity_relaxation`` L m at each end, rate 1/s ramped as f^2) is driven by the wave theory of Table II
at both ends, as the coupled run drives it (the end layers by eq. 3, the relaxation zones toward the
theory's (u, w): wavecouple.services.nearfield.drive.FieldDrive), for ``--duration`` s. Over its last 3 periods:

* the first-harmonic complex amplitude of the SPH surface Z(x) against the theory's own Z_th(x) at each x
  (so a nonlinear wave is compared with its own first harmonic), fitted as an incident and a reflected wave,
  Z / Z_th = A + B exp(2 i k x), over three stretches: inside the upstream relaxation (x0 + 0.4 .. x0 + L - 0.4),
  the free stretch between the relaxations (x0 + L - 0.2 .. x1 - L + 0.2, the edges' last 0.2 m of weak ramp
  included) and inside the downstream one; reported |A| (%) and Kr = |B| / |A|;
* where the free stretch between the relaxations is at least a wavelength long (``--zone-length``), the
  SPH's own free wave there: Z / Z_th = A e^{-(mu + i dk) s} + B e^{2 i k x + (mu + i dk) s}, s from the
  upstream relaxation's inner edge: its amplitude at that edge |A|, its decay mu (%/m) and its wavenumber
  error dk / k (%), beside its reflection Kr;
* the crest-to-trough height (% of H) at the zone centre (the campaign's gauge);
* the column flux q = sum(u m / rho W(x - xc)) (W a Hann window 0.4 m wide, integral 1) against the theory's
  (to the still-water level, the same window; a measure free of the surface gauge);
* the particle-scale velocity fluctuation: the rms of (u, w) minus the theory's at each particle, about its
  mean in 0.25 m x 0.1 d cells (the surface's two rows left out), over the last 3 periods: the SPH's own noise
  (mm/s), which the relaxation damps;
* the dynamic pressure p' = p + rho0 g z, averaged over 0.4 m x 0.1 m boxes at three depths in the middle of
  the upstream relaxation and of the free stretch, against the theory's (Bernoulli, from its potential).
  Velocity relaxation pins the particles to a divergence-free field, so their density, and so their
  pressure, cannot follow: a particle keeps the pressure of its rest depth, which puts p' at rho g zeta
  (zeta its vertical displacement) instead of the theory's; the linear ratio
  [sinh k(z+d) / sinh kd] / [cosh k(z+d) / cosh kd] is printed beside.

    python bench/nearfield_relaxation_handover.py [--case I] [--dp 0.04] [--length 2.0] [--rate 200]
        [--duration 14] [--zone-length 5] [--variant 'TAG:{"alpha": 0.0}' ...] [--out FILE.json]
    python bench/nearfield_relaxation_handover.py --case I --coupled CAMPAIGN   # the same fit on a coupled run

Each --variant is one more run with those NearField keywords changed (or "rate" / "length" / "dp").
About 70 s per run for wave I at dp 0.04 m on one core (3125 particles, 14 s); dp 0.02 m ~8x that.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


PROBE_Z = (-0.15, -0.5, -0.85)   # box centres, fractions of the depth
RAMP_S, DT_S = 2.0, 0.05          # the quick/fine presets' ramp; the coupling step
FLUX_HALF_WIDTH = 0.2             # m, the column-flux window's half-width


def _hann(s):
    """The flux window (1/m): (1 + cos(pi s / b)) / (2 b) for |s| < b = FLUX_HALF_WIDTH, integral 1; a smooth
    window, so that a particle's column crossing its edge as it orbits does not step the sum."""
    b = FLUX_HALF_WIDTH
    return np.where(np.abs(s) < b, (1.0 + np.cos(np.pi * s / b)) / (2.0 * b), 0.0)


def _first_harmonic(ts, y, omega):
    """Complex amplitude Z of y(t) ~ Re(Z e^{i omega t}) + mean, least squares (axis 0 is time)."""
    M = np.c_[np.cos(omega * ts), np.sin(omega * ts), np.ones(ts.size)]
    c = np.linalg.lstsq(M, y, rcond=None)[0]
    return c[0] - 1j * c[1]


def _stretches(x0, x1, length):
    return {"upstream relaxation": (x0 + 0.4, x0 + length - 0.4),
            "free stretch": (x0 + length - 0.2, x1 - length + 0.2),
            "downstream relaxation": (x1 - length + 0.4, x1 - 0.4)}


def _stretch_fits(xq, ratio, k, stretches):
    """Z / Z_th = A + B exp(2 i k x) over each stretch: incident |A| (%) and Kr = |B| / |A|."""
    fits = {}
    for name, (a, b) in stretches.items():
        j = (xq >= a - 1e-9) & (xq <= b + 1e-9)
        if j.sum() < 3:
            fits[name] = None
            continue
        G = np.c_[np.ones(j.sum()), np.exp(2j * k * xq[j])]
        A, B = np.linalg.lstsq(G, ratio[j], rcond=None)[0]
        fits[name] = dict(incident_pct=float(100 * abs(A)), Kr=float(abs(B) / abs(A)), x=[a, b])
    return fits


def _free_wave_fit(xq, ratio, k, a, b):
    """The free stretch's SPH wave as a decaying incident wave of its own wavenumber plus its reflection:
    Z / Z_th = A e^{-(mu + i dk)(x - a)} + B e^{2 i k x + (mu + i dk)(x - a)} over [a, b].  Returns the
    incident amplitude at the stretch's start |A| (%), its decay mu (% of amplitude per m), the SPH wave's
    wavenumber error dk / k (%; negative: longer, faster than the theory's), Kr = |B| / |A|; None when the
    stretch is shorter than a wavelength (the four are then not separable)."""
    from scipy.optimize import least_squares
    j = (xq >= a - 1e-9) & (xq <= b + 1e-9) & np.isfinite(ratio)
    if b - a < 2 * np.pi / k or j.sum() < 8:
        return None
    x, z = xq[j], ratio[j]

    def res(p):
        s = x - a
        m = (p[0] + 1j * p[1]) * np.exp(-(p[4] + 1j * p[5]) * s) + (p[2] + 1j * p[3]) * np.exp(
            2j * k * x + (p[4] + 1j * p[5]) * s)
        return np.r_[(m - z).real, (m - z).imag]
    p = least_squares(res, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]).x
    A = abs(p[0] + 1j * p[1])
    return dict(incident_start_pct=float(100 * A), decay_pct_per_m=float(100 * p[4]),
                dk_pct=float(100 * p[5] / k), Kr=float(abs(p[2] + 1j * p[3]) / A), x=[a, b])


def coupled(folder, case):
    """The same fit on a coupled campaign's record (``wavecouple validate --out FOLDER``): the zone's SPH surface
    over the case's steady window (its last 3 periods), against the theory's first harmonic."""
    from wavecouple.schemas.scene import load_scene
    from wavecouple.services.broker.reading import open_results
    from wavecouple.services.waves import make_wave
    r = json.loads((Path(folder) / "validation.json").read_text())["results"][case]
    zd = open_results(Path(folder) / case / "coupled" / "results.h5").zones
    zd = zd[next(iter(zd))]
    w = make_wave(theory=r["theory_reference"], height=r["H"], period=r["T"], depth=r["d"])
    T, t1 = float(r["T"]), float(r["rows"]["sph"]["window"][1])
    m = (zd.time > t1 - 3 * T - 1e-9) & (zd.time <= t1 + 1e-9)
    tm, xq = zd.time[m], np.asarray(zd.x, float)
    omega, k = 2 * np.pi / T, 2 * np.pi / w.wavelength
    ratio = (_first_harmonic(tm, zd.eta_sph[m], omega)
             / _first_harmonic(tm, np.array([w.eta(xx, tm) for xx in xq]).T, omega))
    x0, x1 = r["zone"]
    scene, _ = load_scene(r["scene_file"], list(r.get("overrides") or []))
    length = scene.zones[0].sph_relaxation_length()
    return dict(case=case, dp=r["dp"], length=length, stretches=_stretch_fits(xq, ratio, k, _stretches(x0, x1, length)))


def run(case="I", dp=0.04, length=2.0, rate=200.0, duration=14.0, threads=1, zone_length=5.0, **nf_kw):
    import numba

    from wavecouple.services.validation.presets import TABLE_II
    from wavecouple.services.nearfield import NearField
    from wavecouple.services.nearfield.drive import FieldDrive
    from wavecouple.services.waves import make_wave
    numba.set_num_threads(threads)
    spec = TABLE_II[case]
    w = make_wave(theory=spec["theory"], height=spec["height"], period=spec["period"], depth=spec["depth"])
    H, T, d = spec["height"], spec["period"], spec["depth"]
    k, omega = 2 * np.pi / w.wavelength, 2 * np.pi / T
    x0, x1 = 20.0, 20.0 + zone_length
    nf_kw.setdefault("coefsound", 10.0)
    nf = NearField(x0=x0, x1=x1, dp=dp, depth=d, wave_height=H, relax_length=length, relax_rate=rate,
                   threads=threads, **nf_kw)

    def ramp(t):
        return 0.5 * (1 - np.cos(np.pi * min(t / RAMP_S, 1.0)))

    def vel(x, z, t):
        u, ww = w.velocity(x, np.minimum(z, w.eta(x, t)), t)
        return ramp(t) * u, ramp(t) * ww

    lz = np.asarray(nf.layer_z["left"])
    drive = FieldDrive(nf, vel, z_grid=np.linspace(lz.min(), lz.max(), lz.size),
                       nx=int(np.ceil(length / 0.1 - 1e-9)) + 1, restoring_s=4 * T)
    xq = np.round(np.arange(x0, x1 + 1e-9, 0.1), 6)
    qx = np.round(np.arange(x0 + 0.4, x1 - 0.4 + 1e-9, 0.2), 6)
    px_box = (x0 + 0.5 * length, 0.5 * (x0 + x1))
    pz_box = tuple(f * d for f in PROBE_Z)
    eta, flux, pbox, ts, vol = [], [], [], [], []
    # particle-scale velocity fluctuation: variance of (u, w) minus the theory's within 0.25 m x 0.1 d cells
    fx_edges = np.arange(x0, x1 + 1e-9, 0.25)
    fz_edges = np.linspace(-d, 0.0, 11)
    fvar = np.zeros((fz_edges.size - 1, fx_edges.size - 1))
    fcnt = np.zeros_like(fvar)

    def window(x):
        return _hann(x[None, :] - qx[:, None])   # (len(qx), particles), 1/m
    x, _, _, _, rho = nf.particles("fluid")
    vol_rest = window(x) @ (nf.mass / rho)
    t0 = time.perf_counter()
    for n in range(int(round(duration / DT_S))):
        drive.step(n * DT_S, DT_S)
        ts.append((n + 1) * DT_S)
        eta.append(nf.surface_elevation(xq))
        x, z, u, wv, rho = nf.particles("fluid")
        if ts[-1] > duration - 3 * T - 1e-9:
            ut, wt = vel(x, z, ts[-1])
            ix, iz = np.digitize(x, fx_edges) - 1, np.digitize(z, fz_edges) - 1
            ok = (ix >= 0) & (ix < fx_edges.size - 1) & (iz >= 0) & (iz < fz_edges.size - 1) & (z < -2 * dp)
            cell = iz[ok] * (fx_edges.size - 1) + ix[ok]
            for comp in (u[ok] - ut[ok], wv[ok] - wt[ok]):
                n_c = np.bincount(cell, minlength=fvar.size)
                s1 = np.bincount(cell, comp, minlength=fvar.size)
                s2 = np.bincount(cell, comp * comp, minlength=fvar.size)
                nn = np.maximum(n_c, 1)
                fvar += np.where(n_c > 1, s2 / nn - (s1 / nn) ** 2, 0.0).reshape(fvar.shape)
                fcnt += (n_c > 1).reshape(fvar.shape)
        wm = window(x)
        flux.append(wm @ (u * nf.mass / rho))
        vol.append(wm @ (nf.mass / rho))
        xp, zp, p = nf.pressure()
        row = []
        for xb in px_box:
            for zb in pz_box:
                s = (np.abs(xp - xb) < 0.2) & (np.abs(zp - zb) < 0.05)
                row.append(float(np.mean(p[s] + nf.rho0 * nf.g * zp[s])) if s.any() else np.nan)
        pbox.append(row)
    wall = time.perf_counter() - t0
    ts, eta, flux, pbox = np.array(ts), np.array(eta), np.array(flux), np.array(pbox)
    eta_vol = np.array(vol) - vol_rest
    m = ts > duration - 3 * T - 1e-9
    tm = ts[m]

    # surface: SPH against the theory's own first harmonic, incident + reflected over three stretches
    Z = _first_harmonic(tm, eta[m], omega)
    Zth = _first_harmonic(tm, np.array([w.eta(xx, tm) for xx in xq]).T, omega)
    ratio = Z / Zth
    stretches = _stretches(x0, x1, length)
    fits = _stretch_fits(xq, ratio, k, stretches)
    free_wave = _free_wave_fit(xq, ratio, k, x0 + length, x1 - length)
    jc = int(np.argmin(np.abs(xq - 0.5 * (x0 + x1))))
    heights = [np.ptp(eta[(ts > duration - (i + 1) * T - 1e-9) & (ts <= duration - i * T + 1e-9), jc]) for i in range(3)]

    # column flux against the theory's (to the still-water level; strip-averaged)
    zz = np.linspace(-d, 0.0, 201)
    sw = np.linspace(-FLUX_HALF_WIDTH, FLUX_HALF_WIDTH, 17)
    qth = np.array([[np.trapezoid(_hann(sw) * np.array([np.trapezoid(w.velocity(np.full_like(zz, xc + s), zz, t)[0], zz)
                                                        for s in sw]), sw) for xc in qx] for t in tm])
    qratio = np.abs(_first_harmonic(tm, flux[m], omega) / _first_harmonic(tm, qth, omega))
    # the column's volume above its rest volume, the same window: a surface elevation that no gauge reads
    eth = np.array([[np.trapezoid(_hann(sw) * w.eta(xc + sw, t), sw) for xc in qx] for t in tm])
    vratio = np.abs(_first_harmonic(tm, eta_vol[m], omega) / _first_harmonic(tm, eth, omega))
    # the gauge, read with the same window, for a like-for-like comparison
    gw = np.array([[np.trapezoid(_hann(sw) * np.interp(xc + sw, xq, row), sw) for xc in qx] for row in eta[m]])
    gratio = np.abs(_first_harmonic(tm, gw, omega) / _first_harmonic(tm, eth, omega))

    with np.errstate(invalid="ignore", divide="ignore"):
        frms = 1000.0 * np.sqrt(np.nanmean(np.where(fcnt > 0, fvar / fcnt, np.nan), axis=0))   # mm/s per 0.25 m column
    fxc = 0.5 * (fx_edges[1:] + fx_edges[:-1])

    # dynamic pressure against the theory's (Bernoulli from the potential; C so that p = 0 on the surface)
    xs_ = np.linspace(0.0, w.wavelength, 64, endpoint=False)
    e_ = w.eta(xs_, 0.0)

    def bern(x, z, t, eps=1e-4):
        u, ww = w.velocity(x, z, t)
        return (w.potential(x, z, t + eps) - w.potential(x, z, t - eps)) / (2 * eps) + 0.5 * (u * u + ww * ww)

    C = float(np.mean(bern(xs_, e_, 0.0) + w.g * e_))
    pres = []
    i = 0
    for xb in px_box:
        for zb in pz_box:
            pth = nf.rho0 * (C - bern(np.full(tm.size, xb), np.full(tm.size, zb), tm))
            frozen = (np.sinh(k * (zb + d)) / np.sinh(k * d)) / (np.cosh(k * (zb + d)) / np.cosh(k * d))
            pres.append(dict(x=xb, z=zb, pct=100 * abs(_first_harmonic(tm, pbox[m, i], omega) / _first_harmonic(tm, pth, omega)),
                             frozen_linear_pct=100 * frozen))
            i += 1
    return dict(case=case, dp=dp, length=length, x0=x0, x1=x1, rate=rate, duration=duration, nf_kw=nf_kw, wall_s=wall,
                particles=int(nf.particles("fluid")[0].size), stretches=fits, free_wave=free_wave,
                surface_pct=dict(zip([float(v) for v in xq], [float(100 * abs(v)) for v in ratio])),
                surface_phase_rad=dict(zip([float(v) for v in xq], [float(np.angle(v)) for v in ratio])),
                height_centre_pct=100 * float(np.mean(heights)) / H,
                flux_pct=dict(zip([float(v) for v in qx], [float(100 * v) for v in qratio])),
                volume_eta_pct=dict(zip([float(v) for v in qx], [float(100 * v) for v in vratio])),
                fluctuation_mm_s=dict(zip([float(v) for v in fxc], [float(v) for v in frms])),
                gauge_windowed_pct=dict(zip([float(v) for v in qx], [float(100 * v) for v in gratio])), pressure=pres)


def _table(rows):
    out = ["| run | dp (m) | L (m) | rate (1/s) | upstream relaxation: incident % | free stretch: incident % (Kr) | "
           "downstream relaxation: incident % | height at centre % | flux: upstream / free stretch % | "
           "column volume: upstream / free stretch % | gauge, same window: upstream / free stretch % | "
           "velocity fluctuation: upstream / free stretch (mm/s) | "
           "p' at depth in the upstream relaxation % (frozen) | p' at depth, free stretch % | "
           "free wave: at the edge % / decay %/m / wavenumber error % | wall (s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for tag, r in rows:
        s = r["stretches"]

        def f(name, kr=False):
            v = s.get(name)
            return "–" if not v else (f"{v['incident_pct']:.1f}" + (f" ({v['Kr']:.3f})" if kr else ""))
        L, x0 = r["length"], 20.0
        def two(d, fmt=".1f"):
            def mean(a, b):
                v = [v for x, v in d.items() if a <= float(x) <= b and v is not None and np.isfinite(v)]
                return format(float(np.mean(v)), fmt) if v else "–"   # no point of d inside
            return f"{mean(x0 + 0.4, x0 + L - 0.4)} / {mean(x0 + L - 0.2, r['x1'] - L + 0.2)}"
        pu = " / ".join(f"{p['pct']:.0f} ({p['frozen_linear_pct']:.0f})" for p in r["pressure"][:3])
        pf = " / ".join(f"{p['pct']:.0f}" for p in r["pressure"][3:])
        w = r.get("free_wave")
        fw = "–" if not w else f"{w['incident_start_pct']:.1f} / {w['decay_pct_per_m']:.2f} / {w['dk_pct']:+.2f}"
        out.append(f"| {tag} | {r['dp']:g} | {L:g} | {r['rate']:g} | {f('upstream relaxation')} | "
                   f"{f('free stretch', True)} | {f('downstream relaxation')} | {r['height_centre_pct']:.1f} | "
                   f"{two(r['flux_pct'])} | {two(r['volume_eta_pct'])} | {two(r['gauge_windowed_pct'])} | "
                   f"{two(r['fluctuation_mm_s'], '.2f')} | {pu} | {pf} | {fw} | "
                   f"{r['wall_s']:.0f} |")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--case", default="I", choices=["I", "II", "III", "IV"])
    p.add_argument("--dp", type=float, default=0.04)
    p.add_argument("--length", type=float, default=2.0, help="velocity relaxation length at each end (m)")
    p.add_argument("--rate", type=float, default=200.0, help="relaxation rate at the layers (1/s)")
    p.add_argument("--duration", type=float, default=14.0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--zone-length", type=float, default=5.0, help="m, the zone from 20 m (the campaign's: 5)")
    p.add_argument("--variant", action="append", default=[], metavar="TAG:JSON",
                   help='one more run with NearField keywords (or "rate", "length", "dp") changed; repeatable')
    p.add_argument("--no-base", action="store_true", help="run only the variants")
    p.add_argument("--out", default=None, help="write the results as JSON here")
    p.add_argument("--coupled", default=None, metavar="CAMPAIGN",
                   help="instead of running: the same fit on a coupled campaign folder's record of --case")
    a = p.parse_args(argv)
    if a.coupled:
        r = coupled(a.coupled, a.case)
        print(f"coupled wave {a.case} ({a.coupled}, dp {r['dp']}): " + "; ".join(
            f"{n}: incident {v['incident_pct']:.1f} %, Kr {v['Kr']:.3f}" for n, v in r["stretches"].items() if v))
        return 0
    base = dict(case=a.case, dp=a.dp, length=a.length, rate=a.rate, duration=a.duration, threads=a.threads,
                zone_length=a.zone_length)
    from wavecouple.services.bench import run_variants
    rows = []
    for tag, r in run_variants(a.variant, base, run, base=not a.no_base):
        rows.append((tag, r))
        print(f"{tag}: {json.dumps(r['stretches'])} height {r['height_centre_pct']:.1f} % ({r['wall_s']:.0f} s)",
              flush=True)
        if r["free_wave"]:
            fw = r["free_wave"]
            print(f"{tag}: free wave from {fw['x'][0]:g} m: {fw['incident_start_pct']:.1f} % there, decaying "
                  f"{fw['decay_pct_per_m']:.2f} %/m, wavenumber {fw['dk_pct']:+.2f} % of the theory's, Kr "
                  f"{fw['Kr']:.3f}", flush=True)
    print(f"\nwave {a.case}, zone from 20 m, theory-driven at both ends, last 3 periods of each run:\n")
    print(_table(rows))
    if a.out:
        Path(a.out).write_text(json.dumps([dict(tag=t, **r) for t, r in rows], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
