"""What a scene will cost on this machine, before anything starts: particles per zone, far-field unknowns,
memory per service, SPH sub-steps per simulated second and a wall-time range; a run that cannot fit
this machine's memory is refused (``wavecouple check`` prints the estimate, ``wavecouple run`` refuses
before it starts a service; ``--force`` overrides).

The figures are measured, not derived (their measurement in each constant's comment); the estimate is
meant to tell 10 minutes from 10 hours and 1 GB from 1 TB, not to time a run.
"""
from __future__ import annotations

import inspect
import math
import os
from dataclasses import dataclass, field

__all__ = ["Estimate", "estimate", "available_memory_mb", "refusal", "HOUR_S"]

# near field: 950 B a particle between 41,000 and 152,000 particles (wave III zone, dp 0.01 and 0.005 m, RSS
# after the first advance); the process itself (Python, numpy, numba and its compiled kernels) ~200 MB
NF_BYTES_PER_PARTICLE = 1000.0
NF_BASE_MB = 200.0
# particles ≈ fluid area / dp² + 10 (zone length + 2 depth) / dp: bed rows, layer stacks, walls (within 7 %
# of the built count of the wave III zone at dp 0.05–0.005 m: 2,852, 11,816, 41,006, 151,886 particles)
EDGE_ROWS = 10.0
# a sub-step: cfl h / c0 with the viscous limit, measured 0.7–0.9 of it on wave III (dp 0.02–0.005 m)
DT_FRACTION = 0.75
# SPH speed: ~1.5 M particle-steps/s a core (BENCHMARKS.md, near field on 2 cores); the range ×0.5–×1.5
NF_RATE_PER_CORE = 1.5e6
# far field: ~47 kB a grid point at 10 σ-levels (5,001 → 10,001 points, dx 0.01 → 0.005 m over 50 m, RSS
# after two steps): 4.7 kB an unknown; the process ~150 MB; 2–4 µs an unknown a step (nonlinear path)
FF_BYTES_PER_UNKNOWN = 4700.0
FF_BASE_MB = 150.0
FF_S_PER_UNKNOWN_STEP = 3e-6
BROKER_MB = 150.0
# start-up (processes, Zenoh, cached kernels) ~10 s, and ~5 ms a coupling step of messaging and interface maths
START_S, STEP_S = 10.0, 5e-3
HOUR_S = 3600.0


@dataclass
class Estimate:
    """Per zone (name → particles, memory_mb, substeps_per_s, wall_s), the far field (points, unknowns,
    memory_mb, steps, wall_s) and the totals: memory_mb (every service on one host, the embedded default)
    and wall_s (low, high) on this machine's cores."""
    zones: dict[str, dict] = field(default_factory=dict)
    farfield: dict = field(default_factory=dict)
    memory_mb: float = 0.0
    wall_s: tuple[float, float] = (0.0, 0.0)

    def lines(self) -> list[str]:
        out = [f"far field: {self.farfield['points']:,} points x {self.farfield['levels']} levels, "
               f"{_mb(self.farfield['memory_mb'])}, {self.farfield['steps']:,} steps"]
        for name, z in self.zones.items():
            out.append(f"zone {name}: ~{z['particles']:,.0f} particles, {_mb(z['memory_mb'])}, "
                       f"~{z['substeps_per_s']:,.0f} SPH sub-steps per simulated s")
        lo, hi = self.wall_s
        out.append(f"memory, every service on this host: {_mb(self.memory_mb)}; wall time on {_cores()} cores: "
                   f"{_duration(lo)}–{_duration(hi)}")
        return out


def _mb(v: float) -> str:
    return f"{v / 1e6:,.1f} TB" if v >= 1e6 else f"{v / 1e3:,.1f} GB" if v >= 1e3 else f"{v:,.0f} MB"


def _duration(s: float) -> str:
    return f"{s / 3.156e7:,.0f} years" if s >= 3.156e7 else f"{s / 86400:,.1f} d" if s >= 86400 else f"{s / 3600:,.1f} h" if s >= 3600 else f"{s / 60:,.0f} min" \
        if s >= 60 else f"{s:.0f} s"


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _nearfield_defaults() -> dict:
    from wavecouple.services.nearfield.solver import NearField

    return {k: p.default for k, p in inspect.signature(NearField.__init__).parameters.items()
            if p.default is not inspect.Parameter.empty}


def estimate(scene) -> Estimate:
    """The cost of ``scene`` (a validated Scene) on this machine."""
    from wavecouple.services.nearfield.build import nearfield_kwargs_from_zone

    g = 9.81
    est = Estimate()
    L, ff = float(scene.flume.length), scene.farfield
    points = int(L / ff.dx) + 1
    steps = int(math.ceil(float(scene.run.duration) / ff.dt - 1e-9))
    unknowns = points * int(ff.levels)
    est.farfield = dict(points=points, levels=int(ff.levels), unknowns=unknowns, steps=steps,
                        memory_mb=FF_BASE_MB + unknowns * FF_BYTES_PER_UNKNOWN / 1e6,
                        wall_s=unknowns * steps * FF_S_PER_UNKNOWN_STEP)
    defaults = _nearfield_defaults() if scene.coupling.mode != "none" and scene.zones else {}
    sph_work = 0.0
    for z in (scene.zones if scene.coupling.mode != "none" else []):
        kw = {**defaults, **nearfield_kwargs_from_zone(scene, z.name)}
        x0, x1, dp = float(z.x[0]), float(z.x[1]), float(z.dp)
        d_lo, d_hi = scene.flume.depth_range(x0, x1)
        depth = 0.5 * (d_lo + d_hi)
        n = (x1 - x0) * depth / dp ** 2 + EDGE_ROWS * ((x1 - x0) + 2 * d_hi) / dp
        c0 = float(kw["coefsound"]) * math.sqrt(g * d_hi)
        h = float(kw["h_factor"]) * dp
        substeps = c0 / (DT_FRACTION * float(kw["cfl"]) * h)
        work = n * substeps * float(scene.run.duration)
        sph_work += work
        est.zones[z.name] = dict(particles=n, memory_mb=NF_BASE_MB + n * NF_BYTES_PER_PARTICLE / 1e6,
                                 substeps_per_s=substeps, particle_steps=work)
    est.memory_mb = BROKER_MB + est.farfield["memory_mb"] + sum(z["memory_mb"] for z in est.zones.values())
    rate = NF_RATE_PER_CORE * _cores()
    base = START_S + steps * STEP_S + sph_work / rate + est.farfield["wall_s"]
    est.wall_s = (base / 1.5, base * 2.0)
    return est


def available_memory_mb() -> float | None:
    """This machine's available memory (MemAvailable), MB; None where it cannot be read."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) / 1e3
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (ValueError, OSError, AttributeError):
        return None


def refusal(est: Estimate, available_mb: float | None) -> str | None:
    """Why the run cannot fit this machine (None: it can): the estimate against the available memory."""
    if available_mb is None or est.memory_mb <= available_mb:
        return None
    big = max([("far field", est.farfield["memory_mb"])] + [(f"zone {k}", z["memory_mb"]) for k, z in est.zones.items()],
              key=lambda kv: kv[1])
    return (f"the run needs ~{_mb(est.memory_mb)} but this machine has {_mb(available_mb)} available "
            f"(the largest part: {big[0]}, {_mb(big[1])}): coarsen zones.<i>.dp or farfield.dx, shorten the "
            "flume, or run the services on separate hosts (--force runs it anyway)")
