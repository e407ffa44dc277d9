"""Shared helpers for the scaling-out tests: local pmtg-server replicas as
real processes (so they can be SIGKILLed, SIGSTOPped and SIGTERMed), and
the binaries under test ($PMTG_SERVER_BIN, $PMTG_ARS_BIN, else target/debug)."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def binary(env: str, name: str) -> pathlib.Path:
    path = pathlib.Path(os.environ.get(env) or ROOT / "target" / "debug" / name)
    if not path.is_file():
        pytest.fail(f"{path} not found: build it (cargo build -p {name}) or set ${env}")
    return path


class Replica:
    """One pmtg-server process on `host` (127.0.0.1); `port` 0 picks a free one,
    and a restart reuses the port it got."""

    def __init__(self, workdir: pathlib.Path, name: str, port: int = 0, extra: tuple[str, ...] = (),
                 host: str = "127.0.0.1"):
        self.workdir, self.name, self.port, self.extra, self.host = workdir, name, port, extra, host
        self.proc: subprocess.Popen | None = None
        self.start()

    def start(self) -> None:
        log = open(self.workdir / f"{self.name}.log", "ab")
        self.proc = subprocess.Popen(
            [str(binary("PMTG_SERVER_BIN", "pmtg-server")), "--listen", f"{self.host}:{self.port}", *self.extra],
            stdout=subprocess.PIPE, stderr=log)
        line = self.proc.stdout.readline().decode().strip()
        if not line:
            raise RuntimeError(f"{self.name}: the server printed no address (see {self.name}.log)")
        self.address = line
        self.port = int(line.rsplit(":", 1)[1])

    def signal(self, sig: int) -> None:
        assert self.proc is not None
        self.proc.send_signal(sig)

    def wait(self, timeout: float) -> int:
        assert self.proc is not None
        return self.proc.wait(timeout)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            try:
                self.proc.send_signal(signal.SIGCONT)
                self.proc.kill()
                self.proc.wait(10)
            except ProcessLookupError:
                pass


@pytest.fixture
def replicas(tmp_path):
    made: list[Replica] = []

    def make(n: int, extra: tuple[str, ...] = ()) -> list[Replica]:
        for i in range(n):
            made.append(Replica(tmp_path, f"replica{len(made)}", extra=extra))
        return made[-n:]

    yield make
    for r in made:
        r.stop()


def wait_for(predicate, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
