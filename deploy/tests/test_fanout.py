"""Fault-tolerant fan-out of `pmtg-ars train` over several replicas.

Three local servers; in the middle of a run one is SIGKILLed, another
SIGSTOPped (it hangs past the call timeout), the killed one restarted on its
port (it is used again), and the third drained with SIGTERM. Every rollout is
fixed by its seed, so `curve.csv` must equal an in-process run's in every
column but the wall time."""

from __future__ import annotations

import csv
import signal
import subprocess

from conftest import binary, wait_for

# Short Minitaur episodes: about 2 s an iteration in a debug build, so the
# disturbances land inside iterations.
ARGS = ["train", "--env", "minitaur", "--config", "episode_seconds=4", "--max-rollouts", "112", "--seed", "5"]


def rows(path):
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except FileNotFoundError:
        return []


def without_wall(table):
    return [{k: v for k, v in r.items() if k != "wall_seconds"} for r in table]


def test_a_run_survives_killed_hung_and_drained_replicas(tmp_path, replicas):
    ars = str(binary("PMTG_ARS_BIN", "pmtg-ars"))
    local = tmp_path / "in-process"
    subprocess.run([ars, *ARGS, "--out", str(local)], check=True, capture_output=True, timeout=600)
    expected = rows(local / "curve.csv")
    assert len(expected) == 7

    a, b, c = replicas(3)
    out = tmp_path / "remote"
    log = open(tmp_path / "ars.log", "w+b")
    cmd = [ars, *ARGS, "--out", str(out), "--call-timeout", "3", "--replica-wait", "30"]
    for r in (a, b, c):
        cmd += ["--target", r.address]
    run = subprocess.Popen(cmd, stdout=log, stderr=log)
    curve = out / "curve.csv"
    try:
        wait_for(lambda: len(rows(curve)) >= 1, 300, "the first iteration")
        a.signal(signal.SIGKILL)          # dies in the middle of iteration 2
        a.wait(10)
        wait_for(lambda: len(rows(curve)) >= 2, 300, "iteration 2")
        c.signal(signal.SIGSTOP)          # hangs: its calls outlive --call-timeout
        a.start()                         # comes back on the same port
        wait_for(lambda: len(rows(curve)) >= 4, 300, "iteration 4")
        c.signal(signal.SIGCONT)
        b.signal(signal.SIGTERM)          # drained: graceful shutdown
        assert b.wait(30) == 0
        code = run.wait(600)
        log.seek(0)
        assert code == 0, log.read().decode()
    finally:
        if run.poll() is None:
            run.kill()
    log.seek(0)
    text = log.read().decode()
    assert without_wall(rows(curve)) == without_wall(expected), text
    assert f"replica {a.address} lost" in text, text
    assert f"replica {c.address} lost" in text and "call timeout" in text, text
    assert f"replica {a.address} is back" in text, text


def test_no_replica_is_an_error_naming_every_target(tmp_path):
    ars = str(binary("PMTG_ARS_BIN", "pmtg-ars"))
    r = subprocess.run([ars, *ARGS, "--out", str(tmp_path / "r"), "--replica-wait", "1",
                        "--target", "127.0.0.1:9", "--target", "dns:///localhost:9"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode != 0
    assert "no replica answered within 1 s" in r.stderr, r.stderr
    assert "127.0.0.1:9" in r.stderr and "dns:///localhost:9" in r.stderr, r.stderr


def test_a_dns_name_spreads_over_every_address(tmp_path, replicas):
    """`localhost` resolves to 127.0.0.1 (and ::1 where it is configured);
    the run trains through whatever it resolves to and matches in-process."""
    ars = str(binary("PMTG_ARS_BIN", "pmtg-ars"))
    (server,) = replicas(1)
    short = ["train", "--env", "figure-eight", "--max-rollouts", "32", "--seed", "2"]
    subprocess.run([ars, *short, "--out", str(tmp_path / "a")], check=True, capture_output=True, timeout=120)
    r = subprocess.run([ars, *short, "--out", str(tmp_path / "b"), "--target", f"dns:///localhost:{server.port}"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert without_wall(rows(tmp_path / "b" / "curve.csv")) == without_wall(rows(tmp_path / "a" / "curve.csv"))
