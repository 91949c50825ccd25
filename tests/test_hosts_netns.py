"""Separate hosts for real: the broker, the far field and the near field each in a network namespace this
test makes (veth pairs, addresses only inside them, no route out), talking mutual TLS with certificates
the test makes with openssl as deploy/HOSTS.md tells a user, under the access control of deploy/ (the
services known by their certificates' common names), through `wavecouple serve` with the real solvers.
The run equals the embedded run of the same scene; a certificate from another CA cannot connect; a
service's valid certificate cannot publish another role's keys.  Skipped (saying why) where network
namespaces cannot be made (not root, no `ip`)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from wavecouple.services.access import router_acl

pytestmark = pytest.mark.integration
SCENE = ["wave3_stokes3_quick", "--set", "run.duration=0.2"]
SERIES = ["gauges/time", "gauges/eta", "zones/z1/eta_sph", "zones/z1/eta", "zones/z1/phi", "zones/z1/substeps"]
RUN = "rnetns1"
BROKER = {"farfield": "10.77.1.1", "nearfield": "10.77.2.1"}   # the broker's address on each link
WC = [sys.executable, "-m", "wavecouple.services.cli"]


def _sh(*args, check=True):
    return subprocess.run(list(args), capture_output=True, text=True, check=check)


@pytest.fixture
def hosts(tmp_path):
    if os.geteuid() != 0 or shutil.which("ip") is None or shutil.which("openssl") is None:
        pytest.skip("network namespaces need root, `ip` and `openssl`")
    tag = f"{os.getpid() % 100000}"
    ns = {r: f"wc{r[0]}{tag}" for r in ("broker", "farfield", "nearfield")}
    try:
        _sh("ip", "netns", "add", ns["broker"])
    except subprocess.CalledProcessError as e:
        pytest.skip(f"cannot make a network namespace here: {e.stderr.strip()}")
    made = [ns["broker"]]
    try:
        for role in ("farfield", "nearfield"):
            _sh("ip", "netns", "add", ns[role])
            made.append(ns[role])
        for n in made:
            _sh("ip", "-n", n, "link", "set", "lo", "up")
        for i, role in enumerate(("farfield", "nearfield"), start=1):
            a, b = f"vb{role[0]}{tag}", f"v{role[0]}b{tag}"
            _sh("ip", "link", "add", a, "netns", ns["broker"], "type", "veth", "peer", "name", b, "netns", ns[role])
            _sh("ip", "-n", ns["broker"], "addr", "add", f"10.77.{i}.1/30", "dev", a)
            _sh("ip", "-n", ns[role], "addr", "add", f"10.77.{i}.2/30", "dev", b)
            _sh("ip", "-n", ns["broker"], "link", "set", a, "up")
            _sh("ip", "-n", ns[role], "link", "set", b, "up")
        yield ns, _certificates(tmp_path / "tls")
    finally:
        for n in made:
            _sh("ip", "netns", "del", n, check=False)


def _certificates(d):
    """A CA, the broker's certificate for its two addresses, one per service (CN = its user name), and a
    far-field certificate from another CA."""
    d.mkdir()
    o = lambda *a: _sh("openssl", *a)  # noqa: E731
    o("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj", "/CN=wavecouple-ca",
      "-keyout", str(d / "ca-key.pem"), "-out", str(d / "ca.pem"))
    o("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2", "-subj", "/CN=other-ca",
      "-keyout", str(d / "other-key.pem"), "-out", str(d / "other.pem"))
    for name, cn, san, ca in (("broker", "broker", "IP:10.77.1.1,IP:10.77.2.1", "ca"),
                              ("farfield", "farfield", "DNS:farfield", "ca"),
                              ("nearfield", "nearfield-z1", "DNS:nearfield-z1", "ca"),
                              ("rogue", "farfield", "DNS:farfield", "other")):
        o("req", "-newkey", "rsa:2048", "-nodes", "-subj", f"/CN={cn}", "-keyout", str(d / f"{name}-key.pem"),
          "-out", str(d / f"{name}.csr"))
        (d / f"{name}.ext").write_text(f"subjectAltName={san}\n")
        o("x509", "-req", "-in", str(d / f"{name}.csr"), "-CA", str(d / f"{ca}.pem"), "-CAkey", str(d / f"{ca}-key.pem"),
          "-CAcreateserial", "-days", "2", "-extfile", str(d / f"{name}.ext"), "-out", str(d / f"{name}-cert.pem"))
    return d


def _configs(tls, out):
    """The router's config (mutual TLS, the access control of deploy/ by certificate name) and each
    service's, as a user writes them from deploy/zenoh-*-tls.json5."""
    tls_r = {"root_ca_certificate": str(tls / "ca.pem"), "listen_private_key": str(tls / "broker-key.pem"),
             "listen_certificate": str(tls / "broker-cert.pem"), "enable_mtls": True}
    router = {"mode": "router", "transport": {"link": {"tls": tls_r}},
              "access_control": router_acl("*", ["farfield", "nearfield/z1"], by="cert_common_names")}
    (out / "router.json5").write_text(json.dumps(router))
    for name in ("farfield", "nearfield", "rogue"):
        c = {"mode": "client", "transport": {"link": {"tls": {
            "root_ca_certificate": str(tls / "ca.pem"), "connect_private_key": str(tls / f"{name}-key.pem"),
            "connect_certificate": str(tls / f"{name}-cert.pem"), "enable_mtls": True}}}}
        (out / f"{name}.json5").write_text(json.dumps(c))


def test_three_hosts_over_mutual_tls_equal_the_embedded_run(hosts, tmp_path, cached_kernels):
    from wavecouple import scenes
    from wavecouple.schemas.scene import load_scene

    ns, tls = hosts
    scene, _ = load_scene(scenes.path(SCENE[0]), [SCENE[2]])
    cached_kernels(scene)
    assert subprocess.run(WC + ["run", *SCENE, "--out", str(tmp_path / "embedded"), "--no-report", "-q"],
                          timeout=600).returncode == 0
    _configs(tls, tmp_path)
    t0 = time.perf_counter()
    ex = lambda role, *args: subprocess.Popen(  # noqa: E731
        ["ip", "netns", "exec", ns[role], *WC, "serve", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)
    broker = ex("broker", "broker", "--scene", SCENE[0], *SCENE[1:], "--zenoh-config", str(tmp_path / "router.json5"),
                "--listen", "tls/10.77.1.1:7447", "--listen", "tls/10.77.2.1:7447", "--run-id", RUN,
                "--out", str(tmp_path / "hosts"))
    time.sleep(1.0)
    rogue = subprocess.run(["ip", "netns", "exec", ns["farfield"], *WC, "serve", "farfield", "--zenoh-config",
                            str(tmp_path / "rogue.json5"), "--connect", "tls/10.77.1.1:7447", "--run-id", RUN],
                           capture_output=True, text=True, timeout=120)
    ff = ex("farfield", "farfield", "--zenoh-config", str(tmp_path / "farfield.json5"),
            "--connect", f"tls/{BROKER['farfield']}:7447", "--run-id", RUN)
    nf = ex("nearfield", "nearfield", "--zone", "z1", "--zenoh-config", str(tmp_path / "nearfield.json5"),
            "--connect", f"tls/{BROKER['nearfield']}:7447", "--run-id", RUN)
    # the far field's own certificate, forging the near field's state and the broker's shutdown
    forge = ("import sys, zenoh, time; from wavecouple.services.transport import make_config; "
             "c = zenoh.open(make_config('client', connect=[sys.argv[1]], config_file=sys.argv[2])); "
             f"[c.put('wavecouple/@v1/{RUN}/' + k, b'forged') for _ in range(20) for k in "
             "('nearfield/z1/state', 'broker/_/shutdown')]; time.sleep(0.5); print('forged sent')")
    forged = subprocess.run(["ip", "netns", "exec", ns["farfield"], sys.executable, "-c", forge,
                             f"tls/{BROKER['farfield']}:7447", str(tmp_path / "farfield.json5")],
                            capture_output=True, text=True, timeout=60)
    logs = {}
    for name, p in (("broker", broker), ("farfield", ff), ("nearfield", nf)):
        logs[name] = p.communicate(timeout=600)[0]
        assert p.returncode == 0, (name, logs[name][-3000:])
    wall = time.perf_counter() - t0
    assert "forged sent" in forged.stdout, forged.stderr[-2000:]
    assert rogue.returncode == 1 and "cannot open a zenoh client session" in rogue.stderr, rogue.stderr[-2000:]
    with h5py.File(tmp_path / "embedded" / "results.h5", "r") as a, h5py.File(tmp_path / "hosts" / "results.h5", "r") as b:
        assert b.attrs["status"] == "complete" and int(b.attrs["steps"]) == int(a.attrs["steps"]) == 4
        for k in SERIES:
            assert np.array_equal(a[k][()], b[k][()], equal_nan=True), k
        refused = json.loads(b.attrs["refused"])
    assert not refused.get("malformed") and not refused.get("spoofed"), refused   # the router dropped them
    print(f"three namespaces over mutual TLS: {wall:.1f} s wall")
