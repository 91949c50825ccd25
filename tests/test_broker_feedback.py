"""The surface sent back in two-way mode (services.broker.lockstep.returned_surface), per feedback option."""
import numpy as np
import pytest

from services.broker.lockstep import ZonePlan, returned_surface
from services.waves import make_wave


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
