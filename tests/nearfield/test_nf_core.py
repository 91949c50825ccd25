"""Near field: still water, moving layers, probes, checkpoint (coarse dp, 1 thread)."""
import h5py
import numpy as np
import pytest

from wavecouple.services.nearfield import NearField
from wavecouple.services.nearfield.solver import BOUNDARY_METHODS


pytestmark = pytest.mark.usefixtures("one_thread")  # tests/nearfield/conftest.py


@pytest.mark.parametrize("boundary", BOUNDARY_METHODS)
def test_still_water_tank_2s(boundary):
    """Still water, 0.6 m tank, depth 0.3 m, dp = 0.02 m (15 particles deep), 2 s, each boundary method."""
    dp, d = 0.02, 0.3
    nf = NearField(x0=0.0, x1=0.6, dp=dp, depth=d, z_top=0.1, boundary=boundary)
    xq = np.linspace(0.1, 0.5, 9)
    eta0 = nf.surface_elevation(xq)
    nf.advance(2.0)
    assert nf.t == 2.0
    x, z, p = nf.pressure()
    ph = 1000.0 * 9.81 * (-z)
    # every particle deeper than the kernel support (2h + dp/2) below the surface
    deep = z < -(2 * nf.h + 0.5 * dp)
    rel = np.abs(p[deep] - ph[deep]) / ph[deep]
    # the largest single-particle error is chaotic: 1e-12 m position perturbations of the start
    # (10 runs each) gave 1.6-2.9 % for the full-list pass and 1.6-2.8 % for the half-list pass,
    # the 95th percentile 1.38-1.45 % for both; so the bulk within 2 %, no particle beyond 4 %
    assert np.percentile(rel, 95) < 0.02, np.percentile(rel, 95)
    assert rel.max() < 0.04, rel.max()
    # row means below the surface layer (2h thick, where the kernel is truncated)
    rows = np.round((-z - 0.5 * dp) / dp).astype(int)
    for r in range(int(np.ceil(2 * nf.h / dp)), rows.max() + 1):
        m = rows == r
        assert abs(p[m].mean() - ph[m].mean()) / ph[m].mean() < 0.02, r
    # surface within 0.2 dp of its start
    eta = nf.surface_elevation(xq)
    assert np.abs(eta - eta0).max() < 0.2 * dp
    assert np.abs(eta).max() < 0.2 * dp
    # no particle through any wall
    xf, zf, u, w, _ = nf.particles("fluid")
    assert xf.min() > 0.0 and xf.max() < 0.6 and zf.min() > -d
    assert nf.diagnostics()["lost_particles"] == 0
    assert np.hypot(u, w).max() < 0.05


def test_fluid_volume_counts_the_fluid_between_the_layer_stacks():
    """diagnostics()['fluid_volume'] = sum m/rho over the fluid between the stacks: the lattice's
    (x1 - x0) d at rest (rho = rho0 (1 + rho0 g z / B)^(1/7) makes it 0.5 rho0 g d / (7 B) ~ 0.1 %
    smaller with coefsound 20: well inside 0.5 %), the same after the layers move (mass is kept), and
    exactly one particle's m/rho less for a particle put beyond a stack."""
    dp, d = 0.02, 0.2
    nf = NearField(x0=0.0, x1=0.5, dp=dp, depth=d, wave_height=0.02)
    v0 = nf.diagnostics()["fluid_volume"]
    assert abs(v0 / (0.5 * d) - 1) < 5e-3, v0
    nl = nf.layer_z["left"].size
    nf.advance(0.05, left=(0.0, np.full(nl, 0.01)))
    v1 = nf.diagnostics()["fluid_volume"]
    assert abs(v1 / v0 - 1) < 5e-3, (v0, v1)
    from wavecouple.services.nearfield import layout as K
    i = int(np.flatnonzero(nf.I[K.KIND] == K.FLUID)[0])
    rho_i = nf.F[K.RHO, i]
    nf.F[K.X, i] = -0.5 * dp            # behind the left stack (now at x = +0.01 m)
    assert nf.diagnostics()["fluid_volume"] == pytest.approx(v1 - nf.mass / rho_i, rel=1e-12)


def test_layers_land_on_t_end_and_displacement():
    dp = 0.02
    nf = NearField(x0=0.0, x1=0.5, dp=dp, depth=0.2, wave_height=0.02)
    nl, nr = nf.layer_z["left"].size, nf.layer_z["right"].size
    assert nf.layer_z["left"][-1] + 0.5 * dp >= nf.z_top - 1e-9
    d_end = np.linspace(0.0, 0.004, nl)
    n = nf.advance(0.0123, left=(0.0, d_end), right=(0.0, -0.002))
    assert n > 5
    assert nf.t == 0.0123
    np.testing.assert_array_equal(nf.layer_displacement["left"], d_end)
    np.testing.assert_array_equal(nf.layer_displacement["right"], np.full(nr, -0.002))
    n2 = nf.advance(0.02, left=(d_end, d_end + 0.001))
    assert nf.t == 0.02 and n2 > 0
    np.testing.assert_array_equal(nf.layer_displacement["left"], d_end + 0.001)
    np.testing.assert_array_equal(nf.layer_displacement["right"], np.full(nr, -0.002))
    x, z, u, w, _ = nf.particles("layer")
    # every left layer particle sits at rest x + its layer's displacement
    left = x < 0.25
    zl = nf.layer_z["left"]
    k = np.round((z[left] - zl[0]) / dp).astype(int)
    rest = x[left] - (d_end + 0.001)[k]
    cols = np.round((0.0 - rest) / dp - 0.5)
    np.testing.assert_allclose(rest, -dp * (cols + 0.5), atol=1e-12)
    np.testing.assert_allclose(u[left], 0.001 / 0.0077, rtol=1e-9)


def test_surface_gauge_recovers_prescribed_sine():
    """Lattice columns hanging from eta = 3 dp sin(2 pi x / 40 dp): gauge within 0.1 dp."""
    dp = 0.01
    a, lam = 3 * dp, 40 * dp
    xs = np.linspace(0, 1.0, 401)
    surf = np.c_[xs, a * np.sin(2 * np.pi * xs / lam)].tolist()
    nf = NearField(x0=0.0, x1=1.0, dp=dp, depth=0.2, z_top=0.1, surface=surf)
    xq = np.linspace(0.2, 0.8, 121)
    err = nf.surface_elevation(xq) - a * np.sin(2 * np.pi * xq / lam)
    assert np.abs(err).max() < 0.1 * dp
    # DualSPHysics' raw reading sits ~0.22 dp high (documented offset)
    raw = nf.surface_elevation(xq, raw=True) - nf.surface_elevation(xq)
    np.testing.assert_allclose(raw, nf._gauge_offset)
    assert 0.15 * dp < nf._gauge_offset < 0.3 * dp


def test_shepard_velocity_recovers_linear_field():
    from wavecouple.services.nearfield import layout as K
    dp = 0.02
    nf = NearField(x0=0.0, x1=1.0, dp=dp, depth=0.4, z_top=0.1)
    fl = nf.I[K.KIND] == K.FLUID
    nf.F[K.U, fl] = 0.1 + 0.2 * nf.F[K.X, fl]
    nf.F[K.W, fl] = -0.3 * nf.F[K.Z, fl]
    xq = np.linspace(0.3, 0.7, 11)
    zq = np.full(xq.size, -0.2)
    u, w = nf.velocity_at(xq, zq)
    np.testing.assert_allclose(u, 0.1 + 0.2 * xq, atol=1e-6)
    np.testing.assert_allclose(w, 0.06, atol=1e-6)
    us, ws = nf.surface_velocity(xq)
    assert np.all(np.isfinite(us)) and np.all(np.isfinite(ws))
    u2, _ = nf.velocity_at([5.0], [0.0])
    assert np.isnan(u2[0])


def _h5():
    import uuid
    return h5py.File(f"mem-{uuid.uuid4().hex}.h5", "w", driver="core", backing_store=False)


@pytest.mark.parametrize("boundary", BOUNDARY_METHODS)
def test_checkpoint_restore_continue_is_bit_identical(boundary):
    dp = 0.02
    kw = dict(x0=0.0, x1=0.5, dp=dp, depth=0.2, wave_height=0.02, boundary=boundary,
              bodies=[dict(shape="box", x=0.25, width=0.1, draft=0.05, dof=["heave", "pitch"])],
              surface=[[0.0, 0.01], [0.5, -0.01]])
    a = NearField(**kw)
    a.advance(0.03, left=(0.0, 0.002))
    with _h5() as f:
        a.save_checkpoint(f.create_group("nf"))
        b = NearField.load_checkpoint(f["nf"])
    for nf in (a, b):
        nf.advance(0.06, left=(0.002, 0.004), right=(0.0, -0.001))
    np.testing.assert_array_equal(a.F, b.F)
    np.testing.assert_array_equal(a.I, b.I)
    assert a.t == b.t and a.bodies_state() == b.bodies_state()
    np.testing.assert_array_equal(a.surface_elevation([0.1, 0.4]), b.surface_elevation([0.1, 0.4]))
    assert a.diagnostics()["substeps"] == b.diagnostics()["substeps"]


def test_visco_bound_factor_scales_the_wall_drag_only():
    """DualSPHysics' ViscoBoundFactor: the artificial viscosity between fluid and boundary
    particles is alpha x visco_bound_factor.  Fluid sliding at 0.1 m/s over the bed for
    2e-4 s: the bottom row feels the bed's viscous drag with the factor 1 (measured
    -0.11 m/s², opposing the motion) and none with 0 (< 1 % of it: only the pressure terms
    remain, which cancel over a uniform lattice); mid-depth rows, beyond the bed's kernel
    reach, feel neither."""
    from wavecouple.services.nearfield import layout as K
    acc = {}
    for vbf in (1.0, 0.0):
        nf = NearField(x0=0.0, x1=0.6, dp=0.02, depth=0.2, z_top=0.1, visco_bound_factor=vbf)
        fl = nf.I[K.KIND] == K.FLUID
        nf.F[K.U, fl] = 0.1
        x, z = nf.F[K.X, fl], nf.F[K.Z, fl]
        bottom = (z < -0.2 + 0.02) & (x > 0.15) & (x < 0.45)
        mid = (z > -0.12) & (z < -0.08) & (x > 0.15) & (x < 0.45)
        nf.advance(2e-4)
        du = nf.F[K.U, fl] - 0.1
        acc[vbf] = (du[bottom].mean() / 2e-4, du[mid].mean() / 2e-4)
    assert acc[1.0][0] < -0.05, acc
    assert abs(acc[0.0][0]) < 0.01 * abs(acc[1.0][0]), acc
    assert abs(acc[1.0][1]) < 1e-6 and abs(acc[0.0][1]) < 1e-6, acc
    with pytest.raises(ValueError, match="visco_bound_factor"):
        NearField(x0=0.0, x1=0.6, dp=0.02, depth=0.2, visco_bound_factor=-1.0)


def test_body_extents_cover_the_hull_and_its_kernel_reach():
    """body_extents(): a box of width 0.1 m at x = 0.25 m: the span covers the outline and reaches at
    most h + dp/2 beyond it (outer particle row 1 dp inside the outline, widened by h), and follows the
    body when it moves."""
    dp = 0.01
    nf = NearField(x0=0.0, x1=0.5, dp=dp, depth=0.2, wave_height=0.02,
                   bodies=[dict(shape="box", x=0.25, width=0.1, draft=0.05, dof=["heave"])])
    (lo, hi), = nf.body_extents()
    assert 0.2 - nf.h - 0.5 * dp <= lo <= 0.2 and 0.3 <= hi <= 0.3 + nf.h + 0.5 * dp, (lo, hi, nf.h)
    from wavecouple.services.nearfield import layout as K
    body = nf.I[K.KIND, :nf.N] == K.BODY
    nf.F[K.X, :nf.N][body] += 0.02
    (lo2, hi2), = nf.body_extents()
    assert lo2 == pytest.approx(lo + 0.02, abs=1e-12) and hi2 == pytest.approx(hi + 0.02, abs=1e-12)


@pytest.mark.parametrize("boundary", BOUNDARY_METHODS)
def test_cell_pass_fallback_matches_the_list_pass(boundary):
    """The corrector's cell pass (interaction.interact), taken when the predictor drifted past half the
    neighbour list's skin: with skin 0 every corrector step takes it, and the run must match the list pass's
    (skin 0.1 h) particle for particle.  Both sum the same pairs within 2h in a different order, so they differ
    by float64 rounding grown over the run: measured 1.8e-9 m, 2.6e-8 m/s, 2.7e-7 kg/m^3 after 836 steps of a
    moving paddle; the bounds are 50x that, far below what one missed or doubled pair gives (~1e-3 m/s)."""
    from wavecouple.services.nearfield import layout as K
    runs = {}
    for skin in (0.0, 0.1):
        nf = NearField(x0=0.0, x1=0.5, dp=0.02, depth=0.2, wave_height=0.02, neighbour_skin=skin,
                       boundary=boundary)
        steps = nf.advance(0.2, left=(0.0, 0.01))
        fluid = nf.I[K.KIND] == K.FLUID
        order = np.argsort(nf.I[K.PID, fluid])
        runs[skin] = {k: nf.F[getattr(K, k), fluid][order] for k in ("X", "Z", "U", "W", "RHO")}
        runs[skin]["fallbacks"] = nf.diagnostics()["list_fallbacks"]
        runs[skin]["steps"] = steps
    assert runs[0.0]["fallbacks"] == runs[0.0]["steps"] > 100
    assert runs[0.1]["fallbacks"] == 0
    cell, lst = runs[0.0], runs[0.1]
    assert np.abs(lst["U"]).max() > 0.02  # the paddle made a flow to compare
    for k, tol in (("X", 1e-7), ("Z", 1e-7), ("U", 1e-6), ("W", 1e-6), ("RHO", 1e-5)):
        assert np.abs(cell[k] - lst[k]).max() < tol, (k, np.abs(cell[k] - lst[k]).max())
