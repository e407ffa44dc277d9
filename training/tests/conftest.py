"""One pmtg-server (the binary `pmtg_client.LocalServer` finds) for the run."""
from __future__ import annotations

import pytest

import pmtg_client


@pytest.fixture(scope="session")
def target() -> str:
    with pmtg_client.LocalServer() as server:
        yield server.address
