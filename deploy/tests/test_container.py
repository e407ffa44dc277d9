"""The pmtg-server container image (deploy/container/Dockerfile), run with
podman: health over gRPC, one episode through the Python client with the
token and TLS from mounted files, a non-root user, and a SIGTERM stop within
the grace period.

The image is built by scripts/test.sh (`PMTG_IMAGE`, from bases made of
Debian packages by deploy/container/local-bases.sh). Without PMTG_IMAGE the
test is skipped, unless PMTG_REQUIRE_CONTAINERS=1 (CI), where it fails."""

from __future__ import annotations

import os
import shutil
import subprocess
import time

import grpc
import numpy as np
import pytest

import pmtg_client
from pmtg_client.connection import Connection

from manifests import container, tls_deployment

IMAGE = os.environ.get("PMTG_IMAGE")
TOKEN = "container-test-token-0123456789"
GRACE = 5


def podman(*args: str, check: bool = True, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(["podman", *args], capture_output=True, text=True, check=check, timeout=timeout)


@pytest.fixture
def image():
    if not IMAGE or shutil.which("podman") is None:
        if os.environ.get("PMTG_REQUIRE_CONTAINERS") == "1":
            pytest.fail("PMTG_REQUIRE_CONTAINERS=1 but no image: set PMTG_IMAGE (scripts/test.sh builds it)")
        pytest.skip("no container image: set PMTG_IMAGE (scripts/test.sh builds one with podman)")
    return IMAGE


@pytest.fixture
def secrets(tmp_path):
    d = tmp_path / "secrets"
    d.mkdir()
    (d / "token").write_text(TOKEN + "\n")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(d / "tls.key"),
                    "-out", str(d / "tls.crt"), "-days", "1", "-subj", "/CN=localhost",
                    "-addext", "subjectAltName=DNS:localhost", "-addext", "basicConstraints=critical,CA:FALSE"],
                   check=True, capture_output=True)
    # The server runs as uid 10001: the mounted files must be readable by it
    # (in Kubernetes: the Secret's defaultMode and the pod's fsGroup).
    for f in d.iterdir():
        f.chmod(0o644)
    return d


def health(port: int, ca: bytes | None = None, service: str = "") -> bytes:
    """grpc.health.v1.Health/Check as raw bytes: the request is field 1, the
    service name; HealthCheckResponse{status: SERVING} is b"\\x08\\x01",
    NOT_SERVING b"\\x08\\x02"."""
    request = b"\x0a" + bytes([len(service)]) + service.encode() if service else b""
    ch = (grpc.secure_channel(f"localhost:{port}", grpc.ssl_channel_credentials(root_certificates=ca))
          if ca is not None else grpc.insecure_channel(f"localhost:{port}"))
    with ch:
        check = ch.unary_unary("/grpc.health.v1.Health/Check", request_serializer=lambda b: b,
                               response_deserializer=lambda b: b)
        return check(request, timeout=5)


def test_the_image_serves_an_episode_and_stops_on_sigterm(image, secrets):
    """The container runs with the Kubernetes TLS overlay's own arguments and
    mounts (deploy/kubernetes/tls), the grace shortened to GRACE s."""
    c = container(tls_deployment())
    args = [a if not a.startswith("--shutdown-grace=") else f"--shutdown-grace={GRACE}" for a in c["args"]]
    mounts = {m["name"]: m["mountPath"] for m in c["volumeMounts"]}
    ports = {p["name"]: p["containerPort"] for p in c["ports"]}
    volumes = []
    for name, path in mounts.items():
        volumes += ["-v", f"{secrets}:{path}:ro"]
    cid = podman("run", "-d", "-p", f"127.0.0.1::{ports['grpc']}", "-p", f"127.0.0.1::{ports['health']}",
                 *volumes, image, *args).stdout.strip()
    try:
        def host_port(name):
            return int(podman("port", cid, f"{ports[name]}/tcp").stdout.strip().rsplit(":", 1)[1])
        port, health_port = host_port("grpc"), host_port("health")
        assert podman("exec", cid, "id", "-u").stdout.strip() == "10001"
        ca = (secrets / "tls.crt").read_bytes()
        deadline = time.monotonic() + 30
        while True:
            try:
                assert health(port, ca) == b"\x08\x01"
                break
            except grpc.RpcError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        # The kubelet's view: plaintext, no token, on the health port.
        assert health(health_port) == b"\x08\x01"
        assert health(health_port, service="pmtg.v1.EnvService") == b"\x08\x01"
        # One episode through the Python client, with the token and TLS.
        conn = Connection(f"localhost:{port}", token=TOKEN, tls_ca=str(secrets / "tls.crt"), connect_timeout=10.0)
        env = pmtg_client.PmtgEnv("figure-eight", connection=conn, seed=0)
        obs, _ = env.reset(seed=3)
        steps, done = 0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, np.float32))
            assert np.isfinite(reward)
            steps, done = steps + 1, terminated or truncated
        assert steps > 100 and obs.shape == env.observation_space.shape
        env.close()
        conn.close()
        # Without the token the server refuses.
        with pytest.raises(pmtg_client.errors.UnauthenticatedError):
            Connection(f"localhost:{port}", tls_ca=str(secrets / "tls.crt"), connect_timeout=5.0)
        # SIGTERM (podman stop), a clean exit within the grace period.
        t0 = time.monotonic()
        podman("stop", "-t", str(GRACE + 5), cid)
        took = time.monotonic() - t0
        state = podman("inspect", cid, "--format", "{{.State.ExitCode}}").stdout.strip()
        assert state == "0", podman("logs", cid, check=False).stderr
        assert took < GRACE + 1, f"stopped in {took:.1f} s, past the {GRACE} s grace"
        logs = podman("logs", cid).stderr
        assert "auth=true" in logs and "tls=true" in logs, logs
        assert "shutdown requested" in logs, logs
    finally:
        podman("rm", "-f", cid, check=False)
