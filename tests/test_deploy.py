"""deploy/: every Zenoh config parses with zenoh itself and keeps multicast scouting and gossip off
with explicit endpoints; the compose file is consistent; user/password auth works on loopback."""
from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest
import yaml
import zenoh

from wavecouple.services.transport import Link, free_port, make_config

DEPLOY = Path(__file__).resolve().parents[1] / "deploy"
CONFIGS = sorted(DEPLOY.glob("*.json5"))


def test_configs_exist():
    names = {p.name for p in CONFIGS}
    assert {"zenoh-router.json5", "zenoh-client.json5", "zenoh-router-tls.json5", "zenoh-client-tls.json5",
            "zenoh-router-auth.json5", "zenoh-client-auth.json5"} <= names


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_config_parses_and_follows_the_rules(path):
    cfg = zenoh.Config.from_file(str(path))  # zenoh's own parser and schema
    get = lambda k: json.loads(cfg.get_json(k))  # noqa: E731
    mode = get("mode")
    assert mode == ("router" if "router" in path.name else "client")
    assert get("scouting/multicast/enabled") is False
    assert get("scouting/gossip/enabled") is False
    assert get("scouting/delay") == 0
    eps = get("listen/endpoints") if mode == "router" else get("connect/endpoints")
    assert eps and all(re.match(r"^(tcp|tls)/[^/]+:\d+$", e) for e in eps)
    if "tls" in path.name:
        assert all(e.startswith("tls/") for e in eps)
        assert get("transport/link/tls/root_ca_certificate") and get("transport/link/tls/enable_mtls") is True
    if "auth" in path.name:
        assert get("transport/auth/usrpwd/user") and get("transport/auth/usrpwd/password")
    # the transport helper accepts it and still enforces the rules
    m = make_config(mode, config_file=path, connect=["tcp/127.0.0.1:1"] if mode == "client" else None)
    assert json.loads(m.get_json("scouting/multicast/enabled")) is False


def test_compose_three_hosts():
    doc = yaml.safe_load((DEPLOY / "compose.yaml").read_text())
    svcs = doc["services"]
    roles = {}
    for name, s in svcs.items():
        cmd = s["command"]
        assert cmd[:2] == ["wavecouple", "serve"]
        roles[name] = cmd[2]
        cons = s["deploy"]["placement"]["constraints"]
        assert len(cons) == 1
    assert sorted(roles.values()) == ["broker", "farfield", "nearfield"]
    hosts = {tuple(s["deploy"]["placement"]["constraints"]) for s in svcs.values()}
    assert len(hosts) == 3, "three services on three different nodes"
    b = svcs["broker"]["command"]
    listen = b[b.index("--listen") + 1]
    port = listen.rsplit(":", 1)[1]
    scene = b[b.index("--scene") + 1]
    assert (DEPLOY.parent / "scenes" / Path(scene).name).exists()
    for name, s in svcs.items():
        if roles[name] == "broker":
            continue
        c = s["command"]
        assert c[c.index("--connect") + 1] == f"tcp/broker:{port}"
        if roles[name] == "nearfield":
            zone = c[c.index("--zone") + 1]
            import tomllib
            zones = [z["name"] for z in tomllib.loads((DEPLOY.parent / "scenes" / Path(scene).name).read_text())
                     .get("zones", [])]
            assert zone in zones
    assert "HOSTS.md" in {p.name for p in DEPLOY.iterdir()}


def _auth_router(tmp_path, port):
    users = tmp_path / "users.txt"
    users.write_text("farfield:s3cret\n")
    text = (DEPLOY / "zenoh-router-auth.json5").read_text()
    # the shipped config listens on every interface of a host; the test listens on loopback only
    text = re.sub(r"tcp/[0-9.]+:7447", f"tcp/127.0.0.1:{port}", text)
    assert f"tcp/127.0.0.1:{port}" in text
    text = text.replace("/etc/wavecouple/auth/users.txt", str(users))
    p = tmp_path / "router.json5"
    p.write_text(text)
    return zenoh.open(make_config("router", config_file=p))


def _auth_client(tmp_path, port, password):
    text = (DEPLOY / "zenoh-client-auth.json5").read_text()
    text = text.replace("tcp/broker.example:7447", f"tcp/127.0.0.1:{port}").replace("CHANGE-ME", password)
    p = tmp_path / f"client-{password}.json5"
    p.write_text(text)
    return zenoh.open(make_config("client", config_file=p))


def test_usrpwd_auth_on_loopback(tmp_path):
    port = free_port()
    router = Link(_auth_router(tmp_path, port))
    try:
        router.subscribe("wavecouple/@v1/auth/**")
        good = _auth_client(tmp_path, port, "s3cret")
        time.sleep(0.2)
        good.put("wavecouple/@v1/auth/x", b"hi")
        assert router.inbox.get(timeout=5).payload == b"hi"
        good.close()
        with pytest.raises(Exception):
            bad = _auth_client(tmp_path, port, "wrong")  # refused: open fails (no router to connect to)
            bad.close()
    finally:
        router.close()
