"""Fault-tolerant fan-out of `pmtg-ars train` over several replicas.

Three local servers; in the middle of a run one is SIGKILLed, another
SIGSTOPped (it hangs past the call timeout), the killed one restarted on its
port (it is used again), and the third drained with SIGTERM. Every rollout is
fixed by its seed, so `curve.csv` must equal an in-process run's in every
column but the wall time."""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess

import pytest

from conftest import Replica, binary, wait_for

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


def test_dns_replicas_come_and_go(tmp_path):
    """`dns:///NAME:PORT` re-resolved every iteration. The name lives in a
    hosts file bind-mounted over /etc/hosts for pmtg-ars alone (a private
    mount namespace: the machine's own file is untouched). Three servers on
    127.0.0.2-4 share one port; the name first gives .2 and .3, then .2 and
    .4: .3 leaves, .4 joins, and the curve is in-process's."""
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        if os.environ.get("PMTG_REQUIRE_CONTAINERS") == "1":
            pytest.fail("needs root and unshare (a private mount namespace for the hosts file)")
        pytest.skip("needs root and unshare (a private mount namespace for the hosts file)")
    ars = str(binary("PMTG_ARS_BIN", "pmtg-ars"))
    local = tmp_path / "in-process"
    subprocess.run([ars, *ARGS, "--out", str(local)], check=True, capture_output=True, timeout=600)

    first = Replica(tmp_path, "dns0", host="127.0.0.2")
    servers = [first] + [Replica(tmp_path, f"dns{i}", host=f"127.0.0.{i + 2}", port=first.port) for i in (1, 2)]
    hosts = tmp_path / "hosts"

    def publish(*ips):
        # In place: the bind mount follows the file's inode.
        with open(hosts, "r+" if hosts.exists() else "w") as f:
            f.seek(0)
            f.truncate()
            f.write("127.0.0.1 localhost\n" + "".join(f"{ip} pmtg-replicas.test\n" for ip in ips))

    publish("127.0.0.2", "127.0.0.3")
    out = tmp_path / "remote"
    target = f"dns:///pmtg-replicas.test:{first.port}"
    script = f'mount --bind "$1" /etc/hosts && shift && exec "$@"'
    log = open(tmp_path / "ars.log", "w+b")
    run = subprocess.Popen(["unshare", "--mount", "sh", "-c", script, "sh", str(hosts), ars, *ARGS,
                            "--out", str(out), "--target", target], stdout=log, stderr=log)
    try:
        wait_for(lambda: len(rows(out / "curve.csv")) >= 2, 300, "iteration 2")
        publish("127.0.0.2", "127.0.0.4")
        code = run.wait(600)
        log.seek(0)
        text = log.read().decode()
        assert code == 0, text
    finally:
        if run.poll() is None:
            run.kill()
        for s in servers:
            s.stop()
    assert "2 replica(s): 127.0.0.2:" in text, text
    assert f"replica 127.0.0.3:{first.port} left" in text, text
    assert f"replica 127.0.0.4:{first.port} joined" in text, text
    assert without_wall(rows(out / "curve.csv")) == without_wall(rows(local / "curve.csv"))
