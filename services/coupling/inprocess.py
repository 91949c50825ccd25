"""A coupled run in one process: the far field and every zone's near field as plain solver objects,
stepped in turn through the pure coupling step (:mod:`.step`), with no messaging, into the same
``results.h5`` as the broker writes (``wavecouple.services.broker.results``).

Each step n does what the services and the broker do over Zenoh, in the same order: the far field
applies the previous step's Feedback, samples u, w at the Step's points, steps, samples again and
reports η, Φ̃ at x_req and η at the gauges (:func:`wavecouple.services.farfield.exchange.farfield_state`); every zone advances by its Drive
and reports its surface (:func:`wavecouple.services.nearfield.exchange.nearfield_state`); :func:`.step.step` gives the Feedback and the row.
For tests (tests/test_coupling_inprocess.py: the same arrays, bit for bit, as a run over Zenoh) and
for studies that want a run without the services.
"""
from __future__ import annotations

import importlib
import json
import os
import time
from pathlib import Path
from typing import Callable

import numpy as np

from wavecouple.schemas.messages import Drive, Step
from wavecouple.services.coupling.step import (Coupling, Layers, drive, number_of_steps, points, step,
                                              wall_limit_reached, writer_zones)
from wavecouple.services.coupling.zone import zone_plan
from wavecouple.services.farfield.exchange import farfield_state
from wavecouple.services.nearfield.exchange import nearfield_state

__all__ = ["run_inprocess"]

FARFIELD = "wavecouple.services.farfield.build:farfield_from_scene"
NEARFIELD = "wavecouple.services.nearfield.build:nearfield_from_zone"
RUN_ID = "inprocess"


def _factory(spec: str | Callable | None, default: str) -> Callable:
    """A solver factory: a callable, or 'package.module:function' as the services' ``--factory`` takes it."""
    if callable(spec):
        return spec
    mod, _, fn = (spec or default).partition(":")
    return getattr(importlib.import_module(mod), fn)


def run_inprocess(scene, out, *, farfield: str | Callable | None = None,
                  nearfield: str | Callable | None = None) -> Path:
    """Run ``scene`` (a Scene) in this process and write ``out/results.h5``; returns its path.
    ``farfield`` / ``nearfield``: solver factories (callables or 'module:function', as the services'
    ``--factory``; default the real solvers).  Raises ValueError for a zone with under 2 far-field points."""
    from wavecouple.schemas.scene import validate_scene
    from wavecouple.services import __version__
    from wavecouple.services.broker.results import open_writer

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    scene_json = scene.model_dump(mode="json")
    solved, _ = validate_scene(scene_json, "scene")  # the solvers get the scene as every service does
    ff = _factory(farfield, FARFIELD)(solved)
    zones = list(solved.zones) if scene.coupling.mode != "none" else []
    x_req = {z.name: np.asarray(ff.grid_points_in(z.x[0], z.x[1]), float) for z in zones}
    nfs = {z.name: _factory(nearfield, NEARFIELD)(solved, z.name) for z in zones}
    plans = {}
    for z in zones:
        nf = nfs[z.name]
        if len(x_req[z.name]) < 2:
            raise ValueError(f"zone {z.name}: the far field has only {len(x_req[z.name])} grid points inside "
                             f"{list(z.x)} m; refine farfield.dx")
        plans[z.name] = zone_plan(z, scene.farfield.dx, x_req[z.name],
                                  layer_z={s: np.asarray(nf.layer_z[s], float) for s in ("left", "right")},
                                  layer_x_rest={s: float(nf.layer_x_rest[s]) for s in ("left", "right")},
                                  nbodies=min(len(z.bodies), len(nf.bodies_state())),
                                  particles=int(nf.diagnostics()["particles"]))
    c = Coupling.from_scene(scene, plans)
    gauges = np.asarray(scene.run.gauges, float)
    path = getattr(ff, "path", None)
    results = open_writer(out / "results.h5", scene_json=scene_json, version=__version__, run_id=RUN_ID,
                          mode=scene.coupling.mode, gauges_x=gauges,
                          zones={z.name: dict(x=z.x_req, nbodies=z.nbodies,
                                              nlayers=(len(z.layer_z["left"]), len(z.layer_z["right"])))
                                 for z in plans.values()},
                          attrs=dict(farfield_path="" if path is None else path.path,
                                     farfield_path_reason="" if path is None else path.reason))
    status = "failed: interrupted"
    try:
        layers, feedback, dt = Layers.at_rest(c), {}, c.dt
        wall0 = t_done = time.perf_counter()
        for n in range(number_of_steps(scene)):
            t_n, t_n1 = n * dt, (n + 1) * dt
            hdr = dict(run_id=RUN_ID, step=n, t=t_n, sender="broker")
            tf = time.perf_counter()
            for ow in feedback.values():  # the far field overwrites η, Φ̃ in the zones before it steps
                ff.overwrite(ow.x_lo, ow.x_hi, ow.x, ow.eta, ow.phi)
            ffs = farfield_state(ff, Step(**hdr, dt=dt, points=points(c, layers)), x_req, gauges,
                                 snapshot_every=scene.run.snapshot_every)
            farfield_s = time.perf_counter() - tf
            bodies, layers_next = drive(c, layers, ffs)
            nss = {zn: nearfield_state(nfs[zn], Drive(**hdr, t_end=t_n1, **kw), snapshot_every=scene.run.snapshot_every)
                   for zn, kw in bodies.items()}
            tb = time.perf_counter()
            res = step(c, ffs, nss, layers_next)
            layers, feedback = layers_next, res.feedback
            t_end = time.perf_counter()
            nf_s = {zn: s.step_s for zn, s in nss.items()}
            wall_s, t_done = t_end - t_done, t_end
            results.append(step=n, t=t_n1, gauges_eta=ffs.gauges, zones=writer_zones(res.rows),
                           surface_snapshots=[s.model_dump() for s in ffs.snapshots],
                           timing=dict(wall_s=wall_s, farfield_s=farfield_s, nearfield_s=nf_s, broker_s=t_end - tb,
                                       messaging_s=0.0),
                           wall_time_s=time.perf_counter() - wall0)
            over = wall_limit_reached(scene, time.perf_counter() - wall0, n + 1)
            if over:
                raise RuntimeError(over)
        status = "complete"
    except Exception as e:  # noqa: BLE001 - recorded in results.h5, then raised
        status = f"failed: {type(e).__name__}: {e}"
        raise
    finally:
        results.finish(status, time.perf_counter() - t0,
                       extra={"refused": "{}", "services": json.dumps({"in-process": dict(pid=os.getpid())})})
    return out / "results.h5"
