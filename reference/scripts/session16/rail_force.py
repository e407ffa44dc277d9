# Session 16 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=.:scripts/session15 PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python scripts/session16/rail_force.py TRANSFER_JSON [START]
# (START: skip the table's first START slow-walk files, to finish a run that was cut off; the rows
# print in the table's order. The session's figures: docs/fidelity/session16/rail-force.txt.)
"""For every slow-walk PMTG policy of a transfer table (seed 1000003, pushes on, nominal config):
the summed link-link normal force per control step here (the info row's `self_contact_force`)
and there (PyBullet's robot-robot contact points after each control step's last physics step, as
`MirrorEnv.self_contact_force`), beside each side's mean |v - v_T| and per-step speed noise.
It prints one row per file; `rail_force_summary.py` summarises the rows."""
import csv, json, subprocess, sys, tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from pmtg_reference import mirror, transfer
from speed_stats import noise


def noise_std(v):
    """The per-step speed noise's std; nan for an episode under 2 s (it falls early)."""
    n = noise(v)
    return float(np.std(n)) if len(n) else float("nan")


def here(policy):
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([transfer.ars_binary(), "eval", "--policy", str(policy), "--seed", "1000003", "--pushes", "true",
                        "--out", d], check=True, capture_output=True)
        rows = list(csv.DictReader(open(Path(d) / "trace.csv")))
    v = np.array([float(r["forward_speed"]) for r in rows])
    vt = np.array([float(r["target_speed"]) for r in rows])
    f = np.array([float(r["self_contact_force"]) for r in rows])
    return dict(err=float(np.mean(np.abs(v - vt))), noise=noise_std(v), force=float(f.mean()))


def there(policy):
    p = json.load(open(policy)); c = dict(p["config"]); c["pushes"] = True
    env = mirror.MirrorEnv(c); act = mirror.make_policy(p); lo, hi = mirror.action_bounds(env.c)
    obs = env.reset(1000003)
    v, vt, f = [], [], []
    while True:
        obs, r, term, trunc, info = env.step(act(obs, lo, hi))
        v.append(info["forward_speed"]); vt.append(info["target_speed"])
        f.append(env.self_contact_force())
        if term or trunc:
            break
    env.close()
    v, vt, f = np.array(v), np.array(vt), np.array(f)
    return dict(err=float(np.mean(np.abs(v - vt))), noise=noise_std(v), force=float(f.mean()),
                fell=bool(info["fell"]))


def one(row):
    with tempfile.TemporaryDirectory() as d:
        nom = transfer.nominal(Path("..") / row["path"], Path(d))
        return dict(policy=row["path"], here=here(nom), there=there(nom))


def main():
    rows = json.load(open(sys.argv[1]))
    sel = [r for r in rows if r["bar"] == 0.08 and "walk" in r["policy"] and "vanilla" not in r["policy"]]
    sel = sel[int(sys.argv[2]) if len(sys.argv) > 2 else 0:]
    with ProcessPoolExecutor(2) as ex:
        for o in ex.map(one, sel):
            h, t = o["here"], o["there"]
            print(f"{Path(o['policy']).name:58s} here err {h['err']:.3f} noise {h['noise']:.3f} force {h['force']:6.1f} | "
                  f"there err {t['err']:.3f} noise {t['noise']:.3f} force {t['force']:6.1f} fell={t['fell']}", flush=True)
    print(f"{len(sel)} files; summarise the rows with scripts/session16/rail_force_summary.py")


if __name__ == "__main__":
    main()
