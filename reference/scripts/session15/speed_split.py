# Session 15 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python scripts/session15/speed_split.py POLICY...
"""Split a policy's mean |v - v_T| into gait-frequency noise and slow error, here and there."""
import csv, json, math, subprocess, sys, tempfile
from pathlib import Path
import numpy as np

from pmtg_reference import mirror, transfer

def stats(v, vt, yaw, vh):
    v, vt = np.asarray(v), np.asarray(vt)
    k = 100
    ma = np.convolve(v, np.ones(k) / k, mode="same")
    return dict(raw=np.mean(np.abs(v - vt)), smooth=np.mean(np.abs(ma[k:-k] - vt[k:-k])),
                heading=np.mean(np.abs(np.asarray(vh) - vt)), vstd=np.std(v - ma),
                mean_v=np.mean(v), mean_vt=np.mean(vt), yaw=yaw[-1])

def here(policy, seed):
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([transfer.ars_binary(), "eval", "--policy", str(policy), "--seed", str(seed), "--pushes", "true", "--out", d], check=True, capture_output=True)
        rows = list(csv.DictReader(open(Path(d) / "trace.csv")))
    v = [float(r["forward_speed"]) for r in rows]; vt = [float(r["target_speed"]) for r in rows]
    yaw = [float(r["yaw"]) for r in rows]
    px = [float(r["pose_chassis_px"]) for r in rows]; py = [float(r["pose_chassis_py"]) for r in rows]
    vh = [v[0]] + [((px[i]-px[i-1])*math.cos(yaw[i]) + (py[i]-py[i-1])*math.sin(yaw[i]))/0.01 for i in range(1, len(rows))]
    return stats(v, vt, yaw, vh)

def there(policy, seed):
    p = json.load(open(policy)); c = dict(p["config"]); c["pushes"] = True
    env = mirror.MirrorEnv(c); act = mirror.make_policy(p); lo, hi = mirror.action_bounds(env.c)
    obs = env.reset(seed); v, vt, yaw, vh = [], [], [], []
    prev = env.env.minitaur.GetBasePosition()
    while True:
        obs, r, term, trunc, info = env.step(act(obs, lo, hi))
        pos = env.env.minitaur.GetBasePosition()
        v.append(info["forward_speed"]); vt.append(info["target_speed"]); yaw.append(info["yaw"])
        vh.append(((pos[0]-prev[0])*math.cos(info["yaw"]) + (pos[1]-prev[1])*math.sin(info["yaw"]))/0.01); prev = pos
        if term or trunc: break
    env.close()
    return stats(v, vt, yaw, vh)

for pol in sys.argv[1:]:
    with tempfile.TemporaryDirectory() as d:
        nom = transfer.nominal(Path(pol), Path(d))
        for seed in (1000003,):
            for side, f in (("here", here), ("there", there)):
                s = f(nom, seed)
                print(Path(pol).name, seed, side, " ".join(f"{k}={v:.3f}" for k, v in s.items()), flush=True)
