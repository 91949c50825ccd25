"""Tests of the run report (services/broker/report.py) on synthetic results.h5 files.

The synthetic signals are two-harmonic (Stokes-2-like) waves whose crest and trough
are known in closed form (A1 + A2 and −A1 + A2 for A2 < A1/4); the theory is this
test's own finite-depth Stokes-2 (Dean & Dalrymple), patched in for
wavecouple.services.waves.make_wave so that the expected acc % is computed independently of
both the report and wavecouple.services.waves.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

import wavecouple.services.broker.report as report
from wavecouple.services.broker.report import write_report
from wavecouple.services.broker.snapshots import write_snapshots

G = 9.81
H, T, D, DP = 0.08, 2.0, 1.0, 0.01
W = 2 * np.pi / T


def _k(T_, d):
    w = 2 * np.pi / T_
    k = w * w / G
    for _ in range(200):
        k -= (G * k * np.tanh(k * d) - w * w) / (G * np.tanh(k * d) + G * k * d / np.cosh(k * d) ** 2)
    return k


K = _k(T, D)


class _Stokes2:
    """Finite-depth Stokes 2nd order, a = H/2: η = a cos θ + (k a²/4) cosh kd (2 + cosh 2kd)/sinh³kd cos 2θ."""

    def __init__(self, height, period, depth):
        self.k = _k(period, depth)
        self.omega = 2 * np.pi / period
        self.a = height / 2
        kd = self.k * depth
        self.e2 = self.k * self.a ** 2 / 4 * np.cosh(kd) * (2 + np.cosh(2 * kd)) / np.sinh(kd) ** 3
        self.crest = self.a + self.e2
        self.trough = -self.a + self.e2

    def eta(self, x, t):
        th = self.k * np.asarray(x) - self.omega * np.asarray(t)
        return self.a * np.cos(th) + self.e2 * np.cos(2 * th)


THEORY = _Stokes2(H, T, D)


@pytest.fixture
def own_theory(monkeypatch):
    calls = []

    def fake(**kw):
        calls.append(kw)
        assert kw["theory"] == "stokes2"
        return _Stokes2(kw["height"], kw["period"], kw["depth"])

    monkeypatch.setattr(report, "_make_wave", fake)
    return calls


SCENE = {
    "name": "synthetic-wave2",
    "flume": {"length": 50.0, "depth": D},
    "wave": {"theory": "stokes2", "height": H, "period": T, "ramp": 4.0},
    "farfield": {"dx": 0.1, "dt": 0.05, "generation": [0.0, 20.0], "absorption": [30.0, 50.0]},
    "zones": [{"name": "z1", "x": [20.0, 25.0], "dp": DP, "relaxation": 0.5}],
    "coupling": {"mode": "two-way"},
    "run": {"duration": 40.0, "gauges": [10.0, 22.5, 30.0]},
}

# model amplitudes (m): gauges and the zone surfaces differ from theory by known factors
GAUGE_A = {10.0: (0.0400, 0.00190), 22.5: (0.0392, 0.00180), 30.0: (0.0388, 0.00175)}
REF_A = {10.0: (0.0400, 0.00190), 22.5: (0.0396, 0.00185), 30.0: (0.0394, 0.00182)}
SPH_A = (0.0380, 0.00200)
ETA_A = (0.0385, 0.00195)


def _two_harmonic(x, t, a1, a2):
    th = K * np.asarray(x) - W * np.asarray(t)
    return a1 * np.cos(th) + a2 * np.cos(2 * th)


def _write(path: Path, *, status="complete", nt=None, gauges=GAUGE_A, zones=True, bodies=False,
           snapshot=False, broken_rows=0, scene=SCENE):
    t = 0.05 * np.arange(1, 801)          # coupling steps to 40 s
    if nt is not None:
        t = t[:nt]
    xs = np.array(sorted(gauges))
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        f.attrs["status"] = status
        f.attrs["scene"] = json.dumps(scene)
        f.attrs["version"] = "0.1.0"
        f.attrs["wall_time_s"] = 12.5
        g = f.create_group("gauges")
        g["time"] = t
        g["x"] = xs
        g["eta"] = np.stack([_two_harmonic(x, t, *gauges[x]) for x in xs], axis=1)
        if zones:
            z = f.create_group("zones/z1")
            xq = np.round(np.arange(20.0, 25.0 + 1e-9, 0.1), 10)
            z["time"] = t[: t.size - broken_rows] if broken_rows else t
            e_sph = _two_harmonic(xq[None, :], t[:, None], *SPH_A)
            e_ret = _two_harmonic(xq[None, :], t[:, None], *ETA_A)
            if broken_rows:  # a run killed mid-step: eta rows pre-allocated but the last ones never written
                e_sph[-broken_rows:] = np.nan
            z["x"] = xq
            z["eta_sph"] = e_sph
            z["eta"] = e_ret
            z.attrs["particles"] = 12345
            z.attrs["substeps"] = 9876
            z.attrs["compute_s"] = 3.25
            if bodies:
                p = np.zeros((t.size, 3))
                p[:, 0] = 22.5
                p[:, 1] = -0.1 + 0.02 * np.cos(W * t)
                z["bodies/0/position"] = p
            if snapshot:  # the particles at the last step, as the results writer stores them
                rng = np.random.default_rng(0)
                n = 2000
                write_snapshots(z, [dict(t=float(t[-1]), x=rng.uniform(20, 25, n), z=rng.uniform(-1, 0, n),
                                         u=rng.normal(0, 0.1, n), w=rng.normal(0, 0.1, n), p=rng.uniform(0, 1e4, n),
                                         rho=np.full(n, 1000.0), kind=rng.integers(0, 4, n), pid=np.arange(n))])
    return path


def _row_numbers(md: str, label: str) -> list[float]:
    line = next(ln for ln in md.splitlines() if ln.startswith("| " + label))
    cells = [c.strip() for c in line.strip("|").split("|")]
    # series | x | window | waves | crest | theory | acc% | acc_h | trough | theory | acc% | acc_h
    return [float(cells[i]) for i in (4, 5, 6, 7, 8, 9, 10, 11)]


def _check_png(path: Path):
    assert path.exists() and path.stat().st_size > 5000   # a real plot, not an empty canvas
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_complete_run(tmp_path, own_theory):
    _write(tmp_path / "results.h5", bodies=True, snapshot=True)
    _write(tmp_path / "reference" / "results.h5", gauges=REF_A, zones=False,
           scene=dict(SCENE, coupling={"mode": "none"}))
    md_path = write_report(tmp_path)
    assert md_path == tmp_path / "report.md"
    md = md_path.read_text()
    assert "`complete`" in md and "12.5 s" in md and "synthetic-wave2" in md and "failed" not in md.lower()
    h = 1.2 * np.sqrt(2) * DP
    for label, (a1, a2) in (("z1: SPH surface η_SPH, zone centre", SPH_A),
                            ("z1: returned η (relaxed, filtered), zone centre", ETA_A),
                            ("z1: far-field gauge nearest the zone centre", GAUGE_A[22.5]),
                            ("z1: far field alone, same gauge", REF_A[22.5])):
        c, ct, cacc, cacch, tr, tt, tacc, tacch = _row_numbers(md, label)
        crest, trough = a1 + a2, -a1 + a2                 # closed form of the two-harmonic signal
        # printed to 5 decimals (m); crest_trough's own error at T/40 sampling is < 1e-6 m
        assert c == pytest.approx(crest, abs=1.5e-5) and tr == pytest.approx(trough, abs=1.5e-5)
        assert ct == pytest.approx(THEORY.crest, abs=1e-5) and tt == pytest.approx(THEORY.trough, abs=1e-5)
        # acc % printed to 0.1 %: allow the rounding (0.05) plus the measurement (< 0.01 %)
        assert cacc == pytest.approx(100 * crest / THEORY.crest, abs=0.06)
        assert tacc == pytest.approx(100 * trough / THEORY.trough, abs=0.06)
        # acc_h printed to 0.001: rounding 0.0005 plus measurement 1e-6 m / h ≈ 6e-5
        assert cacch == pytest.approx(abs(crest - THEORY.crest) / h, abs=6e-4)
        assert tacch == pytest.approx(abs(trough - THEORY.trough) / h, abs=6e-4)
    # the theory was built for the scene's wave at the zone's depth
    assert own_theory and own_theory[0] == {"theory": "stokes2", "height": H, "period": T, "depth": D}
    # machine-readable rows agree with the closed form to the measurement error
    js = json.loads((tmp_path / "report.json").read_text())
    sph = next(r for r in js["rows"] if r["series"].startswith("z1: SPH"))
    assert sph["crest_acc"] == pytest.approx(100 * sum(SPH_A) / THEORY.crest, abs=0.01)
    assert sph["window"] == pytest.approx([30.0, 40.0])   # last 5 periods of a 40 s record
    assert sph["n_waves"] == 4                             # complete waves between up-crossings in 30–40 s
    # gauge 30 m against the far-field-alone run: crest ratio from the closed forms, to the 0.1 % print
    g30 = next(ln for ln in md.splitlines() if ln.startswith("| 30 |"))
    cells = [c.strip() for c in g30.strip("|").split("|")]
    assert float(cells[6]) == pytest.approx(100 * sum(GAUGE_A[30.0]) / sum(REF_A[30.0]), abs=0.06)
    for name in ("gauges.png", "zone_z1_centre.png", "zone_z1_surface.png", "zone_z1_bodies.png"):
        _check_png(tmp_path / name)
        assert name in md
    assert "heave amplitude over the steady window 0.02000 m" in md   # 0.02 cos ωt, sampled at T/40 crests


def test_report_failed_partial_run(tmp_path, own_theory):
    # killed after 9 s (180 steps) with 3 eta rows never written; no reference
    _write(tmp_path / "results.h5", status="failed: nearfield z1 did not answer step 180 within 120 s",
           nt=180, broken_rows=3)
    md = write_report(tmp_path).read_text()
    assert "failed" in md and "did not answer step 180" in md
    # 9 s < ramp 4 + travel 1.25 + start-up 4 s + one period: no steady window for the zone, said so
    assert "need at least one period" in md
    assert "steps written: 177" in md                      # the 3 unwritten steps are dropped
    _check_png(tmp_path / "gauges.png")
    assert not (tmp_path / "zone_z1_surface.png").exists() and "no particle snapshot" in md
    js = json.loads((tmp_path / "report.json").read_text())
    assert js["failed"] is True


def test_report_running_status_and_missing_file(tmp_path, own_theory):
    _write(tmp_path / "a" / "results.h5", status="running", nt=500, zones=False)
    md = write_report(tmp_path / "a").read_text()
    assert "did not finish" in md and "failed" in md
    md = write_report(tmp_path / "b").read_text()          # no results.h5 at all
    assert "failed" in md and "not found" in md


def test_report_without_theory(tmp_path, monkeypatch):
    def broken(**kw):
        raise ImportError("wavecouple.services.waves.stokes not there yet")

    monkeypatch.setattr(report, "_make_wave", broken)
    _write(tmp_path / "results.h5")
    md = write_report(tmp_path).read_text()
    assert "unavailable" in md
    c = _row_numbers(md.replace("| –", "| nan"), "z1: SPH surface η_SPH, zone centre")
    assert c[0] == pytest.approx(sum(SPH_A), abs=1.5e-5) and np.isnan(c[2])


def test_report_with_services_waves(tmp_path):
    """With the real wavecouple.services.waves: the theory columns are its crest and trough."""
    from wavecouple.services.waves import make_wave
    wv = make_wave(theory="stokes2", height=H, period=T, depth=D)
    _write(tmp_path / "results.h5")
    md = write_report(tmp_path).read_text()
    vals = _row_numbers(md, "z1: SPH surface η_SPH, zone centre")
    assert vals[1] == pytest.approx(wv.crest, abs=1e-5) and vals[5] == pytest.approx(wv.trough, abs=1e-5)
    # any Stokes-2 of H = 0.08 m, d = 1 m: crest 0.0419 m, trough −0.0381 m to within 2 % (definitions of a)
    assert wv.crest == pytest.approx(THEORY.crest, rel=0.02) and wv.trough == pytest.approx(THEORY.trough, rel=0.02)
