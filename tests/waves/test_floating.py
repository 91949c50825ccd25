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

from wavecouple.services.waves.floating import Section, _boundary, _panel_integrals, heave_response, natural_period
from wavecouple.services.waves.linear import solve_dispersion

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


# --------------------------------------------------------------------------- sway, heave, roll (motion_response)
# the laboratory's section (Sundsdal et al. 2025; scenes/floating_section.toml): a box with rounded bilges
LAB = Section(shape="box", width=0.4, draft=0.2, bilge_radius=0.0512)
LAB_MASS = dict(kg=0.106, radius_of_gyration=0.144)


def test_rounded_section_hydrostatics_match_its_outline():
    """Area and buoyancy centre from the near field's exact formula against the panel outline's polygon (the
    waterline closes it): the two describe one section."""
    from wavecouple.services.nearfield.geometry import BodySpec

    p = LAB.outline(0.001)
    x, z = np.r_[p[:, 0], p[0, 0]], np.r_[p[:, 1], p[0, 1]]
    cross = x[:-1] * z[1:] - x[1:] * z[:-1]
    area = -0.5 * cross.sum()                                  # clockwise: right waterline, under, left
    zc = -(1 / (6 * area)) * ((z[:-1] + z[1:]) * cross).sum()
    assert LAB.area == pytest.approx(area, rel=1e-5) and LAB.buoyancy_centre == pytest.approx(zc, abs=1e-6)
    nb = BodySpec.from_any(dict(shape="box", x=0.0, width=0.4, draft=0.2, height=0.256, bilge_radius=0.0512))
    assert LAB.area == pytest.approx(nb.area_properties(0.01)[4], rel=1e-12)
    assert Section(shape="box", width=0.4, draft=0.2).buoyancy_centre == -0.1
    with pytest.raises(ValueError, match="bilge_radius"):
        Section(shape="circle", width=0.4, draft=0.2, bilge_radius=0.01)


@pytest.fixture(scope="module")
def lab3():
    from wavecouple.services.waves.floating import motion_response
    return motion_response(LAB, omega=2 * math.pi / 1.158, depth=1.0, dofs=("surge", "heave", "pitch"), **LAB_MASS)


def test_motion_response_heave_is_heave_response_and_roll_is_decoupled(lab3):
    from wavecouple.services.waves.floating import motion_response

    h = heave_response(LAB, omega=2 * math.pi / 1.158, depth=1.0)
    i = lab3.dofs.index("heave")
    assert lab3.added_mass[i, i] == pytest.approx(h.added_mass, rel=1e-9)
    assert lab3.damping[i, i] == pytest.approx(h.damping, rel=1e-9)
    assert lab3.excitation[i] == pytest.approx(h.excitation, rel=1e-9)
    # a symmetric section: heave does not couple with sway or roll; sway and roll do (reciprocity: A, B symmetric)
    for j in (0, 2):
        assert abs(lab3.added_mass[i, j]) < 1e-9 * h.added_mass and abs(lab3.damping[i, j]) < 1e-9 * h.damping
    assert lab3.added_mass[0, 2] == pytest.approx(lab3.added_mass[2, 0], rel=0.01)
    assert lab3.damping[0, 2] == pytest.approx(lab3.damping[2, 0], rel=0.01)
    two = motion_response(LAB, omega=2 * math.pi / 1.158, depth=1.0, dofs=("heave", "pitch"), **LAB_MASS)
    assert two.amplitude("heave") == pytest.approx(abs(h.rao()), rel=1e-9)


def test_motion_response_conserves_energy_and_damping_matches_the_radiated_flux(lab3):
    from wavecouple.services.waves.floating import motion_response

    k, d, w = lab3.k, 1.0, lab3.omega
    cg = 0.5 * w / k * (1 + 2 * k * d / math.sinh(2 * k * d))
    for j in range(3):   # b_jj = ρ g c_g (|η_right|² + |η_left|²), from the waves radiated both ways
        flux = 1000.0 * 9.81 * cg * (abs(lab3.radiated_right[j]) ** 2 + abs(lab3.radiated_left[j]) ** 2)
        assert lab3.damping[j, j] == pytest.approx(flux, rel=0.01)
    for dofs in (("surge", "heave", "pitch"), ("heave", "pitch")):
        r = lab3 if len(dofs) == 3 else motion_response(LAB, omega=w, depth=1.0, dofs=dofs, **LAB_MASS)
        assert abs(r.reflection()) ** 2 + abs(r.transmission()) ** 2 == pytest.approx(1.0, abs=0.01)
        assert abs(r.reflection({"heave": 100.0})) ** 2 + abs(r.transmission({"heave": 100.0})) ** 2 < 0.99


def test_the_linear_section_is_the_laboratorys():
    """GM and the natural periods of heave and of roll with sway held, against the tank's documented values
    (GM 0.0629 m from its heel test; decay periods 1.17 s and 1.28 s): the section, KG and radius of gyration
    modelled are the experiment's."""
    from wavecouple.services.waves.floating import motion_response, natural_period_dof

    r = motion_response(LAB, omega=5.0, depth=1.0, dofs=("heave", "pitch"), panel=0.02, **LAB_MASS)
    assert r.gm == pytest.approx(0.0629, rel=0.01)
    assert natural_period_dof(LAB, "heave", depth=1.0, panel=0.02)[0] == pytest.approx(1.17, rel=0.01)
    assert natural_period_dof(LAB, "pitch", depth=1.0, panel=0.02, **LAB_MASS)[0] == pytest.approx(1.28, rel=0.02)


def test_free_decay_rings_at_the_natural_period_and_the_radiation_damping():
    """Cummins' equation from the frequency-domain coefficients: the fitted decay has the natural period and
    radiation damping ratio of natural_period_dof within what a decay's frequency-dependent damping allows
    (measured with the default grid and panels: T −2.2 %, ζ −7 %; with this coarse one −2.5 %, −3.6 %)."""
    from wavecouple.services.waves.decay import fit_decay
    from wavecouple.services.waves.floating import free_decay, natural_period_dof

    tn, zeta = natural_period_dof(LAB, "heave", depth=0.6, panel=0.04)
    om = np.r_[np.geomspace(0.05, 3.0, 4), np.linspace(3.5, 11.0, 10), np.geomspace(13.0, 40.0, 3)]
    t, x = free_decay(LAB, "heave", depth=0.6, offset=0.02, duration=4.0, dt=0.01, omegas=om, panel=0.04)
    f = fit_decay(t, x)
    assert x[0] == 0.02 and abs(f["z_eq"]) < 0.02 * 0.02
    assert f["T_n"] == pytest.approx(tn, rel=0.04) and f["zeta"] == pytest.approx(zeta, rel=0.15)
