"""SPH velocity-relaxation zones (NearField relax_length / relax_rate, integrator.corrector).

Unit: the velocity is pulled toward the target at the ramped rate, and not beyond the zone.
Validation: an SPH zone the size of the paper's (5 m, d 0.7 m) driven at both ends by the
stream-function wave III of Table II (H 0.15 m, T 2 s) through its layers, as the coupled run
drives it, carries that wave through without trapping a standing wave.  Without the zones the
layers alone act as pistons: at dp 0.05 m (H/dp = 3) the SPH wave arriving at the downstream
layers no longer matches the theory's motion there and the zone reflects (measured 2026-12-13:
Kr 0.53-0.60 at three gauge triplets, local H between 0.77 and 1.92 H); with 1 m zones at
50 1/s: Kr 0.03-0.04, H 0.96-1.11 H.  The tolerances (Kr < 0.08, mean H within 6 %) leave room
for the coarse dp's gauge noise (±0.1 dp ≈ 0.03 H) but fail the piston-only zone by far.
"""
import numpy as np
import pytest

from wavecouple.services.farfield.analysis import reflection_coefficient
from wavecouple.services.nearfield import NearField
from wavecouple.services.nearfield.drive import FieldDrive
from wavecouple.services.waves import make_wave


def test_relaxation_pulls_toward_the_target_at_the_ramped_rate(one_thread):
    """Over one short sub-step (1e-4 s, before any pressure response) the velocity change of
    each fluid particle is min(1, dt·rate·f²)·(U − u), f = (x_in − x)/L in the left zone
    (f = 0 at its inner edge, 1 at the layers), and nothing beyond the zone."""
    dp, d, L, rate, U, tau = 0.05, 0.5, 0.6, 50.0, 0.05, 1e-4
    nf = NearField(x0=0.0, x1=3.0, dp=dp, depth=d, wave_height=0.0, coefsound=10.0, relax_length=L,
                   relax_rate=rate)
    xs = np.linspace(0.0, L, 4)
    zs = np.linspace(-d, 0.1, 8)
    tgt = dict(x=xs, z=zs, u0=np.full((8, 4), U), w0=np.zeros((8, 4)), u1=np.full((8, 4), U),
               w1=np.zeros((8, 4)))
    x_a, _, u_a, _, _ = nf.particles("fluid")
    nf.advance(tau, relax={"left": tgt})
    x, z, u, w, _ = nf.particles("fluid")
    assert np.array_equal(x_a.round(6), x.round(6))  # one sub-step moves nothing measurably
    f = np.clip((L - x) / L, 0.0, 1.0)
    expect = np.minimum(1.0, tau * rate * f * f) * (U - u_a)
    inside = (f > 0.3) & (z < -3 * dp) & (x > 3 * dp)  # away from the bed and the layers' own push
    rel = (u[inside] - u_a[inside]) / expect[inside]
    assert abs(np.median(rel) - 1.0) < 0.05, np.median(rel)
    beyond = (x > L + 2 * dp) & (z < -3 * dp)
    assert np.max(np.abs(u[beyond] - u_a[beyond])) < 0.05 * tau * rate * U
    with pytest.raises(ValueError, match="relax_length"):
        NearField(x0=0.0, x1=3.0, dp=dp, depth=d, relax_length=2.0)
    with pytest.raises(ValueError, match="uniformly"):
        nf.advance(2 * tau, relax={"left": dict(tgt, x=np.array([0.0, 0.1, 0.5, 0.6]))})


@pytest.mark.slow
def test_theory_driven_zone_transmits_wave_III_without_standing_wave(one_thread):
    """Asserted: reflection coefficient (Mansard-Funke, 3 gauges) < 0.08 at three places in the
    zone over the last 3 periods of 14 s; mean wave height over the interior within 6 % of H."""
    w = make_wave(theory="stream", height=0.15, period=2.0, depth=0.7)
    d, T, ramp, dur, dt = 0.7, 2.0, 2.0, 14.0, 0.05
    x0, x1, dp = 20.0, 25.0, 0.05
    nf = NearField(x0=x0, x1=x1, dp=dp, depth=d, wave_height=w.height, coefsound=10.0, relax_length=1.0,
                   relax_rate=50.0)

    def vel(x, z, t):
        r = 0.5 * (1 - np.cos(np.pi * min(t / ramp, 1.0)))
        u, ww = w.velocity(x, np.minimum(z, w.eta(x, t)), t)
        return r * u, r * ww

    drive = FieldDrive(nf, vel, z_grid=np.linspace(-d, -d + 20 * dp, 21), nx=6, restoring_s=4 * T)
    xq = np.arange(20.0, 25.0001, 0.1)
    rec, ts = [], []
    for n in range(int(round(dur / dt))):
        t = n * dt
        drive.step(t, dt)
        rec.append(nf.surface_elevation(xq))
        ts.append(t + dt)
    rec, ts = np.array(rec), np.array(ts)
    m = ts >= dur - 3 * T - 1e-9
    krs = []
    for g in ((21.0, 21.4, 22.0), (22.0, 22.4, 23.0), (23.0, 23.4, 24.0)):
        idx = [int(np.argmin(abs(xq - v))) for v in g]
        krs.append(reflection_coefficient(ts[m], rec[m][:, idx], xq[idx], d, T))
    H = np.nanmax(rec[m], 0) - np.nanmin(rec[m], 0)
    interior = (xq >= 20.5) & (xq <= 24.5)
    assert max(krs) < 0.08, krs
    assert abs(np.mean(H[interior]) / w.height - 1) < 0.06, H[interior] / w.height
