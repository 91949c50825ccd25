"""Zenoh key expressions of the protocol (docs/architecture.md#the-message-flow).

``wavecouple/@v1/<run>/<role>/<zone>/<kind>``: every service owns one *channel*
``wavecouple/@v1/<run>/<role>/<zone>``; the far field, which has no zone, uses ``_``.
Messages a service sends (register, ready, state, checkpoint_done, error) and messages the broker
addresses to that service (configure, step, drive, feedback, checkpoint, error) both live in its
channel; the kind names the message.  Broadcasts from the broker (announce, shutdown, checkpoint)
live in the broker's own channel ``wavecouple/@v1/<run>/broker/_``.

Liveliness tokens: ``wavecouple/@v1/<run>/alive/<role>/<zone>``.

Zone names match ``[A-Za-z][A-Za-z0-9_-]*`` (see ``wavecouple.schemas.scene``), so ``_`` never collides with one.
"""
from __future__ import annotations

import re

PREFIX = "wavecouple/@v1"
NOZONE = "_"
ROLES = ("broker", "farfield", "nearfield")
_CHUNK = re.compile(r"^[A-Za-z0-9_-]+$")

# kinds sent by services and by the broker (the broker's subscription filters on these)
SERVICE_KINDS = ("register", "ready", "state", "checkpoint_done", "error")
BROKER_KINDS = ("configure", "step", "drive", "feedback", "checkpoint", "shutdown", "error", "announce")

# message class kind -> key kind
KEY_KIND = {
    "announce": "announce", "register": "register", "configure": "configure",
    "farfield_ready": "ready", "nearfield_ready": "ready",
    "step": "step", "farfield_state": "state", "drive": "drive", "nearfield_state": "state",
    "feedback": "feedback", "checkpoint": "checkpoint", "checkpoint_done": "checkpoint_done",
    "shutdown": "shutdown", "error": "error",
}


def _chunk(name: str, what: str) -> str:
    if not isinstance(name, str) or not _CHUNK.match(name):
        raise ValueError(f"{what} {name!r} is not a valid key chunk ([A-Za-z0-9_-]+)")
    return name


def zone_chunk(role: str, zone: str | None) -> str:
    if role not in ROLES:
        raise ValueError(f"role {role!r} is not one of {ROLES}")
    if role == "nearfield":
        if not zone:
            raise ValueError("a nearfield key needs a zone name")
        return _chunk(zone, "zone")
    return NOZONE


def channel(run: str, role: str, zone: str | None = None) -> str:
    """``wavecouple/@v1/<run>/<role>/<zone>``."""
    return f"{PREFIX}/{_chunk(run, 'run id')}/{role}/{zone_chunk(role, zone)}"


def key(run: str, role: str, zone: str | None, kind: str) -> str:
    """``wavecouple/@v1/<run>/<role>/<zone>/<kind>``."""
    return f"{channel(run, role, zone)}/{_chunk(kind, 'kind')}"


def broadcast(run: str, kind: str) -> str:
    """The broker's broadcast key for ``kind`` (announce, shutdown, checkpoint)."""
    return key(run, "broker", None, kind)


def announce_any() -> str:
    """Key expression matching the announce of any run (for a service started without a run id)."""
    return f"{PREFIX}/*/broker/{NOZONE}/announce"


def run_all(run: str) -> str:
    return f"{PREFIX}/{_chunk(run, 'run id')}/**"


def alive(run: str, role: str, zone: str | None = None) -> str:
    """Liveliness token ``wavecouple/@v1/<run>/alive/<role>/<zone>``."""
    return f"{PREFIX}/{_chunk(run, 'run id')}/alive/{role}/{zone_chunk(role, zone)}"


def alive_all(run: str) -> str:
    return f"{PREFIX}/{_chunk(run, 'run id')}/alive/**"


def parse(k: str) -> dict:
    """Split a data key into run, role, zone (None for ``_``), kind; or alive keys into run, role, zone, kind='alive'."""
    parts = str(k).split("/")
    if len(parts) != 6 or "/".join(parts[:2]) != PREFIX:
        raise ValueError(f"not a wavecouple key: {k!r}")
    _, _, run, a, b, c = parts
    if a == "alive":
        return {"run": run, "role": b, "zone": None if c == NOZONE else c, "kind": "alive"}
    return {"run": run, "role": a, "zone": None if b == NOZONE else b, "kind": c}


def sender_of(role: str, zone: str | None) -> str:
    return f"nearfield/{zone}" if role == "nearfield" else role
