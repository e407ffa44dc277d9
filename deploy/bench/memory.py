"""The server's resident memory per session, for sizing a replica's memory
request (deploy/kubernetes/deployment.yaml).

    cargo build --release -p pmtg-server
    python deploy/bench/memory.py

Starts a release server, opens one-copy Minitaur sessions (each reset and
stepped 50 times), then a 16-copy Minitaur session and four 64-copy
figure-eight sessions, and prints the server's VmRSS after each.
"""
from __future__ import annotations

import pathlib
import subprocess

import pmtg_client

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main() -> None:
    proc = subprocess.Popen([str(ROOT / "target" / "release" / "pmtg-server"), "--listen", "127.0.0.1:0"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    target = proc.stdout.readline().strip()

    def rss_mb() -> float:
        status = pathlib.Path(f"/proc/{proc.pid}/status").read_text()
        return int(status.split("VmRSS:")[1].split()[0]) / 1024

    try:
        print(f"idle: {rss_mb():.1f} MB")
        envs, prev = [], None
        for n in (1, 8, 32):
            while len(envs) < n:
                e = pmtg_client.make("minitaur", target=target)
                e.reset(seed=len(envs))
                for _ in range(50):
                    e.step(e.action_space.sample())
                envs.append(e)
            now = rss_mb()
            print(f"{n} one-copy Minitaur sessions: {now:.1f} MB")
            if n == 32:
                print(f"  per copy (1 -> 32): {(now - prev) / 31 * 1024:.0f} kB")
            if n == 1:
                prev = now
        v = pmtg_client.make_vec("minitaur", 16, target=target)
        v.reset(seed=0)
        for _ in range(20):
            v.step(v.action_space.sample())
        print(f"+ one 16-copy Minitaur session: {rss_mb():.1f} MB")
        f = [pmtg_client.make_vec("figure-eight", 64, target=target) for _ in range(4)]
        for x in f:
            x.reset(seed=0)
        print(f"+ four 64-copy figure-eight sessions: {rss_mb():.1f} MB")
    finally:
        proc.terminate()
        proc.wait()


if __name__ == "__main__":
    main()
