# Session 15 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python scripts/session15/speed_split.py POLICY...
"""Split a policy's mean |v - v_T| into gait-frequency noise and slow error, here and there."""
import csv, json, subprocess, sys, tempfile
from pathlib import Path
import numpy as np

from pmtg_reference import mirror, transfer
from speed_stats import noise, slow_error


def stats(v, vt):
    v, vt = np.asarray(v), np.asarray(vt)
    return dict(raw=np.mean(np.abs(v - vt)), smooth=slow_error(v, vt), vstd=np.std(noise(v)),
                mean_v=np.mean(v), mean_vt=np.mean(vt))


def here(policy, seed):
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([transfer.ars_binary(), "eval", "--policy", str(policy), "--seed", str(seed), "--pushes", "true", "--out", d], check=True, capture_output=True)
        rows = list(csv.DictReader(open(Path(d) / "trace.csv")))
    return stats([float(r["forward_speed"]) for r in rows], [float(r["target_speed"]) for r in rows])


def there(policy, seed):
    p = json.load(open(policy)); c = dict(p["config"]); c["pushes"] = True
    env = mirror.MirrorEnv(c); act = mirror.make_policy(p); lo, hi = mirror.action_bounds(env.c)
    obs = env.reset(seed); v, vt = [], []
    while True:
        obs, r, term, trunc, info = env.step(act(obs, lo, hi))
        v.append(info["forward_speed"]); vt.append(info["target_speed"])
        if term or trunc: break
    env.close()
    return stats(v, vt)


for pol in sys.argv[1:]:
    with tempfile.TemporaryDirectory() as d:
        nom = transfer.nominal(Path(pol), Path(d))
        for side, f in (("here", here), ("there", there)):
            s = f(nom, 1000003)
            print(Path(pol).name, 1000003, side, " ".join(f"{k}={v:.3f}" for k, v in s.items()), flush=True)
