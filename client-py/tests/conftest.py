"""Fixtures: a real pmtg-server binary on 127.0.0.1:0 for the whole run."""
from __future__ import annotations

import pytest

from pmtg_client import LocalServer


@pytest.fixture(scope="session")
def server():
    with LocalServer() as s:
        yield s


@pytest.fixture(scope="session")
def target(server) -> str:
    return server.address
