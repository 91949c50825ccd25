"""The linear radiation–diffraction reference of a floating 2D section (services/waves/floating.py).

Each check is one the method must meet whatever the body: Green's identity for a known harmonic
function, converging at the panel method's rate; energy conservation (|R|² + |T|² = 1 for the body
held fixed and for it heaving freely, without extra damping); the radiation damping from the hull
pressure against the radiated wave's energy flux; the Haskind relation; and Newman's energy relation
for a symmetric 2D body, b = |F/A|² / (2 ρ g c_g), which ties the diffraction and radiation solves
together.  Tolerances: what the panel sizes used here resolve (the errors fall as the panels shrink;
the convergence test shows it).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from services.waves.floating import Section, _boundary, _panel_integrals, heave_response, natural_period
from services.waves.linear import solve_dispersion

# the WEC case of the paper (section III.C): a 0.315 m wide cylinder-hemisphere section at 0.3232 m draft
WEC = Section(shape="cylinder-hemisphere", width=0.315, draft=0.3232)
OMEGA, DEPTH, RHO, G = 2 * math.pi / 1.6, 0.7, 1000.0, 9.81


@pytest.fixture(scope="module")
def wec():
    return heave_response(WEC, omega=OMEGA, depth=DEPTH, panel=0.01, panel_far=0.05)


def _identity_residual(panel: float) -> float:
    """rms of ½φ + Hφ − G ∂φ/∂n over the WEC domain's panels, for φ = e^{κz} cos κx, over max |φ| (the
    largest residuals sit at the panels next to the domain's corners, and fall as O(h) there)."""
    a, b, _ = _boundary(WEC, DEPTH, 3.0, panel, 2 * panel)
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    normal = np.column_stack([d[:, 1], -d[:, 0]]) / length[:, None]
    mid = 0.5 * (a + b)
    Gm, Hm = _panel_integrals(mid, a, b, normal)
    kap = 2.0
    x, z = mid[:, 0], mid[:, 1]
    phi = np.exp(kap * z) * np.cos(kap * x)
    q = kap * np.exp(kap * z) * (-np.sin(kap * x) * normal[:, 0] + np.cos(kap * x) * normal[:, 1])
    res = 0.5 * phi + Hm @ phi - Gm @ q
    return float(np.sqrt(np.mean(res ** 2)) / np.max(np.abs(phi)))


def test_greens_identity_holds_and_converges():
    r1, r2 = _identity_residual(0.04), _identity_residual(0.02)
    assert r2 < 5e-4, r2
    assert r1 / r2 > 2.0, (r1, r2)  # measured 2.4: better than first order


def test_energy_is_conserved_fixed_and_free(wec):
    fixed = abs(wec.reflection_fixed) ** 2 + abs(wec.transmission_fixed) ** 2
    free = abs(wec.reflection()) ** 2 + abs(wec.transmission()) ** 2
    assert fixed == pytest.approx(1.0, abs=0.01)
    assert free == pytest.approx(1.0, abs=0.01)
    # extra damping takes energy out of the wave
    assert abs(wec.reflection(100.0)) ** 2 + abs(wec.transmission(100.0)) ** 2 < free - 0.05


def test_damping_from_pressure_matches_radiated_energy_flux(wec):
    assert wec.damping > 0 and wec.added_mass > 0
    assert wec.damping == pytest.approx(wec.damping_flux, rel=0.005)


def test_haskind_and_newman_relations(wec):
    assert abs(wec.excitation - wec.haskind) < 0.002 * abs(wec.excitation)
    k = solve_dispersion(OMEGA, DEPTH, G)
    cg = 0.5 * OMEGA / k * (1 + 2 * k * DEPTH / math.sinh(2 * k * DEPTH))
    assert wec.damping == pytest.approx(abs(wec.excitation) ** 2 / (2 * RHO * G * cg), rel=0.01)


def test_response_converges_with_panel_size(wec):
    fine = heave_response(WEC, omega=OMEGA, depth=DEPTH, panel=0.005, panel_far=0.025)
    assert abs(fine.rao()) == pytest.approx(abs(wec.rao()), rel=0.002)
    assert fine.added_mass == pytest.approx(wec.added_mass, rel=0.005)
    assert fine.damping == pytest.approx(wec.damping, rel=0.005)


def test_hydrostatics_of_the_section():
    R = 0.5 * WEC.width
    assert WEC.area == pytest.approx(WEC.width * (WEC.draft - R) + 0.5 * math.pi * R * R)
    assert Section(shape="circle", width=0.4, draft=0.2).area == pytest.approx(0.5 * math.pi * 0.2 ** 2)
    assert Section(shape="circle", width=0.4, draft=0.2).waterplane == pytest.approx(0.4)
    assert Section(shape="box", width=0.3, draft=0.1).area == pytest.approx(0.03)


def test_natural_period_is_where_stiffness_meets_inertia():
    Tn, zeta = natural_period(WEC, depth=DEPTH, panel=0.02)
    r = heave_response(WEC, omega=2 * math.pi / Tn, depth=DEPTH, panel=0.02)
    assert (2 * math.pi / Tn) ** 2 * (r.mass + r.added_mass) == pytest.approx(r.stiffness, rel=1e-4)
    assert 0 < zeta < 1


@pytest.mark.parametrize("kw, field", [(dict(shape="sphere", width=1, draft=0.5), "shape"),
                                        (dict(shape="box", width=0, draft=0.5), "width"),
                                        (dict(shape="cylinder-hemisphere", width=0.4, draft=0.1), "draft")])
def test_bad_sections_are_refused_by_name(kw, field):
    with pytest.raises(ValueError, match=field):
        Section(**kw)


@pytest.mark.parametrize("section", [Section(shape="box", width=0.4, draft=0.2),
                                     Section(shape="circle", width=0.4, draft=0.2),
                                     Section(shape="circle", width=0.4, draft=0.3)], ids=lambda s: f"{s.shape}-{s.draft}")
def test_every_shape_conserves_energy_and_meets_haskind(section):
    r = heave_response(section, omega=OMEGA, depth=DEPTH, panel=0.01, panel_far=0.05)
    assert abs(r.reflection_fixed) ** 2 + abs(r.transmission_fixed) ** 2 == pytest.approx(1.0, abs=0.01)
    assert abs(r.reflection()) ** 2 + abs(r.transmission()) ** 2 == pytest.approx(1.0, abs=0.01)
    assert r.damping == pytest.approx(r.damping_flux, rel=0.005)
    assert abs(r.excitation - r.haskind) < 0.002 * abs(r.excitation)
