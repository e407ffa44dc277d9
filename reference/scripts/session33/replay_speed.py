# Session 33 diagnostic (docs/fidelity.md): on the episodes that stay up, where does the reference's extra speed error
# come from? For each slow-walk file (its randomisation dropped) and one transfer seed, with pushes:
#   H  this project's env, closed loop (`pmtg-ars eval`: every step's commanded leg poses and forward speed);
#   R  the reference fed H's commanded leg poses step by step, open loop, with the same pushes (the mirror's reset,
#      settle and push schedule, then H's poses through the leg model instead of the policy);
#   M  the mirror, closed loop (the transfer's "there").
# R against H is the dynamics alone (same commands, no feedback); M against R is what the feedback then does with it.
# Printed per file: the mean speed error of H, R, M over the episode; the mean speed in the ramp-up, hold and
# ramp-down thirds; the slow error (1 s average against the target) and the gait-frequency noise of each; and how
# R's per-step speed departs from H's by TG phase (8 bins, after the first second).
#   cd reference && PYTHONPATH=.:scripts/session15 PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python \
#       scripts/session33/replay_speed.py [--seed 1000003] [--jobs 2] [--json OUT] FILE...
from __future__ import annotations

import concurrent.futures as cf
import csv
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import experiments as X
from pmtg_reference import mirror, transfer
from speed_stats import noise, slow_error

REPO = Path(__file__).resolve().parents[3]
BINS = 8


def here(policy: Path, seed: int) -> dict:
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([transfer.ars_binary(), "eval", "--policy", str(policy), "--seed", str(seed), "--pushes", "true",
                        "--out", d], check=True, capture_output=True)
        rows = list(csv.DictReader(open(Path(d) / "trace.csv")))
    u = [[float(r[f"{k}_{leg}"]) for leg in range(4) for k in ("swing", "extension")] for r in rows]
    return {"v": [float(r["forward_speed"]) for r in rows], "vt": [float(r["target_speed"]) for r in rows],
            "phase": [float(r["tg_phase"]) for r in rows], "u": u,
            "xy": [(float(r["pose_chassis_px"]), float(r["pose_chassis_py"])) for r in rows],
            "yaw": [float(r["yaw"]) for r in rows], "fell": rows[-1]["fell"] in ("1", "true", "1.0")}


def replay(policy: Path, seed: int, u_steps) -> dict:
    """H's leg poses in the reference, open loop, with the episode's pushes."""
    c = dict(json.loads(policy.read_text())["config"])
    c["pushes"] = True
    env = mirror.MirrorEnv(c)
    env.reset(seed)
    m = env.env.minitaur
    dt, substeps = env.c["control_dt"], round(env.c["control_dt"] / env.c["physics_dt"])
    v, vt, yaw, xy, fell = [], [], [], [], False
    for u in u_steps:
        targets = []
        for leg in range(4):
            targets += X.leg_motor_angles(leg, u[2 * leg], u[2 * leg + 1])
        x0 = m.GetBasePosition()[0]
        for k in range(substeps):
            env._physics_step(targets, env._push_at(env.time + k * env.c["physics_dt"]))
        env.time += dt
        pos = m.GetBasePosition()
        v.append((pos[0] - x0) / dt)
        vt.append(env.target_speed(env.time))
        yaw.append(env.heading())
        xy.append((pos[0], pos[1]))
        if X.up_z(m.GetTrueBaseOrientation()) < mirror.FALL_UP_Z or pos[2] < env.c["fall_height"]:
            fell = True
            break
    env.close()
    return {"v": v, "vt": vt, "fell": fell, "yaw": yaw, "xy": xy}


def closed(policy: Path, seed: int) -> dict:
    v, vt, yaw, xy = [], [], [], []

    def on_step(env, info):
        if info is not None:
            v.append(info["forward_speed"])
            vt.append(info["target_speed"])
            yaw.append(env.heading())
            xy.append(tuple(env.env.minitaur.GetBasePosition()[:2]))

    r = mirror.run_policy(str(policy), seed, pushes=True, on_step=on_step)
    return {"v": v, "vt": vt, "fell": r["fell"], "yaw": yaw, "xy": xy}


def summary(s: dict) -> dict:
    v, vt = np.array(s["v"]), np.array(s["vt"])
    n = len(v)
    third = [slice(0, n // 3), slice(n // 3, 2 * n // 3), slice(2 * n // 3, n)]
    full = n >= 2500
    return {"error": float(np.mean(np.abs(v - vt))), "fell": bool(s["fell"]), "steps": n,
            "v_thirds": [float(v[t].mean()) for t in third] if full else None,
            "vt_thirds": [float(vt[t].mean()) for t in third] if full else None,
            "slow": slow_error(v, vt) if n > 300 else None, "noise": float(np.std(noise(v))) if n > 300 else None,
            "v_per_second": [float(v[k:k + 100].mean()) for k in range(0, n - 99, 100)],
            # speed along the path (|xy displacement| per second) and the mean heading, per second
            "path_per_second": [float(np.hypot(*(np.array(s["xy"][k + 99]) - np.array(s["xy"][k])))) * 100 / 99
                                for k in range(0, n - 99, 100)],
            "yaw_per_second": [float(np.mean(s["yaw"][k:k + 100])) for k in range(0, n - 99, 100)],
            # the hold (seconds 9-16 of 25): mean x speed, path speed, |yaw|
            "hold": None if n < 1700 else {"v": float(v[900:1600].mean()),
                                           "path": float(np.hypot(*(np.array(s["xy"][1599]) - np.array(s["xy"][900])))) / 6.99,
                                           "abs_yaw": float(np.mean(np.abs(s["yaw"][900:1600])))}}


def one(job):
    path, seed = job
    with tempfile.TemporaryDirectory() as d:
        nom = transfer.nominal(REPO / path, Path(d))
        h = here(nom, seed)
        r = replay(nom, seed, h["u"])
        m = closed(nom, seed)
    n = min(len(h["v"]), len(r["v"]))
    dv = np.array(r["v"][:n]) - np.array(h["v"][:n])
    ph = np.array(h["phase"][:n]) % (2 * math.pi)
    keep = np.arange(n) >= 100
    bins = np.minimum((ph / (2 * math.pi) * BINS).astype(int), BINS - 1)
    by_phase = [float(dv[keep & (bins == b)].mean()) if np.any(keep & (bins == b)) else None for b in range(BINS)]
    corr = float(np.corrcoef(np.array(r["v"][100:n]), np.array(h["v"][100:n]))[0, 1]) if n > 200 else None
    return {"path": path, "seed": seed, "H": summary(h), "R": summary(r), "M": summary(m),
            "dv_by_phase": by_phase, "corr_RH": corr,
}


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    opts = {}
    for k in ("--seed", "--jobs", "--json"):
        if k in args:
            i = args.index(k)
            opts[k] = args[i + 1]
            del args[i:i + 2]
    seed, jobs = int(opts.get("--seed", 1000003)), int(opts.get("--jobs", 2))
    if not args:
        raise SystemExit("give one or more repo-relative policy files")
    with cf.ProcessPoolExecutor(jobs) as ex:
        res = list(ex.map(one, [(p, seed) for p in args]))
    print(f"episode seed {seed}, pushes on; error = mean |v - v_T| over the episode (v along world x, the bar's); "
          "path speed = chassis xy displacement per time; slow / noise as session 15")
    print("file | error H / R / M (R, M falls) | hold (9-16 s, target 0.40): x speed H / R / M | path speed H / R / M | "
          "mean |yaw| H / R / M | slow H/R/M | noise H/R/M | corr R,H | R - H by TG phase (8 bins, m/s)")
    for x in res:
        h, r, m = x["H"], x["R"], x["M"]
        slow = "/".join("-" if s["slow"] is None else f"{s['slow']:.3f}" for s in (h, r, m))
        nz = "/".join("-" if s["noise"] is None else f"{s['noise']:.3f}" for s in (h, r, m))
        ph = " ".join("-" if b is None else f"{b:+.3f}" for b in x["dv_by_phase"])

        def hold(key, f="{:.3f}"):
            return " / ".join("-" if s["hold"] is None else f.format(s["hold"][key]) for s in (h, r, m))

        falls = ", ".join(f"{k} fell at {s['steps']}" for k, s in (("R", r), ("M", m)) if s["fell"]) or "up"
        print(f"{Path(x['path']).name} | {h['error']:.3f} / {r['error']:.3f} / {m['error']:.3f} ({falls}) | {hold('v')} | "
              f"{hold('path')} | {hold('abs_yaw', '{:.2f}')} | {slow} | {nz} | {x['corr_RH']:.2f} | {ph}", flush=True)
    if "--json" in opts:
        Path(opts["--json"]).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
