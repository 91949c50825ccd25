"""The SPH's own free wave against linear theory: a standing wave in a closed tank.

Linear potential flow in a tank of depth d and length n L (walls at both ends) holds the standing mode

    eta(x, t) = a cos(k x) cos(omega t),   omega^2 = g k tanh(k d),   k = 2 pi / L,

which keeps its frequency and, without viscosity, its amplitude.  A viscous fluid (kinematic viscosity
nu) loses it as exp(-gamma t) with gamma = 2 nu k^2 in deep water (Lamb, Hydrodynamics, section 348);
Monaghan's artificial viscosity acts in 2D as nu = alpha h c0 / 8 (Monaghan 2005, Rep. Prog. Phys. 68).
The case ``standing-wave`` of wavecouple.services.nearfield.cases starts the SPH zone from rest with that surface
(its columns hang from it, the density hydrostatic below it) between the zone's end layers held still,
for ``--periods`` periods of the linear mode; cases.standing_wave_analysis fits the mode's wavenumber
k_eff (the walls sit where the fluid keeps its clearance, not at the lattice's ends), then a damped
cosine to its amplitude after the first half period.  Reported:

* the frequency error omega_SPH / omega(k_eff) - 1 (%): the SPH wave's phase-speed error;
* gamma (1/s) and the loss per period (1 - exp(-gamma T), %), beside Lamb's gamma for the artificial
  viscosity alone (alpha's share of it: compare a run with alpha 0);
* gamma / c_g (%/m): what the same loss costs a progressive wave of that k per metre it travels
  (c_g the linear group velocity).

The tank is the depth and the wavelength of one Table II wave (``--case``: I, II, III or IV; the
theory's wavelength) with its amplitude H/2 unless ``--amplitude``; ``--wavelengths`` long (default 2).

    python bench/nearfield_standing_wave.py [--case I] [--dp 0.04] [--periods 8] [--wavelengths 2]
        [--amplitude A] [--variant 'TAG:{"alpha": 0.0}' ...] [--no-base] [--out FILE.json]

Each --variant is one more run with those NearField keywords changed (or "dp", "periods", "amplitude").
About 60 s per run for wave I at dp 0.04 m on one core (2 wavelengths, 8 periods, 4200 particles);
dp 0.02 m ~8x that.
"""
from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import h5py



def run(case="I", dp=0.04, periods=8.0, wavelengths=2, amplitude=None, threads=1, **nf_kw):
    """One standing-wave run (wavecouple.services.nearfield.cases, ``standing-wave``) in the tank of Table II's wave
    ``case``; ``nf_kw``: alpha, delta, coefsound, visco_bound_factor, boundary."""
    from wavecouple.services.broker.accuracy import group_velocity
    from wavecouple.services.validation.presets import TABLE_II
    from wavecouple.services.nearfield.cases import run_case, standing_wave_analysis
    from wavecouple.services.waves import make_wave
    spec = TABLE_II[case]
    d = spec["depth"]
    L = make_wave(theory=spec["theory"], height=spec["height"], period=spec["period"], depth=d).wavelength
    a = 0.5 * spec["height"] if amplitude is None else float(amplitude)
    settings = dict(depth=d, wavelength=L, amplitude=a, wavelengths=float(wavelengths), dp=dp,
                    periods=float(periods), threads=threads, **nf_kw)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = run_case("standing-wave", settings, tmp)
        wall = time.perf_counter() - t0
        r = standing_wave_analysis(path)
        with h5py.File(path, "r") as f:
            particles = int(f.attrs["particles"])
    return dict(case=case, dp=dp, depth=d, wavelength=L, amplitude=a, wavelengths=wavelengths, periods=periods,
                nf_kw=nf_kw, particles=particles, wall_s=wall, **r,
                loss_per_metre_pct=100 * r["gamma"] / group_velocity(2 * math.pi / r["omega_linear"], d))


def _table(rows):
    out = ["| run | case | dp (m) | a (m) | particles | k_eff / k | frequency error % | gamma (1/s) | "
           "loss per period % | Lamb's gamma for alpha (1/s) | progressive loss %/m | wall (s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for tag, r in rows:
        out.append(f"| {tag} | {r['case']} | {r['dp']:g} | {r['amplitude']:g} | {r['particles']} | "
                   f"{r['k_eff'] / r['k']:.4f} | {r['omega_error_pct']:+.2f} | {r['gamma']:.4f} | "
                   f"{r['loss_per_period_pct']:.2f} | {r['gamma_lamb_alpha']:.4f} | "
                   f"{r['loss_per_metre_pct']:.2f} | {r['wall_s']:.0f} |")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--case", default="I", choices=["I", "II", "III", "IV"])
    p.add_argument("--dp", type=float, default=0.04)
    p.add_argument("--periods", type=float, default=8.0)
    p.add_argument("--wavelengths", type=int, default=2)
    p.add_argument("--amplitude", type=float, default=None, help="m (default H/2 of the case)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--variant", action="append", default=[], metavar="TAG:JSON",
                   help="one more run with these NearField keywords (or dp/periods/amplitude) changed")
    p.add_argument("--no-base", action="store_true", help="run only the variants")
    p.add_argument("--out", default=None, help="write the results as JSON here")
    a = p.parse_args(argv)
    base = dict(case=a.case, dp=a.dp, periods=a.periods, wavelengths=a.wavelengths, amplitude=a.amplitude,
                threads=a.threads)
    from wavecouple.services.bench import run_variants
    rows = []
    for tag, r in run_variants(a.variant, base, run, base=not a.no_base):
        rows.append((tag, r))
        if a.out:   # after every run: a later failure keeps what was done
            Path(a.out).write_text(json.dumps([dict(tag=t, **v) for t, v in rows], indent=1))
        print(f"{tag}: frequency {r['omega_error_pct']:+.2f} %, gamma {r['gamma']:.4f} 1/s "
              f"({r['loss_per_period_pct']:.2f} %/period; {r['loss_per_metre_pct']:.2f} %/m progressive) "
              f"({r['wall_s']:.0f} s)", flush=True)
    print(f"\nstanding wave, case {a.case} geometry, {a.wavelengths} wavelengths, {a.periods:g} periods:\n")
    print(_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
