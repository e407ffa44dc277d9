# Session 25 diagnostic (docs/fidelity.md): the heading the slow-walk policies end on, here and in the reference, beside
# their speed error. Here: `pmtg-ars eval` on the policy file as trained (its randomisation drawn per episode) and
# nominal (the randomisation dropped, as the transfer table runs it); there: the committed transfer JSON's episodes.
#   cd reference && PMTG_ARS_BIN=../target/release/pmtg-ars PYTHONPATH=. ../.venv-ref/bin/python scripts/session25/yaw.py TRANSFER.json ...
import json
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from pmtg_reference import transfer as T

REPO = Path(__file__).resolve().parents[3]


def run(policy, seed):
    s = T.eval_summary(policy, seed)
    return s["final_yaw"], s["mean_abs_speed_error"], s["fell"]


rows = []
with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(2) as pool:
    for f in sys.argv[1:]:
        for x in json.loads(Path(f).read_text()):
            p = REPO / x["path"]
            nom = T.nominal(p, Path(tmp))
            jobs = [(pool.submit(run, p, s), pool.submit(run, nom, s), e) for s, e in zip(x["seeds"], x["there"])]
            for a, b, e in jobs:
                (ya, ea, fa), (yb, eb, fb) = a.result(), b.result()
                rows.append((x["path"].split("/")[-1], ya, ea, fa, yb, eb, fb, e["yaw"], e["speed_error"], e["fell"]))
print("policy | episode: here as trained (yaw, error) | here nominal | there")
for r in rows:
    print(f"{r[0]:42s} {r[1]:+.2f} {r[2]:.3f}{'F' if r[3] else ' '} | {r[4]:+.2f} {r[5]:.3f}{'F' if r[6] else ' '} | {r[7]:+.2f} {r[8]:.3f}{'F' if r[9] else ' '}")
a = np.array([[abs(r[1]), abs(r[4]), abs(r[7]), r[8], r[5]] for r in rows])
print(f"{len(rows)} episodes: |final yaw| median here as trained {np.median(a[:, 0]):.2f}, here nominal {np.median(a[:, 1]):.2f},"
      f" there {np.median(a[:, 2]):.2f} rad")
print(f"rank correlation there of |yaw| and speed error: {np.corrcoef(np.argsort(np.argsort(a[:, 2])), np.argsort(np.argsort(a[:, 3])))[0, 1]:+.2f};"
      f" here nominal: {np.corrcoef(np.argsort(np.argsort(a[:, 1])), np.argsort(np.argsort(a[:, 4])))[0, 1]:+.2f}")
met = np.array([(not r[9]) and r[8] <= 0.08 for r in rows])
print(f"there, |yaw| median of episodes meeting the bar {np.median(a[met, 2]):.2f} rad ({met.sum()}), of the others {np.median(a[~met, 2]):.2f} ({(~met).sum()})")
