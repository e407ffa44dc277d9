"""Start a local pmtg-server on an ephemeral port (the embedded default of
the training scripts and the tests)."""
from __future__ import annotations

import os
import pathlib
import shutil
import signal
import subprocess
import threading
from typing import IO

BINARY = "pmtg-server"


def find_server_binary() -> str:
    """$PMTG_SERVER_BIN, else target/{release,debug}/pmtg-server in the current
    folder or a parent (a checkout), else pmtg-server on PATH."""
    env = os.environ.get("PMTG_SERVER_BIN")
    if env:
        if not os.access(env, os.X_OK):
            raise FileNotFoundError(f"PMTG_SERVER_BIN={env} is not an executable file")
        return env
    for base in [pathlib.Path.cwd(), *pathlib.Path.cwd().parents, *pathlib.Path(__file__).resolve().parents]:
        for profile in ("release", "debug"):
            candidate = base / "target" / profile / BINARY
            if candidate.is_file() and os.access(candidate, os.X_OK):
                return str(candidate)
    on_path = shutil.which(BINARY)
    if on_path:
        return on_path
    raise FileNotFoundError("pmtg-server not found: in a checkout, build it with `cargo build --release -p "
                            "pmtg-server` (or `cargo install --locked --path server` to put it on PATH), or set "
                            "PMTG_SERVER_BIN to its path; without Rust, connect to a running server instead "
                            "(make(..., target='HOST:PORT'))")


class LocalServer:
    """A pmtg-server child process on 127.0.0.1:0 (or `listen`, e.g.
    "unix:/tmp/pmtg.sock" for the same-host Unix socket); use as a context manager.

    `address` is the bound address the server printed as its first line
    ("127.0.0.1:PORT" or "unix:/path"), ready to pass as `target`.
    """

    def __init__(self, binary: str | None = None, args: list[str] | None = None, startup_timeout: float = 30.0,
                 stderr: IO[bytes] | int | None = subprocess.DEVNULL, listen: str = "127.0.0.1:0"):
        self.binary = binary or find_server_binary()
        self.proc = subprocess.Popen([self.binary, "--listen", listen, *(args or [])],
                                     stdout=subprocess.PIPE, stderr=stderr, stdin=subprocess.DEVNULL)
        line: list[bytes] = []
        reader = threading.Thread(target=lambda: line.append(self.proc.stdout.readline()), daemon=True)
        reader.start()
        reader.join(startup_timeout)
        if not line or not line[0].strip():
            self.stop()
            raise RuntimeError(f"{self.binary} did not print its address within {startup_timeout} s "
                               f"(exit code {self.proc.poll()})")
        self.address = line[0].decode().strip()

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGTERM, then SIGKILL after `timeout` seconds; returns the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdout:
            self.proc.stdout.close()
        return self.proc.returncode

    def __enter__(self) -> LocalServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
