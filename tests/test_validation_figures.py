"""The validation campaign's figures, drawn from synthetic results with known content: each panel of
Fig. 8 names its own theory; the WEC figure aligns the two heave records and draws the references."""
from __future__ import annotations

import math

import numpy as np

from wavecouple.services.validation.render import _aligned, fig8, wec_figure


def _png_ok(p):
    from PIL import Image
    with Image.open(p) as im:
        assert im.size[0] > 600 and im.size[1] > 400


def test_fig8_names_each_panel_theory(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    seen = []
    orig = Figure.savefig

    def spy(self, *a, **k):  # the figure's own legends, read before it is written
        seen.extend([[t.get_text() for t in ax.get_legend().get_texts()] for ax in self.axes if ax.get_legend()])
        return orig(self, *a, **k)

    monkeypatch.setattr(Figure, "savefig", spy)
    t = np.linspace(0, 18, 900)
    results = {}
    for case, theory, H, T, d in (("I", "airy", 0.02, 1.5, 0.7), ("II", "stokes2", 0.08, 2.0, 0.7),
                                  ("III", "stokes3", 0.15, 2.0, 0.7), ("IV", "stream", 0.06, 2.0, 0.3)):
        s = dict(t=t, eta=0.5 * H * np.cos(2 * math.pi * t / T), x=22.5)
        results[case] = dict(rows={"sph": {"window": [10.0, 18.0]}}, theory_reference=theory, H=H, T=T, d=d,
                             sph_series=s, ff_alone_series=s)
    _png_ok(fig8(results, tmp_path / "fig8.png"))
    assert len(seen) == 4
    for legend, theory in zip(seen, ("airy", "stokes2", "stokes3", "stream")):
        assert f"theory ({theory})" in legend and "far field alone" in legend


def test_wec_heave_records_aligned_on_their_up_crossing(tmp_path):
    T, a = 1.6, 0.02
    t = np.arange(0, 22, 0.02)
    # the same heave, the stand-alone one 0.37 s later and about another mean: aligned they coincide
    z1 = -0.3 + 1.2 * a * np.sin(2 * math.pi * (t - 0.11) / T)
    z2 = -0.31 + 1.2 * a * np.sin(2 * math.pi * (t - 0.48) / T)
    (t1, y1), (t2, y2) = _aligned(t, z1, (12.0, 20.0)), _aligned(t, z2, (12.0, 20.0))
    both = (t1 >= max(t1[0], t2[0])) & (t1 <= min(t1[-1], t2[-1]))
    assert both.sum() > 300
    # sampled at T/80, the window's mean and the interpolated crossing are good to ~0.3 % of the amplitude;
    # a misalignment by one sample would give 2π dt/T = 8 %
    assert np.abs(y1[both] - np.interp(t1[both], t2, y2)).max() < 5e-3 * a
    td = np.arange(0, 8, 0.01)
    decay = dict(t=td, z=-0.3 + 0.05 * np.exp(-0.1 * 5 * td) * np.cos(5 * td), T_n=2 * math.pi / 5, T_d=2 * math.pi / 5,
                 zeta=0.1, z_eq=-0.3, A=0.05, phi=0.0, t0=0.0, rms=1e-4)
    r = dict(T=T, H=0.04, coupled=dict(t=t, z=z1, window=[12.0, 20.0], incident_amp=a),
             standalone=dict(piston=dict(t=t, z=z2, window=[12.0, 20.0]), decay=decay),
             linear=dict(rao=1.42, rao_damped=1.23, T_n=1.24, zeta_rad=0.075))
    _png_ok(wec_figure(r, tmp_path / "wec.png"))
