"""Body sections of the near field (services/nearfield/geometry.py BodySpec, solver set-up): the rounded box
(bilge radius), the centre of mass (kg), the radius of gyration and a body built rotated.

Exact references: a box with rounded bottom corners is a rectangle less two corner pieces (an r × r square less
a quarter disc, each); with r = width/2 = draft it is a half disc under a rectangle, whose area, centroid and
polar moment have textbook forms (half disc: area πR²/2, centroid 4R/3π from the diameter, second moment about
the diameter πR⁴/8 each way).  Independent of both: a fine sampling of BodySpec.inside.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from wavecouple.services.nearfield import NearField
from wavecouple.services.nearfield import layout as K
from wavecouple.services.nearfield.geometry import BodySpec

LAB = dict(shape="box", x=0.0, width=0.4, draft=0.2, height=0.256, bilge_radius=0.0512)


def _sampled(b: BodySpec, s: float = 2.5e-4):
    """Area, centroid z, polar moment about the centroid and submerged area by sampling b.inside on a grid."""
    xs = b.x - 0.5 * b.width + s * (0.5 + np.arange(int(round(b.width / s))))
    zs = -b.draft + s * (0.5 + np.arange(int(round(b.height / s))))
    gx, gz = np.meshgrid(xs, zs)
    m = b.inside(gx, gz)
    gx, gz = gx[m], gz[m]
    cz = gz.mean()
    return gx.size * s * s, cz, ((gx - b.x) ** 2 + (gz - cz) ** 2).sum() * s * s, np.count_nonzero(gz < 0) * s * s


def test_rounded_box_area_centroid_and_inertia_are_exact():
    b = BodySpec.from_any(LAB)
    area, cx, cz, j, sub = b.area_properties(0.02)
    sa, scz, sj, ssub = _sampled(b)
    assert cx == b.x
    assert area == pytest.approx(sa, rel=2e-4) and sub == pytest.approx(ssub, rel=2e-4)
    assert cz == pytest.approx(scz, abs=2e-5) and j == pytest.approx(sj, rel=5e-4)
    # each corner takes r²(1 − π/4): the submerged area and the mass that floats it
    r = LAB["bilge_radius"]
    assert sub == pytest.approx(0.4 * 0.2 - 2 * r * r * (1 - math.pi / 4), rel=1e-12)
    assert b.mass_properties(0.02)[0] == pytest.approx(1000.0 * sub, rel=1e-12)


def test_rounded_box_with_half_width_radius_is_a_half_disc_under_a_rectangle():
    R, h = 0.15, 0.25                       # width 2R, draft R (the disc's centre at the waterline), height R + h
    b = BodySpec.from_any(dict(shape="box", x=0.3, width=2 * R, draft=R, height=R + h, bilge_radius=R))
    area, cx, cz, j, sub = b.area_properties(0.01)
    a1, a2 = 2 * R * h, 0.5 * math.pi * R * R
    z1, z2 = 0.5 * h, -4 * R / (3 * math.pi)
    A = a1 + a2
    zc = (a1 * z1 + a2 * z2) / A
    j1 = a1 * ((2 * R) ** 2 + h ** 2) / 12 + a1 * (z1 - zc) ** 2
    j2 = 0.25 * math.pi * R ** 4 - a2 * z2 ** 2 + a2 * (z2 - zc) ** 2   # πR⁴/8 about each axis, moved to zc
    assert (area, cx, sub) == (pytest.approx(A, rel=1e-12), 0.3, pytest.approx(a2, rel=1e-12))
    assert cz == pytest.approx(zc, abs=1e-12) and j == pytest.approx(j1 + j2, rel=1e-12)


def test_sharp_box_is_unchanged_and_its_dict_has_no_new_keys():
    b = BodySpec.from_any(dict(shape="box", x=1.0, width=0.2, draft=0.1))
    A = 0.2 * 0.2   # the rectangle's exact values, as before the bilge existed (bit for bit)
    assert b.area_properties(0.0125) == (A, 1.0, -0.1 + 0.5 * 0.2, A * (0.2 ** 2 + 0.2 ** 2) / 12.0, 0.2 * min(0.1, 0.2))
    assert set(b.to_dict()) == {"shape", "x", "width", "draft", "height", "dof", "mass"}
    m, cx, zg, inertia = b.mass_properties(0.0125)
    area, _, cz, jarea, sub = b.area_properties(0.0125)
    assert (m, zg, inertia) == (1000.0 * sub, cz, m * jarea / area)


def test_rounded_outline_inside_and_grown():
    b = BodySpec.from_any(LAB)
    r, R, zb = 0.0512, 0.2, -0.2
    c = (R - r, zb + r)
    d = r * (1 - 1 / math.sqrt(2))          # from the square's corner in to the arc, along the diagonal
    corner = np.array([R - 0.3 * d, zb + 0.3 * d])
    assert not b.inside(*corner) and b.inside(*corner, grow=d)
    on_arc = np.array([c[0] + (r - 1e-6) / math.sqrt(2), c[1] - (r - 1e-6) / math.sqrt(2)])
    assert b.inside(*on_arc) and b.inside(-on_arc[0], on_arc[1])     # both bilges
    assert b.inside(R - 1e-6, zb + r + 1e-6) and b.inside(0.0, zb + 1e-6)   # straight side and bottom


@pytest.mark.parametrize("dp, inset", [(0.02, 0.5), (0.02, 1.0), (0.01, 0.5), (0.04, 1.0)])
def test_rounded_box_ghost_nodes_mirror_across_the_outline(dp, inset):
    """As for the other shapes (test_nf_mdbc): every ghost's mid-point lies on the outline drawn dp/2 outside the
    outer row, the ghost in the fluid; the rows round the bilge are dp apart along the wall's normal."""
    b = BodySpec.from_any(LAB)
    px, pz = b.particles(dp, 4, inset)
    gx, gz = b.ghost_vectors(px, pz, dp, inset)
    wall = b._shrunk((inset - 0.5) * dp)
    mx, mz = px + 0.5 * gx, pz + 0.5 * gz
    assert wall.inside(mx, mz, grow=1e-9).all()
    assert not wall.inside(mx, mz, grow=-1e-9).any()
    assert not wall.inside(px + gx, pz + gz, grow=-1e-9).any()
    assert wall.inside(px, pz).all()
    d = np.hypot(gx, gz)
    outer = d < 1.5 * dp                       # the outer ring: dp from its mirror, √2 dp at the two sharp deck corners
    top = np.isclose(np.abs(px), wall.width / 2 - dp / 2) & np.isclose(pz, -wall.draft + wall.height - dp / 2)
    assert d[outer & ~top] == pytest.approx(np.full((outer & ~top).sum(), dp), rel=1e-6)
    assert d[top] == pytest.approx(np.full(2, math.sqrt(2) * dp), rel=1e-6)
    # spacing along the outer ring: the nearest neighbour of every particle within 0.7–1.3 dp
    ox, oz = px[outer], pz[outer]
    nn = np.sort(np.hypot(ox[:, None] - ox[None, :], oz[:, None] - oz[None, :]), axis=1)[:, 1]
    assert 0.7 * dp < nn.min() and nn.max() < 1.3 * dp


def _tank(body, **kw):
    return NearField(x0=0.0, x1=1.2, dp=0.02, depth=0.5, z_top=0.1, bodies=[dict(x=0.6, **body)], threads=1, **kw)


def test_kg_and_radius_of_gyration_set_the_centre_of_mass_and_inertia():
    lab = {k: v for k, v in LAB.items() if k != "x"}
    nf0 = _tank(dict(lab, dof=["heave", "pitch"]))
    nf1 = _tank(dict(lab, dof=["heave", "pitch"], kg=0.106, radius_of_gyration=0.144))
    nf2 = _tank(dict(lab, dof=["heave", "pitch"], kg=0.106))
    area, _, cz, jarea, sub = BodySpec.from_any(LAB).area_properties(0.02)
    m = 1000.0 * sub                                       # floats at its draft, bilges included
    assert nf0._bmass[0] == pytest.approx(m, rel=1e-12) and nf1._bmass[0] == nf0._bmass[0]
    assert nf0._bpos[0, 1] == pytest.approx(cz) and nf0._binertia[0] == pytest.approx(m * jarea / area)
    assert nf1._bpos[0, 1] == pytest.approx(-0.2 + 0.106) and nf1._binertia[0] == pytest.approx(m * 0.144 ** 2)
    # kg alone: the uniform section's inertia about the new centre (parallel axes)
    assert nf2._binertia[0] == pytest.approx(m * (jarea / area + (cz + 0.2 - 0.106) ** 2))
    # the body's particles hang from the centre of mass: their body-frame offsets are taken from it
    body = nf1.I[K.KIND] == K.BODY
    assert np.allclose(nf1.F[K.Z, body] - nf1.F[K.RZ, body], -0.2 + 0.106)
    # the state reports the centre of mass (the rotation centre) and the inertia in use
    st = nf1.bodies_state()[0]
    assert st["position"][1] == pytest.approx(-0.094) and st["inertia"] == pytest.approx(m * 0.144 ** 2)


def test_a_body_built_rotated_has_no_fluid_inside_and_starts_at_its_angle():
    lab = {k: v for k, v in LAB.items() if k != "x"}
    th = 0.1
    nf = _tank(dict(lab, dof=["heave", "pitch"], kg=0.106, radius_of_gyration=0.144, rotation=th))
    assert nf._bpos[0, 2] == th
    b = nf.bodies[0]
    xg, zg = nf._bpos[0, 0], nf._bpos[0, 1]
    fx, fz, *_ = nf.particles("fluid")
    c, s = math.cos(th), math.sin(th)
    rx, rz = xg + c * (fx - xg) + s * (fz - zg), zg - s * (fx - xg) + c * (fz - zg)   # into the body frame
    assert not b.inside(rx, rz, grow=0.5 * nf.dp - 1e-6).any()
    # its particles are the rest-frame ones turned by th about the centre of mass
    px, pz, *_ = nf.particles("body")
    bx, bz = b.particles(nf.dp, nf.ncols, nf._kw["body_inset"])
    want = np.column_stack([xg + c * (bx - xg) - s * (bz - zg), zg + s * (bx - xg) + c * (bz - zg)])
    got = np.column_stack([px, pz])
    assert np.allclose(np.sort(got, axis=0), np.sort(want, axis=0), atol=1e-12)


@pytest.mark.parametrize("kw, field", [(dict(shape="circle", bilge_radius=0.01), "bilge_radius"),
                                        (dict(bilge_radius=0.3), "bilge_radius"),
                                        (dict(kg=0.3), "kg"), (dict(radius_of_gyration=-1.0), "radius_of_gyration"),
                                        (dict(linear_damping={"roll": 1.0}), "linear_damping"),
                                        (dict(linear_damping={"heave": -1.0}), "linear_damping")])
def test_bad_body_fields_are_refused_by_name(kw, field):
    with pytest.raises(ValueError, match=field):
        BodySpec.from_any(dict(LAB, **kw))


def test_decay_case_takes_the_section_and_a_roll_release(tmp_path):
    import h5py

    from wavecouple.services.nearfield.cases import run_case

    with pytest.raises(ValueError, match="dof"):
        run_case("decay", {"dof": "roll"}, tmp_path / "bad")
    with pytest.raises(ValueError, match="pitch_offset"):
        run_case("decay", {"pitch_offset": 0.05}, tmp_path / "bad")
    lab = {k: v for k, v in LAB.items() if k not in ("x", "shape")}
    p = run_case("decay", dict(lab, dp=0.04, depth=0.6, tank_length=2.0, damping_length=0.5, duration=0.04,
                               output_dt=0.02, offset=0.0, kg=0.106, radius_of_gyration=0.144, dof="heave,pitch",
                               pitch_offset=0.1, boundary="mdbc", threads=1), tmp_path / "ok")
    with h5py.File(p) as f:
        pos = f["case/bodies/0/position"][:]
        m = f["case/bodies/0"].attrs["mass"]
        assert f["case/bodies/0"].attrs["inertia"] == pytest.approx(m * 0.144 ** 2)
    assert pos[0, 2] == 0.1 and pos[0, 1] == pytest.approx(-0.2 + 0.106)


def test_a_linear_damper_adds_its_damping_ratio_to_the_decay(tmp_path):
    """A heave damper c adds c / (2 (m + a) ω_n) = c ω_n / (2 C33) to the decay's damping ratio (linear
    oscillator; C33 = ρ g W, ω_n the SPH's own); the SPH's own damping is the undamped run's.  Tolerance 15 %:
    the fitted ζ of two records of 3 periods at draft/dp 5 (the run-to-run scatter of ζ is ±0.01–0.02 of the
    study's runs, BENCHMARKS.md, against the 0.15 added here)."""
    import h5py

    from wavecouple.services.nearfield.cases import run_case
    from wavecouple.services.waves.decay import fit_decay

    lab = {k: v for k, v in LAB.items() if k not in ("x", "shape")}
    base = dict(lab, dp=0.04, depth=0.6, tank_length=3.6, damping_length=1.0, duration=3.5, output_dt=0.01,
                offset=0.04, boundary="mdbc", alpha=0.005, threads=1)
    c33 = 1000.0 * 9.81 * 0.4
    fits = {}
    for c in (0.0, 2 * 0.15 * c33 / (2 * math.pi / 1.15)):
        with h5py.File(run_case("decay", dict(base, linear_damping={"heave": c} if c else {}), tmp_path / f"c{c:.0f}")) as f:
            fits[c] = fit_decay(f["case/time"][:], f["case/bodies/0/position"][:, 1])
    (c0, f0), (c1, f1) = sorted(fits.items())
    want = c1 * (2 * math.pi / f0["T_n"]) / (2 * c33)
    assert f1["zeta"] - f0["zeta"] == pytest.approx(want, rel=0.15), (f0, f1, want)
