"""Tiny stand-ins for the solvers, with the real solvers' method names: for protocol tests and the
coupling-overhead benchmark (they do almost nothing, so what is measured is messaging + broker).

Use them through the services' ``--factory`` option::

    python -m wavecouple.services.farfield.service --connect tcp/127.0.0.1:7447 --factory wavecouple.services.broker.fakes:farfield
    python -m wavecouple.services.nearfield.service --zone z1 --connect ... --factory wavecouple.services.broker.fakes:nearfield

Environment knobs (tests): ``WAVECOUPLE_FAKE_DIE_AT=<step>`` makes a fake near field exit
abruptly (``os._exit``) when driven at that step; ``WAVECOUPLE_FAKE_SLEEP=<s>`` adds a sleep per step;
``WAVECOUPLE_FAKE_FIRST_SLEEP=<s>`` a sleep to a near field's first step only (as a cold numba cache does).
"""
from __future__ import annotations

import json
import math
import os
import time

import numpy as np

G = 9.81


class FakeFarField:
    """An Airy wave that 'steps' analytically; ``overwrite`` is remembered (and counted) but changes nothing."""

    def __init__(self, length: float, dx: float, dt: float, depth: float, height: float, period: float):
        self.x = np.linspace(0.0, length, int(round(length / dx)) + 1)
        self.dx, self.dt, self.depth, self.H, self.T = dx, dt, depth, height, period
        self.omega = 2 * math.pi / period
        k = self.omega ** 2 / G
        for _ in range(50):
            k = self.omega ** 2 / (G * math.tanh(k * depth))
        self.k = k
        self.t = 0.0
        self.step_index = 0
        self.overwrites = 0

    def step(self) -> None:
        self.step_index += 1
        self.t = self.step_index * self.dt
        if (s := os.environ.get("WAVECOUPLE_FAKE_SLEEP")):
            time.sleep(float(s))

    def surface(self, x):
        x = np.asarray(x, float)
        a = 0.5 * self.H
        th = self.k * x - self.omega * self.t
        eta = a * np.cos(th)
        phi = a * G / self.omega * np.sin(th)
        return eta, phi

    def velocity(self, x, z):
        x, z = np.broadcast_arrays(np.asarray(x, float), np.asarray(z, float))
        a, k, d = 0.5 * self.H, self.k, self.depth
        th = k * x - self.omega * self.t
        zc = np.minimum(z, 0.0)
        u = a * self.omega * np.cosh(k * (zc + d)) / np.sinh(k * d) * np.cos(th)
        w = a * self.omega * np.sinh(k * (zc + d)) / np.sinh(k * d) * np.sin(th)
        return u, w

    def grid_points_in(self, x_lo, x_hi):
        tol = 1e-9 * self.dx
        return self.x[(self.x >= x_lo - tol) & (self.x <= x_hi + tol)].copy()

    def overwrite(self, x_lo, x_hi, x_pts, eta_vals, phi_vals=None):
        self.overwrites += 1

    def save_checkpoint(self, group):
        group.attrs["fake"] = json.dumps(dict(t=self.t, step_index=self.step_index, overwrites=self.overwrites))


class FakeNearField:
    """Echoes: its surface is a flat sea moved by the layers; one body bobbing if the zone has one."""

    def __init__(self, x0: float, x1: float, dp: float, depth: float, nbodies: int = 0):
        self.x0, self.x1, self.dp = x0, x1, dp
        self.layer_z = {s: np.arange(-depth + 0.5 * dp, 0.0, dp) for s in ("left", "right")}
        self.layer_x_rest = {"left": x0, "right": x1}
        self._d = {s: np.zeros_like(z) for s, z in self.layer_z.items()}
        self.t = 0.0
        self.nbodies = nbodies
        self._substeps = 0
        self._steps = 0
        self.particles = int((x1 - x0) * depth / dp ** 2)

    @property
    def layer_displacement(self):
        return {s: d.copy() for s, d in self._d.items()}

    def advance(self, t_end, left=None, right=None, relax=None):
        self._steps += 1
        die = os.environ.get("WAVECOUPLE_FAKE_DIE_AT")
        if die is not None and self._steps > int(die):
            os._exit(9)  # an abrupt death: no Error, no goodbye
        if (s := os.environ.get("WAVECOUPLE_FAKE_SLEEP")):
            time.sleep(float(s))
        if self._steps == 1 and (s := os.environ.get("WAVECOUPLE_FAKE_FIRST_SLEEP")):
            time.sleep(float(s))
        if left is not None:
            self._d["left"] = np.asarray(left[1], float).copy()
        if right is not None:
            self._d["right"] = np.asarray(right[1], float).copy()
        self.t = float(t_end)
        self._substeps += 3
        return 3

    def surface_elevation(self, xs):
        xs = np.asarray(xs, float)
        slope = (float(np.mean(self._d["left"])) - float(np.mean(self._d["right"]))) / max(self.x1 - self.x0, 1e-9)
        return slope * (xs - self.x0) * 0.01

    def surface_velocity(self, xs, extrapolate=False):
        xs = np.asarray(xs, float)
        return np.zeros_like(xs), np.zeros_like(xs)

    def bodies_state(self):
        zc = 0.01 * math.sin(self.t)
        return [dict(position=(0.5 * (self.x0 + self.x1), zc, 0.0), velocity=(0.0, 0.01 * math.cos(self.t), 0.0),
                     force=(0.0, 1.0, 0.0)) for _ in range(self.nbodies)]

    def body_extents(self):
        """No footprint: the fake's flat sea has no hull to hide (NearField.body_extents' interface)."""
        return []

    def diagnostics(self):
        return dict(particles=self.particles, substeps=self._substeps, compute_s=0.0, dt_last=1e-3,
                    fluid_volume=float((self.x1 - self.x0)), lost_particles=0)

    def save_checkpoint(self, group):
        group.attrs["fake"] = json.dumps(dict(t=self.t, substeps=self._substeps))
        for s, d in self._d.items():
            group.create_dataset(f"layer_d_{s}", data=d)


def farfield(scene) -> FakeFarField:
    f, w = scene.flume, scene.wave
    depth = f.depth if f.depth is not None else f.depth_at(0.0)
    return FakeFarField(f.length, scene.farfield.dx, scene.farfield.dt, depth, w.height, w.period)


def nearfield(scene, zone_name: str) -> FakeNearField:
    z = scene.zone(zone_name)
    depth = scene.flume.depth_at(0.5 * (z.x[0] + z.x[1]))
    return FakeNearField(z.x[0], z.x[1], z.dp, depth, nbodies=len(z.bodies))


def tiny_scene(mode: str = "two-way", zones: int = 1, duration: float = 0.5, bodies: bool = False,
               timeout_s: float = 30.0) -> dict:
    """A small scene dict (6 m flume, 0.3 m deep, dx 0.1 m, dp 0.05 m zones of 1 m) for tests and benchmarks."""
    zs = []
    for i, x0 in enumerate([2.0, 3.3][:zones]):
        z = {"name": f"z{i + 1}", "x": [x0, x0 + 1.0], "dp": 0.05, "relaxation": 0.2}
        if bodies:
            z["bodies"] = [{"shape": "box", "x": x0 + 0.5, "width": 0.2, "draft": 0.1, "dof": ["heave"]}]
        zs.append(z)
    return {
        "name": f"tiny-{mode}-{zones}z",
        "flume": {"length": 6.0, "depth": 0.3},
        "wave": {"theory": "airy", "height": 0.03, "period": 1.2, "ramp": 1.0},
        "farfield": {"dx": 0.1, "levels": 8, "order": 4, "dt": 0.05, "generation": [0.0, 1.5],
                     "absorption": [4.7, 6.0]},
        "zones": zs,
        "coupling": {"mode": mode, "timeout_s": timeout_s},
        "run": {"duration": duration, "gauges": [1.0, 3.0, 4.5]},
    }
