"""Who may say what on a run's router: per-run credentials and the router's access control.

The embedded default (:func:`wavecouple.services.broker.run.run_scene`) makes a password for every service
it starts, writes the router's user dictionary and each service's client configuration into a private
folder (mode 0700, files 0600: never on a command line, which ``ps`` shows), and opens its router with
an access-control list under which a client without credentials cannot connect and each role may
publish only its own messages and subscribe only to what is addressed to it:

========================  =======================================================  ===========================
user                      may publish (put)                                        may subscribe to
========================  =======================================================  ===========================
``farfield``              ``<run>/farfield/_/{register,ready,state,checkpoint_done,  the broker's kinds on its
                          error}``; its liveliness token                           channel (not its own
                                                                                   outgoing ones); the broker's
                                                                                   broadcasts and token
``nearfield-<zone>``      the same on ``<run>/nearfield/<zone>/...``               likewise
========================  =======================================================  ===========================

Everything else a client sends (a forged Step, Shutdown or another service's state) is dropped by the
router before the broker sees it.  A second session holding the same credentials cannot hear what the
service sends, and so not the secret ``instance_key`` of its Register, which every later message of
the service carries and without which the broker refuses them (``impostor``).
``deploy/zenoh-router-acl.json5`` is the same list for separate hosts (:func:`router_acl` with the run ``*``).
"""
from __future__ import annotations

import json
import os
import secrets
import shutil
import tempfile
from pathlib import Path

from wavecouple.schemas import keys

__all__ = ["RunAccess", "router_acl", "username"]



def username(sender: str) -> str:
    """The Zenoh user of a service: ``farfield`` or ``nearfield-<zone>``."""
    return sender.replace("/", "-")


def router_acl(run: str, senders: list[str], *, by: str = "usernames") -> dict:
    """The router's ``access_control`` for run ``run`` (``*``: any run) and these services
    (``farfield``, ``nearfield/<zone>``): deny by default, each role its own keys.  ``by``: how a service
    is known, ``usernames`` (user/password) or ``cert_common_names`` (mutual TLS: its certificate's CN,
    the same names)."""
    base = f"{keys.PREFIX}/{run}"
    rules, subjects, policies = [
        {"id": "to-clients", "permission": "allow", "flows": ["egress"], "messages": ["put", "declare_subscriber"],
         "key_exprs": [f"{base}/**"]},
        {"id": "announce", "permission": "allow", "flows": ["ingress"], "messages": ["declare_subscriber"],
         "key_exprs": [f"{keys.PREFIX}/*/broker/{keys.NOZONE}/announce", f"{base}/broker/{keys.NOZONE}/*"]},
        {"id": "broker-alive", "permission": "allow", "flows": ["ingress", "egress"],
         "messages": ["declare_liveliness_subscriber", "liveliness_query", "liveliness_token"],
         "key_exprs": [f"{base}/alive/broker/{keys.NOZONE}"]},
    ], [], []
    for sender in senders:
        role, _, zone = sender.partition("/")
        chan = f"{base}/{role}/{zone or keys.NOZONE}"
        u = username(sender)
        rules += [
            {"id": f"{u}-says", "permission": "allow", "flows": ["ingress"], "messages": ["put"],
             "key_exprs": [f"{chan}/{kind}" for kind in keys.SERVICE_KINDS]},
            {"id": f"{u}-hears", "permission": "allow", "flows": ["ingress"], "messages": ["declare_subscriber"],
             "key_exprs": [f"{chan}/{kind}" for kind in keys.BROKER_KINDS]},  # not its own outgoing keys
            {"id": f"{u}-alive", "permission": "allow", "flows": ["ingress", "egress"], "messages": ["liveliness_token"],
             "key_exprs": [f"{base}/alive/{role}/{zone or keys.NOZONE}"]},
        ]
        subjects.append({"id": u, by: [u]})
        policies.append({"rules": ["to-clients", "announce", "broker-alive", f"{u}-says", f"{u}-hears", f"{u}-alive"],
                         "subjects": [u]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def _private(path: Path, text: str) -> Path:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    return path


class RunAccess:
    """A run's credentials and access control in a private folder; :meth:`close` removes it."""

    def __init__(self, run_id: str, senders: list[str]):
        self.run_id = run_id
        self.folder = Path(tempfile.mkdtemp(prefix=f"wavecouple-{run_id}-"))  # mode 0700
        self.passwords = {s: secrets.token_urlsafe(24) for s in senders}
        self.users = _private(self.folder / "users.txt",
                              "".join(f"{username(s)}:{p}\n" for s, p in self.passwords.items()))
        self.acl = router_acl(run_id, senders)

    def router_config(self) -> dict:
        """The keys to add to the router's Zenoh config (as ``path: value`` pairs)."""
        return {"transport/auth/usrpwd/dictionary_file": str(self.users), "access_control": self.acl}

    def client_config(self, sender: str) -> Path:
        """The JSON5 config file of one service (its user and password); endpoints come from --connect."""
        cfg = {"mode": "client", "transport": {"auth": {"usrpwd": {"user": username(sender),
                                                                     "password": self.passwords[sender]}}}}
        return _private(self.folder / f"{username(sender)}.json5", json.dumps(cfg, indent=1))

    def close(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)
