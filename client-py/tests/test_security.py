"""Bearer-token authentication and TLS against the real server binary."""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

import pmtg_client
from pmtg_client import Connection, LocalServer, UnauthenticatedError

TOKEN = "python-test-token-0123456789"


@pytest.fixture(scope="module")
def token_server(tmp_path_factory):
    path = tmp_path_factory.mktemp("auth") / "token"
    path.write_text(TOKEN + "\n")
    with LocalServer(args=["--auth-token-file", str(path)]) as s:
        yield s


def test_a_missing_or_wrong_token_is_unauthenticated(token_server, monkeypatch):
    monkeypatch.delenv("PMTG_AUTH_TOKEN", raising=False)
    with pytest.raises(UnauthenticatedError, match="authorization: Bearer"):
        Connection(token_server.address)
    with pytest.raises(UnauthenticatedError, match="invalid bearer token"):
        Connection(token_server.address, token="not-the-token-but-long")


def test_the_token_opens_every_adapter(token_server, monkeypatch):
    conn = Connection(token_server.address, token=TOKEN)
    env = pmtg_client.PmtgEnv("figure-eight", connection=conn, seed=0)
    env.reset(seed=1)
    _, reward, *_ = env.step(np.zeros(4, np.float32))
    assert reward < 0
    env.close()
    conn.close()
    # $PMTG_AUTH_TOKEN is the default, so make()/make_vec() work unchanged.
    monkeypatch.setenv("PMTG_AUTH_TOKEN", TOKEN)
    venv = pmtg_client.make_vec("figure-eight", 3, target=token_server.address, seed=0)
    obs, _ = venv.reset()
    assert obs.shape == (3, 4)
    venv.close()


@pytest.fixture(scope="module")
def tls_server(tmp_path_factory):
    if shutil.which("openssl") is None:
        pytest.skip("openssl is needed to make the self-signed test certificate")
    d = tmp_path_factory.mktemp("tls")
    cert, key = d / "cert.pem", d / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(cert),
                    "-days", "1", "-subj", "/CN=localhost", "-addext", "subjectAltName=DNS:localhost",
                    "-addext", "basicConstraints=critical,CA:FALSE"],
                   check=True, capture_output=True)
    with LocalServer(args=["--tls-cert", str(cert), "--tls-key", str(key)]) as s:
        yield s, cert


def test_tls_with_a_self_signed_certificate(tls_server):
    server, cert = tls_server
    port = server.address.rsplit(":", 1)[1]
    conn = Connection(f"localhost:{port}", tls_ca=str(cert), connect_timeout=5.0)
    env = pmtg_client.PmtgEnv("figure-eight", connection=conn, seed=0)
    env.reset(seed=2)
    obs, *_ = env.step(np.zeros(4, np.float32))
    assert obs.shape == (4,)
    env.close()
    conn.close()
    # Without TLS the server cannot be used.
    with pytest.raises(pmtg_client.PmtgError):
        Connection(f"localhost:{port}", connect_timeout=2.0, timeout=2.0)
