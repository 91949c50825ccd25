"""The transport-free coupling package (wavecouple.services.coupling): nothing in it imports the
transport, and its pure step (coupling.step) maps the two sides' states of a step to what each
side gets next without touching its inputs."""
from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from wavecouple.schemas.messages import (Diagnostics, FarfieldState, NearfieldState, Overwrite, Surface,
                                         Velocities)
from wavecouple.schemas.scene import validate_scene
from wavecouple.services.broker.fakes import tiny_scene
from wavecouple.services.broker.state import BrokerState
from wavecouple.services.coupling.interface import relax_weights
from wavecouple.services.coupling.step import Coupling, Layers, drive, points, step, writer_zones
from wavecouple.services.coupling.zone import zone_plan

COUPLING = Path(__file__).resolve().parents[1] / "services" / "coupling"
FORBIDDEN = ("zenoh", "wavecouple.services.transport", "wavecouple.services.protocol")


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in the file, wherever it stands; relative ones resolved."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = "wavecouple.services.coupling" if node.level else ""
            mod = ".".join(p for p in (base, node.module or "") if p)
            out += [(node.lineno, mod)] + [(node.lineno, f"{mod}.{a.name}") for a in node.names]
    return out


def test_the_coupling_package_imports_no_transport():
    files = sorted(COUPLING.rglob("*.py"))
    assert {p.name for p in files} >= {"__init__.py", "interface.py", "zone.py", "step.py", "inprocess.py"}
    bad = [f"{p.name}:{line}: {mod}" for p in files for line, mod in imports(p)
           if any(mod == f or mod.startswith(f + ".") for f in FORBIDDEN)]
    assert not bad, "services/coupling must stay free of transport:\n" + "\n".join(bad)


def setup(mode="two-way"):
    scene, _ = validate_scene(tiny_scene(mode, 1, duration=0.5))
    z = scene.zones[0]
    x_req = np.arange(20, 31) * 0.1
    lz = np.linspace(-0.275, -0.025, 6)
    zp = zone_plan(z, scene.farfield.dx, x_req, layer_z={"left": lz, "right": lz},
                   layer_x_rest={"left": 2.0, "right": 3.0}, nbodies=0, particles=100)
    return scene, Coupling.from_scene(scene, {z.name: zp}), zp


def farfield_state(c, zp, u=0.1):
    vel = {s: Velocities(uw=np.vstack([np.full(6, u), np.zeros(6), np.full(6, u), np.zeros(6)])) for s in ("left", "right")}
    for side, (xs, zs) in zp.relax_grid.items():
        vel[f"relax_{side}"] = Velocities(uw=np.zeros((4, len(xs) * len(zs))))
    x = zp.x_req
    return FarfieldState(run_id="r", step=0, t=c.dt, sender="farfield", velocities={zp.name: vel},
                         surface={zp.name: Surface(eta=0.01 * np.sin(x), phi=0.02 * np.cos(x))},
                         gauges=np.zeros(3), compute_s=0.0)


def nearfield_state(zp, eta):
    n = len(zp.x_req)
    return NearfieldState(run_id="r", step=0, t=0.05, sender=f"nearfield/{zp.name}", zone=zp.name, eta_sph=eta,
                          u_s=np.zeros(n), w_s=np.zeros(n), step_s=0.0,
                          diagnostics=Diagnostics(particles=100, substeps=3, compute_s=0.0, dt_last=1e-3,
                                                  fluid_volume=0.3, lost_particles=0))


def test_points_are_the_layers_where_they_are_and_the_relaxation_grids():
    _, c, zp = setup()
    layers = Layers(disp={zp.name: {"left": np.full(6, 0.01), "right": np.full(6, -0.02)}}, u_prev={})
    p = points(c, layers)[zp.name]
    np.testing.assert_array_equal(p["left"].x, 2.01)
    np.testing.assert_array_equal(p["right"].x, 2.98)
    np.testing.assert_array_equal(p["left"].z, zp.layer_z["left"])
    assert set(p) == {"left", "right"} | set(zp.relax_points)


def test_drive_moves_the_layers_and_leaves_its_inputs_alone():
    scene, c, zp = setup()
    layers = Layers.at_rest(c)
    ff = farfield_state(c, zp, u=0.1)
    bodies, nxt = drive(c, layers, ff)
    tau = 4.0 * scene.wave.period  # the default restoring time
    np.testing.assert_allclose(nxt.disp[zp.name]["left"], 0.1 * c.dt * np.exp(-c.dt / tau), rtol=1e-15)
    np.testing.assert_array_equal(layers.disp[zp.name]["left"], 0.0)  # the input is untouched
    d = bodies[zp.name]
    assert d["zone"] == zp.name and d["left_end"] is nxt.disp[zp.name]["left"]
    np.testing.assert_array_equal(d["x_req"], zp.x_req)
    # the next step is Adams–Bashforth 2 with the u just used
    _, nxt2 = drive(c, nxt, farfield_state(c, zp, u=0.2))
    want = (nxt.disp[zp.name]["left"] + c.dt * (1.5 * 0.2 - 0.5 * 0.1)) * np.exp(-c.dt / tau)
    np.testing.assert_allclose(nxt2.disp[zp.name]["left"], want, rtol=1e-15)


@pytest.mark.parametrize("mode", ["two-way", "one-way"])
def test_step_returns_the_feedback_and_the_rows(mode):
    _, c, zp = setup(mode)
    ff = farfield_state(c, zp)
    eta_sph = 0.012 * np.sin(zp.x_req)
    _, nxt = drive(c, Layers.at_rest(c), ff)
    out = step(c, ff, {zp.name: nearfield_state(zp, eta_sph)}, nxt)
    row = out.rows[zp.name]
    w = relax_weights(zp.x_req, zp.x0, zp.x1, zp.relaxation)
    np.testing.assert_allclose(row["eta"], w * eta_sph + (1 - w) * ff.surface[zp.name].eta, rtol=0, atol=1e-15)
    assert row["eta"][0] == ff.surface[zp.name].eta[0]  # the zone's edge: the far field's own
    np.testing.assert_array_equal(row["layer_left"], nxt.disp[zp.name]["left"])
    if mode == "two-way":
        ow = out.feedback[zp.name]
        assert isinstance(ow, Overwrite) and (ow.x_lo, ow.x_hi) == (zp.x0, zp.x1)
        np.testing.assert_array_equal(ow.eta, row["eta"])
    else:
        assert out.feedback == {}
    plain = writer_zones(out.rows)[zp.name]
    assert plain["diagnostics"]["substeps"] == 3 and plain["bodies"] == []
    assert not isinstance(row["diagnostics"], dict)  # the rows themselves are left as they were


def test_the_broker_state_holds_the_layers_exactly():
    _, c, zp = setup()
    st = BrokerState(run_id="r", scene_hash="h")
    _, nxt = drive(c, Layers.at_rest(c), farfield_state(c, zp, u=0.1 / 3))
    for zn, disp in nxt.disp.items():
        st.set_layers(zn, disp, nxt.u_prev[zn])
    back = BrokerState.from_json(st.to_json()).layers()
    for s in ("left", "right"):
        np.testing.assert_array_equal(back.disp[zp.name][s], nxt.disp[zp.name][s])
        np.testing.assert_array_equal(back.uprev(zp.name, s), nxt.u_prev[zp.name][s])
    assert BrokerState(run_id="r", scene_hash="h").layers().uprev(zp.name, "left") is None
