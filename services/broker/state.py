"""The broker's own state: small, plain and serialisable (JSON), so that a run can be resumed
from the services' checkpoints plus this file without any redesign.  In a checkpoint folder the file
(``broker.json``) also carries the checkpoint's manifest (wavecouple.services.checkpoints)."""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from wavecouple.schemas.messages import SIDES
from wavecouple.services.coupling.step import Layers


@dataclass
class BrokerState:
    run_id: str
    scene_hash: str
    step: int = 0                      # next coupling step to take
    t: float = 0.0                     # = step · dt, s
    # zone -> side -> per-layer displacement from rest (m) at time t
    displacement: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    # zone -> side -> u at the layers at the previous step (m/s), for the 2nd-order layer update
    u_prev: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    refused: dict[str, int] = field(default_factory=dict)
    checkpoints: list[str] = field(default_factory=list)

    def disp(self, zone: str, side: str) -> np.ndarray:
        return np.asarray(self.displacement[zone][side], float)

    def uprev(self, zone: str, side: str) -> np.ndarray | None:
        v = self.u_prev.get(zone, {}).get(side)
        return None if v is None else np.asarray(v, float)

    def layers(self) -> Layers:
        """The layers at time t, as the coupling step takes them."""
        return Layers(disp={z: {s: self.disp(z, s) for s in SIDES} for z in self.displacement},
                      u_prev={z: {s: np.asarray(v, float) for s, v in sides.items() if v is not None}
                              for z, sides in self.u_prev.items()})

    def set_layers(self, zone: str, disp: dict[str, np.ndarray], u: dict[str, np.ndarray]) -> None:
        self.displacement[zone] = {s: np.asarray(disp[s], float).tolist() for s in SIDES}
        self.u_prev[zone] = {s: np.asarray(u[s], float).tolist() for s in SIDES}

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "BrokerState":
        data = json.loads(text)
        data.pop("manifest", None)  # a checkpoint's manifest, checked by checkpoints.verify, is not state
        return cls(**data)

    def save(self, path: Path, manifest: dict | None = None) -> Path:
        """Write the state (with a checkpoint's ``manifest`` beside its fields) atomically."""
        from wavecouple.services.checkpoints import write_text

        data = asdict(self) if manifest is None else {**asdict(self), "manifest": manifest}
        return write_text(path, json.dumps(data, sort_keys=True))

    @classmethod
    def load(cls, path: Path) -> "BrokerState":
        return cls.from_json(Path(path).read_text())
