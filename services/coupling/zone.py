"""The zone plan: one near-field zone as the coupling sees it once the run has formed — its place
in the flume, the far-field points inside it (x_req), its end layers, its velocity-relaxation grids
and the interface maths' linear operators on x_req, built once and cached."""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from wavecouple.schemas.messages import Points
from wavecouple.services.coupling.interface import (potential_operators, relax_weights, savgol_operator,
                                                    smoothing_length, surface_potential)

__all__ = ["ZonePlan", "relax_grids", "zone_plan"]


@dataclass
class ZonePlan:
    """One zone, fixed once the run has formed (its operators are cached on first use: build a new
    ZonePlan rather than change one)."""
    name: str
    x0: float
    x1: float
    relaxation: float
    dp: float
    x_req: np.ndarray
    layer_z: dict[str, np.ndarray]
    layer_x_rest: dict[str, float]
    nbodies: int
    particles: int
    # SPH velocity-relaxation grids per side: (columns x, levels z), m; empty when off
    relax_grid: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    @cached_property
    def relax_points(self) -> dict[str, Points]:
        """The grid nodes, z-major, as far-field sample sets relax_left / relax_right (fixed for the
        run: built once, sent in every Step)."""
        out = {}
        for side, (xs, zs) in self.relax_grid.items():
            X, Z = np.meshgrid(xs, zs)
            out[f"relax_{side}"] = Points(x=X.ravel(), z=Z.ravel())
        return out

    @cached_property
    def weights(self) -> np.ndarray:
        """Eq. 5's w on x_req (1: the SPH surface, 0: the far field's)."""
        return relax_weights(self.x_req, self.x0, self.x1, self.relaxation)

    @cached_property
    def surface_filter(self) -> np.ndarray | None:
        """The Savitzky–Golay filter of features shorter than h as a matrix; None where it is a no-op."""
        S = savgol_operator(self.x_req, smoothing_length(self.dp))
        return None if np.array_equal(S, np.eye(len(self.x_req))) else S

    @cached_property
    def phi_filter(self) -> np.ndarray:
        """The 5-point quadratic Savitzky–Golay filter (±2 dx) of the far field's Φ̃ under η-only feedback."""
        return savgol_operator(self.x_req, 2.0 * (self.x_req[1] - self.x_req[0]))

    @cached_property
    def potential_ops(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(D, Q) of eq. 4's integral on x_req; None with fewer than 4 points (the trapezoid rule)."""
        return potential_operators(self.x_req) if len(self.x_req) >= 4 else None

    @cached_property
    def ff_weights(self) -> np.ndarray:
        """1 − w: the far field's share of the returned surface."""
        return 1.0 - self.weights

    def relax(self, sph, ff) -> np.ndarray:
        """Eq. 5: w·sph + (1 − w)·ff on x_req (interface.relax_surface, weights cached)."""
        return self.weights * sph + self.ff_weights * ff

    def potential(self, u_s, w_s, eta, phi_upstream: float) -> np.ndarray:
        """Eq. 4: Φ̃ on x_req from the surface velocities (interface.surface_potential, operators cached)."""
        if self.potential_ops is None:
            return surface_potential(self.x_req, u_s, w_s, eta, phi_upstream)
        D, Q = self.potential_ops
        return phi_upstream + Q @ (u_s + w_s * (D @ eta))


def relax_grids(zone, dx_ff: float, layer_z: dict[str, np.ndarray]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Uniform (x, z) grids over the zone's SPH velocity-relaxation zones, one per end: columns at most
    one far-field dx apart (at least 3), levels spanning that end's layers (bed to above the crest)."""
    length = zone.sph_relaxation_length()
    if length <= 0:
        return {}
    nx = max(3, int(np.ceil(length / dx_ff - 1e-9)) + 1)
    x0, x1 = float(zone.x[0]), float(zone.x[1])
    out = {}
    for side, (a, b) in (("left", (x0, x0 + length)), ("right", (x1 - length, x1))):
        lz = np.asarray(layer_z[side], float)
        out[side] = (np.linspace(a, b, nx), np.linspace(lz.min(), lz.max(), max(2, lz.size)))
    return out


def zone_plan(zone, dx_ff: float, x_req, layer_z: dict[str, np.ndarray], layer_x_rest: dict[str, float],
              nbodies: int, particles: int) -> ZonePlan:
    """The plan of scene zone ``zone`` from what its two sides reported when the run formed: the far
    field's points inside it (``x_req``, m) and the near field's end layers (heights ``layer_z``, m,
    rest positions ``layer_x_rest``, m), bodies and particles."""
    layer_z = dict(layer_z)
    return ZonePlan(name=zone.name, x0=float(zone.x[0]), x1=float(zone.x[1]), relaxation=float(zone.relaxation),
                    dp=float(zone.dp), x_req=np.asarray(x_req, float), layer_z=layer_z,
                    layer_x_rest=dict(layer_x_rest), nbodies=int(nbodies), particles=int(particles),
                    relax_grid=relax_grids(zone, dx_ff, layer_z))
