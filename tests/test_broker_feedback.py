"""The surface sent back in two-way mode (wavecouple.services.coupling.step.returned_surface), per feedback option."""
import numpy as np
import pytest

from wavecouple.services.coupling.step import returned_surface
from wavecouple.services.coupling.zone import ZonePlan
from wavecouple.services.waves import make_wave


def _zone(x):
    return ZonePlan(name="z", x0=float(x[0]), x1=float(x[-1]), relaxation=0.5, dp=0.05, x_req=x,
                    layer_z={}, layer_x_rest={}, nbodies=0, particles=0)


@pytest.mark.parametrize("feedback", ["eta-phi", "eta-phi-matched", "eta-phi-fit", "eta"])
def test_returned_surface_options(feedback):
    """A linear wave seen exactly by both models: every option returns the wave's own η and Φ̃ (to the
    integration error of eq. 4, 1e-4 of the potential's amplitude at dx = 0.1 m); with a constant
    velocity bias b in the SPH surface velocity the plain integral misses the downstream edge by b·(x1−x0),
    the matched one by nothing, the fitted one by half of it at each edge, and η-only feedback returns the far field's Φ̃ untouched."""
    w = make_wave(theory="airy", height=0.02, period=2.0, depth=1.0)
    x = np.arange(20.0, 25.0 + 1e-9, 0.1)
    t = 3.3
    eta, phi = w.eta(x, t), w.phi_surface(x, t)
    u, ww = w.velocity(x, eta, t)
    scale = np.abs(phi).max()
    e, p = returned_surface(_zone(x), eta, u, ww, eta, phi, filter=False, feedback=feedback)
    assert np.abs(e - eta).max() < 1e-12
    assert np.abs(p - phi).max() < 1e-4 * scale
    bias = 0.01  # m/s
    zp = _zone(x)
    zp.relaxation = 0.0  # no blending: see the integral itself
    _, pb = returned_surface(zp, eta, u + bias, ww, eta, phi, filter=False, feedback=feedback)
    miss = pb[-1] - phi[-1]
    if feedback == "eta-phi":
        assert miss == pytest.approx(bias * (x[-1] - x[0]), rel=0.02)
    elif feedback == "eta-phi-fit":  # the constant splits the miss between the two edges
        assert miss == pytest.approx(0.5 * bias * (x[-1] - x[0]), rel=0.02)
        assert pb[0] - phi[0] == pytest.approx(-miss, rel=0.02)
    else:
        assert abs(miss) < 1e-4 * scale
    if feedback == "eta":
        assert np.array_equal(pb, phi)


def test_gap_under_a_body_is_bridged():
    """A floating body's footprint arrives as NaN (the near field finds the hull there, not a free
    surface).  Between SPH values the gap is bridged linearly: η from the SPH surface either side (a
    linear SPH surface comes back exactly, not the far field's), with η-only feedback the far field's
    Φ̃ from its own values either side, with Φ̃ feedback the velocities of the integral (u = 0.05 m/s
    bridged: Φ̃ a straight line).  A gap reaching the zone's end takes the far field's surface."""
    x = np.arange(20.0, 25.0 + 1e-9, 0.1)
    zp = _zone(x)
    zp.relaxation = 0.0
    eta_sph = 0.01 + 0.002 * (x - 20.0)              # a tilted SPH surface, m
    eta_ff = np.full_like(x, -0.05)                   # a far field that differs everywhere, m
    body = (x > 22.3) & (x < 22.7)
    gapped = np.where(body, np.nan, eta_sph)
    u = np.where(body, np.nan, 0.05)
    w0 = np.where(body, np.nan, 0.0)
    phi_ff = np.where(body, 7.0, 0.3 * (x - 20.0))    # a far-field Φ̃ with a spike under the body, m²/s
    e, p = returned_surface(zp, gapped, u, w0, eta_ff, phi_ff, filter=False, feedback="eta")
    assert np.abs(e - eta_sph).max() < 1e-12
    assert np.abs(p - 0.3 * (x - 20.0)).max() < 1e-12
    _, p = returned_surface(zp, gapped, u, w0, eta_sph, np.zeros_like(x), filter=False, feedback="eta-phi")
    assert np.abs(p - 0.05 * (x - 20.0)).max() < 1e-6
    end = x > 24.5                                     # a gap that reaches the downstream end
    e2, p2 = returned_surface(zp, np.where(end, np.nan, eta_sph), u * 0 + 0.05, w0 * 0, eta_ff, phi_ff,
                              filter=False, feedback="eta")
    assert np.array_equal(e2[end], eta_ff[end]) and np.abs(e2[~end] - eta_sph[~end]).max() < 1e-12
    assert np.array_equal(p2, phi_ff)


@pytest.mark.parametrize("dp", [0.05, 0.1])  # 0.1: h = 0.17 m > dx, the filter acts (7 points)
def test_returned_surface_is_the_interface_maths(dp):
    """The broker's cached operators (ZonePlan.weights / surface_filter / potential_ops) give what the
    interface functions give called one by one: savgol_surface, relax_surface (eq. 5), surface_potential (eq. 4)."""
    from wavecouple.services.coupling.interface import relax_surface, savgol_surface, smoothing_length, surface_potential
    rng = np.random.default_rng(3)
    x = np.arange(20.0, 25.0 + 1e-9, 0.1)
    zp = ZonePlan(name="z", x0=20.0, x1=25.0, relaxation=1.5, dp=dp, x_req=x, layer_z={}, layer_x_rest={},
                  nbodies=0, particles=0)
    eta_sph, u, w, eta_ff, phi_ff = (0.01 * rng.standard_normal(x.size) for _ in range(5))
    e, p = returned_surface(zp, eta_sph, u, w, eta_ff, phi_ff, filter=True)
    e_ref = relax_surface(x, 20.0, 25.0, 1.5, savgol_surface(x, eta_sph, smoothing_length(dp)), eta_ff)
    p_ref = relax_surface(x, 20.0, 25.0, 1.5, surface_potential(x, u, w, e_ref, phi_ff[0]), phi_ff)
    np.testing.assert_allclose(e, e_ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-15)
    if dp == 0.1:
        assert np.abs(e_ref - relax_surface(x, 20.0, 25.0, 1.5, eta_sph, eta_ff)).max() > 1e-3  # the filter did act


def test_eta_only_feedback_is_the_interface_maths():
    """η-only feedback (the shipped scenes): Φ̃ is the far field's, relaxed against its own 5-point
    Savitzky–Golay filtered copy (ZonePlan.phi_filter, cached) — what savgol_surface(x, Φ̃, 2 dx) gives."""
    from wavecouple.services.coupling.interface import relax_surface, savgol_surface, smoothing_length
    rng = np.random.default_rng(4)
    x = np.arange(20.0, 25.0 + 1e-9, 0.1)
    zp = ZonePlan(name="z", x0=20.0, x1=25.0, relaxation=1.5, dp=0.05, x_req=x, layer_z={}, layer_x_rest={},
                  nbodies=0, particles=0)
    eta_sph, u, w, eta_ff, phi_ff = (0.01 * rng.standard_normal(x.size) for _ in range(5))
    e, p = returned_surface(zp, eta_sph, u, w, eta_ff, phi_ff, filter=True, feedback="eta")
    e_ref = relax_surface(x, 20.0, 25.0, 1.5, savgol_surface(x, eta_sph, smoothing_length(0.05)), eta_ff)
    p_ref = relax_surface(x, 20.0, 25.0, 1.5, savgol_surface(x, phi_ff, 0.2), phi_ff)
    np.testing.assert_allclose(e, e_ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-15)
    assert np.abs(p_ref - phi_ff).max() > 1e-3  # the Φ̃ filter did act
