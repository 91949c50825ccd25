"""Drive a NearField zone from a known velocity field, as the coupled run drives it from the
far field: for stand-alone validation of the zone (tests/nearfield/test_nf_relaxation.py,
bench/nearfield_wave_decay.py).

Each coupling step of ``dt`` (s): the end layers move by eq. 3 (2nd-order Adams–Bashforth,
:func:`wavecouple.services.coupling.interface.update_layers`, with the same Stokes-drift restoring time
the broker uses) on the field's horizontal velocity at their current positions, and the
velocity-relaxation zones get the field's (u, w) at t_n and t_{n+1} on a grid over each
relaxation length (the coupling's ``zone.relax_grids``)."""
from __future__ import annotations

import numpy as np

from wavecouple.services.coupling.interface import update_layers

__all__ = ["FieldDrive"]


class FieldDrive:
    """``velocity(x, z, t) -> (u, w)`` (m/s) drives ``nf`` (a NearField with ``relax_length`` > 0).

    ``z_grid`` (m): heights of the relaxation target grid; ``nx``: its points along each
    relaxation length; ``restoring_s`` (s): the layers' drift restoring time (broker: 4 T)."""

    def __init__(self, nf, velocity, *, z_grid, restoring_s, nx=8):
        self.nf, self.velocity = nf, velocity
        self.z_grid = np.asarray(z_grid, float)
        self.restoring_s = float(restoring_s)
        L = nf.relax_length
        self.layer_z = {s: np.asarray(nf.layer_z[s]) for s in ("left", "right")}
        self.grid_x = {"left": np.linspace(nf.x0, nf.x0 + L, nx), "right": np.linspace(nf.x1 - L, nf.x1, nx)}
        self.disp = {s: np.zeros(z.size) for s, z in self.layer_z.items()}
        self._uprev = {s: None for s in self.layer_z}

    def step(self, t, dt):
        """Advance the zone from t to t + dt (s)."""
        new, relax = {}, {}
        for s, lz in self.layer_z.items():
            u, _ = self.velocity(self.nf.layer_x_rest[s] + self.disp[s], lz, t)
            new[s] = update_layers(self.disp[s], u, dt, u_prev=self._uprev[s], method="ab2",
                                   restoring_s=self.restoring_s)
            self._uprev[s] = u
            X, Z = np.meshgrid(self.grid_x[s], self.z_grid)
            u0, w0 = self.velocity(X, Z, t)
            u1, w1 = self.velocity(X, Z, t + dt)
            relax[s] = dict(x=self.grid_x[s], z=self.z_grid, u0=u0, w0=w0, u1=u1, w1=w1)
        self.nf.advance(t + dt, left=(self.disp["left"], new["left"]), right=(self.disp["right"], new["right"]),
                        relax=relax)
        self.disp = new
