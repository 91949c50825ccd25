"""How fast an SPH wave loses height along a flume.

A 12 m SPH flume (d 1 m) driven at both ends by the stream-function wave II of Table II
(H 0.08 m, T 2 s): the end layers follow the theory's horizontal velocity (eq. 3, as the
coupled run moves them) and 1.5 m velocity-relaxation zones inside each end pull the
fluid toward the theory's velocity, so the left end generates and the right end absorbs.
The first-harmonic complex amplitude a(x) of the SPH surface over the last 3 periods,
between 2 and 10 m, is fitted by an incident and a reflected wave with a common spatial
decay mu:  a(x) = A exp(-(i k + mu) x) + B exp((i k + mu) x);  reported: mu (1/m), the
loss over 5 m (the coupled zone's length) and Kr = |B|/|A|.

    python bench/nearfield_wave_decay.py [--dp 0.05] [--alpha 0.01] [--delta 0.1]
        [--visco-bound-factor 1] [--duration 16] [--threads 1] [--coefsound 10] [--cfl 0.2]

About 5 min per run at dp 0.05 m on one core (6340 particles, 16 s simulated).
"""
from __future__ import annotations

import argparse
import time

import numpy as np



def run(dp=0.05, alpha=0.01, delta=0.1, visco_bound_factor=1.0, duration=16.0, threads=1, coefsound=10.0,
        cfl=0.2):
    import numba
    from scipy.optimize import least_squares

    from wavecouple.services.nearfield import NearField
    from wavecouple.services.nearfield.drive import FieldDrive
    from wavecouple.services.waves import make_wave
    numba.set_num_threads(threads)
    H, T, d, ramp, dt = 0.08, 2.0, 1.0, 2.0, 0.05
    x0, x1, RL = 0.0, 12.0, 1.5
    w = make_wave(theory="stream", height=H, period=T, depth=d)
    nf = NearField(x0=x0, x1=x1, dp=dp, depth=d, wave_height=H, coefsound=coefsound, relax_length=RL,
                   relax_rate=50.0, alpha=alpha, delta=delta, visco_bound_factor=visco_bound_factor, cfl=cfl)

    def vel(x, z, t):
        r = 0.5 * (1 - np.cos(np.pi * min(t / ramp, 1.0)))
        u, ww = w.velocity(x, np.minimum(z, w.eta(x, t)), t)
        return r * u, r * ww

    drive = FieldDrive(nf, vel, z_grid=np.linspace(-d, 0.1, 23), nx=8, restoring_s=4 * T)
    xq = np.arange(x0, x1 + 1e-6, 0.1)
    rec, ts = [], []
    t0 = time.perf_counter()
    for n in range(int(round(duration / dt))):
        t = n * dt
        drive.step(t, dt)
        rec.append(nf.surface_elevation(xq))
        ts.append(t + dt)
    wall = time.perf_counter() - t0
    rec, ts = np.array(rec), np.array(ts)
    m = ts >= duration - 3 * T - 1e-9
    a = 2 * (rec[m] * np.exp(-2j * np.pi * ts[m] / T)[:, None]).mean(0)
    sel = (xq >= 2.0) & (xq <= 10.0) & np.isfinite(a)
    x, a = xq[sel] - 2.0, a[sel]

    def res(q):
        A, B, k, mu = q[0] + 1j * q[1], q[2] + 1j * q[3], q[4], q[5]
        f = A * np.exp(-(1j * k + mu) * x) + B * np.exp((1j * k + mu) * x)
        return np.r_[(f - a).real, (f - a).imag]

    q = least_squares(res, [abs(a[0]), 0.0, 0.0, 0.0, 1.2, 0.0]).x
    A, B = abs(q[0] + 1j * q[1]), abs(q[2] + 1j * q[3])
    return dict(dp=dp, alpha=alpha, delta=delta, visco_bound_factor=visco_bound_factor, particles=nf.N,
                mu=float(q[5]), loss_5m=float(np.exp(-5 * q[5]) - 1), Kr=float(B / A), k=float(q[4]),
                a_incident_over_half_H=float(A / (H / 2)), wall_s=wall)


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--dp", type=float, default=0.05)
    p.add_argument("--alpha", type=float, default=0.01)
    p.add_argument("--delta", type=float, default=0.1)
    p.add_argument("--visco-bound-factor", type=float, default=1.0)
    p.add_argument("--duration", type=float, default=16.0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--coefsound", type=float, default=10.0, help="c0 / sqrt(g d) (the paper scenes: 20)")
    p.add_argument("--cfl", type=float, default=0.2, help="the SPH time step's CFL number (NearField cfl)")
    a = p.parse_args(argv)
    r = run(a.dp, a.alpha, a.delta, a.visco_bound_factor, a.duration, a.threads, a.coefsound, a.cfl)
    print(f"dp {r['dp']:g} coefsound {a.coefsound:g} cfl {a.cfl:g} alpha {r['alpha']:g} delta {r['delta']:g} visco_bound_factor {r['visco_bound_factor']:g}: "
          f"decay {r['mu']:.4f} 1/m ({100 * r['loss_5m']:+.1f} % over 5 m), Kr {r['Kr']:.3f}, k {r['k']:.3f} 1/m, "
          f"incident first harmonic at 2 m {r['a_incident_over_half_H']:.3f} H/2; {r['particles']} particles, "
          f"{r['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
