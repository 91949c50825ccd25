"""deploy/: every Zenoh config parses with zenoh itself and keeps multicast scouting and gossip off
with explicit endpoints; the compose file is consistent; user/password auth works on loopback."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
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


def _scene_of(cmd: list[str]) -> Path:
    """The shipped scene a broker command names (a path under /scenes, or a name with a ${SCENE:-default})."""
    arg = cmd[cmd.index("--scene") + 1]
    name = re.sub(r"\$\{SCENE:-([^}]+)\}", r"\1", arg)
    return DEPLOY.parent / "scenes" / (Path(name).name if name.endswith(".toml") else name + ".toml")


def _zones(scene: Path) -> list[str]:
    import tomllib
    return [z["name"] for z in tomllib.loads(scene.read_text()).get("zones", [])]


def _check_roles(svcs: dict) -> dict:
    """Every service runs `serve <role>` (the image's entrypoint is wavecouple); the far field and each zone
    connect to the broker's listen port by its service name; each zone is one of the scene's."""
    roles = {name: s["command"][1] for name, s in svcs.items()}
    assert all(s["command"][0] == "serve" for s in svcs.values())
    assert sorted(roles.values()) == ["broker", "farfield", "nearfield"]
    b = svcs[next(n for n, r in roles.items() if r == "broker")]["command"]
    port = b[b.index("--listen") + 1].rsplit(":", 1)[1]
    scene = _scene_of(b)
    assert scene.exists(), scene
    for name, s in svcs.items():
        c = s["command"]
        if roles[name] != "broker":
            assert c[c.index("--connect") + 1] == f"tcp/broker:{port}"
        if roles[name] == "nearfield":
            assert c[c.index("--zone") + 1] in _zones(scene)
    return roles


def test_stack_three_hosts():
    """deploy/stack.yaml: the Swarm stack, one service a node, every service with credentials."""
    doc = yaml.safe_load((DEPLOY / "stack.yaml").read_text())
    svcs = doc["services"]
    _check_roles(svcs)
    hosts = {tuple(s["deploy"]["placement"]["constraints"]) for s in svcs.values()}
    assert len(hosts) == 3, "three services on three different nodes"
    for s in svcs.values():
        assert "--zenoh-config" in s["command"] and s.get("secrets")
    assert "HOSTS.md" in {p.name for p in DEPLOY.iterdir()}


# keys of the Compose Specification that only Swarm honours, or that tie a service to a node
SWARM_ONLY = {"deploy", "configs"}


def test_local_compose_builds_and_runs_on_one_machine():
    """deploy/compose.yaml: `docker compose up` on one machine: the image built from the Containerfile,
    no Swarm-only keys, an internal bridge network (no route out, no published port), a named volume for
    the runs, and a near field for every zone of its default scene."""
    doc = yaml.safe_load((DEPLOY / "compose.yaml").read_text())
    svcs = {k: v for k, v in doc["services"].items()}
    roles = _check_roles(svcs)
    assert not any(SWARM_ONLY & set(s) for s in svcs.values())
    assert all(net.get("driver") == "bridge" and net.get("internal") is True for net in doc["networks"].values())
    assert not any(s.get("ports") for s in svcs.values())
    build = [s["build"] for s in svcs.values() if "build" in s]
    assert build and build[0]["context"] == ".." and (DEPLOY.parent / build[0]["dockerfile"]).exists()
    broker = next(s for n, s in svcs.items() if roles[n] == "broker")
    assert any(v.startswith("runs:") for v in broker["volumes"]) and "runs" in doc["volumes"]
    zones = {svcs[n]["command"][svcs[n]["command"].index("--zone") + 1] for n, r in roles.items() if r == "nearfield"}
    assert zones == set(_zones(_scene_of(broker["command"])))


def _compose_config(path: Path) -> subprocess.CompletedProcess:
    """`docker-compose config` (Debian's docker-compose: the Compose file schema, client side only; no
    engine is contacted) on one file."""
    exe = shutil.which("docker-compose")
    if exe is None:
        if os.environ.get("WAVECOUPLE_REQUIRE_COMPOSE") == "1":
            pytest.fail("docker-compose is not installed (apt-get install docker-compose), and this run requires it")
        pytest.skip("docker-compose is not installed (apt-get install docker-compose): the compose files are not validated")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("DOCKER_", "COMPOSE_", "SCENE"))}
    return subprocess.run([exe, "-f", str(path), "config"], capture_output=True, text=True, timeout=120, env=env,
                          cwd=path.parent)


def test_compose_validator_refuses_a_bad_file(tmp_path):
    """The validator below can fail: an unknown service key and a network that is not a mapping."""
    bad = tmp_path / "compose.yaml"
    bad.write_text("services:\n  broker:\n    image: wavecouple:local\n    comand: [serve]\n")
    r = _compose_config(bad)
    assert r.returncode != 0 and "comand" in (r.stdout + r.stderr)


@pytest.mark.parametrize("name", ["compose.yaml", "stack.yaml"])
def test_compose_files_are_valid(name):
    """Both compose files pass the Compose file schema, and what compose reads from them is what the
    static checks above assume: the local file's default scene, its internal network and no Swarm keys;
    the stack's placement by node label."""
    r = _compose_config(DEPLOY / name)
    assert r.returncode == 0, r.stderr
    doc = yaml.safe_load(r.stdout)
    svcs = doc["services"]
    assert {"broker", "farfield"} <= set(svcs) and any(n.startswith("nearfield") for n in svcs)
    if name == "compose.yaml":
        assert not any(SWARM_ONLY & set(s) for s in svcs.values())
        assert svcs["broker"]["command"][:4] == ["serve", "broker", "--scene", "wave2_stokes2_quick"]
        assert all(net.get("internal") is True for net in doc["networks"].values())
    else:
        assert all(s["deploy"]["placement"]["constraints"] for s in svcs.values())


def test_containerfile_pins_runs_unprivileged_and_compiles_at_build():
    text = (DEPLOY / "Containerfile").read_text()
    assert "-c deploy/constraints.txt" in text and (DEPLOY / "constraints.txt").exists()
    pins = [ln for ln in (DEPLOY / "constraints.txt").read_text().splitlines() if ln and not ln.startswith("#")]
    assert all(re.match(r"^[a-z0-9_.-]+==[0-9][^ ]*$", p) for p in pins) and len(pins) > 10
    assert {"numba", "eclipse-zenoh", "numpy", "h5py"} <= {p.split("==")[0] for p in pins}
    assert re.search(r"^USER (?!root)\w+", text, re.M) and 'ENTRYPOINT ["wavecouple"]' in text
    assert "wavecouple case still-water" in text  # the SPH kernels compiled into the image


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
