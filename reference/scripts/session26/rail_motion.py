# Session 26 diagnostic (docs/fidelity.md): the rail contact's motion in the reference and in this model, per TG on the
# ground. Both record the back inboard upper links' and their rail plates' box poses before every physics step
# (rail_poses.py; `pmtg-fidelity replay --rail-poses`, here with Bullet's rail points and the stale trigger, no brake),
# and both are run through this model's rail bookkeeping (`pmtg-fidelity rail-replay`, session 24's point source), so
# that the engaged shares differ only by the motion. Then, after the first second: how fast the plate's normal turns
# (deg per physics step), how fast the link turns in the plate's plane against it (the hip's swing, rad/s), and the
# link's gap to the plate along the plate's normal (um, from the boxes' centres and thicknesses).
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session26/rail_motion.py [TG ...]
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

HERE = Path(__file__).resolve().parent
SKIP = 500
MODEL = ["contact_recycling=false", "rail_clearance=0.000038", "rail_manifold=bullet", "rail_stick_trigger=stale"]


def rot(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def motion(doc, motor):
    link, rail = doc["pairs"][motor]
    lh = np.array(doc["sizes"][link][0]) / 2
    turn, swing, gap = [], [], []
    prev = None
    for s in doc["steps"][SKIP:]:
        lp = s["poses"][link][0]
        # the plate box nearest the link, in the link's thickness direction
        plates = [(np.array(b), np.array(doc["sizes"][rail][i]) / 2) for i, b in enumerate(s["poses"][rail])]
        rel = [rot(b[3:]).T @ (np.array(lp[:3]) - b[:3]) for b, _ in plates]
        k = int(np.argmin([np.linalg.norm(r) for r in rel]))
        (pb, ph), r = plates[k], rel[k]
        Rp, Rl = rot(pb[3:]), rot(lp[3:])
        axis = int(np.argmin(ph))  # the plate's thin axis: its normal
        n = Rp[:, axis]
        link_in_plate = Rp.T @ Rl
        gap.append((abs(r[axis]) - ph[axis] - lh[int(np.argmin(lh[1:])) + 1]) * 1e6)
        long_axis = link_in_plate[:, int(np.argmax(lh))]
        inplane = np.arctan2(long_axis[(axis + 2) % 3], long_axis[(axis + 1) % 3])
        if prev is not None:
            turn.append(np.degrees(np.arccos(np.clip(abs(np.dot(n, prev[0])), -1, 1))))
            d = inplane - prev[1]
            swing.append(abs((d + np.pi) % (2 * np.pi) - np.pi) / 0.002)
        prev = (n, inplane)
    return np.array(turn), np.array(swing), np.array(gap)


names = sys.argv[1:] or ["walk-s2", "walk", "fast"]
with tempfile.TemporaryDirectory() as tmp:
    for name in names:
        ref_file, here_file = Path(tmp) / "ref.json", Path(tmp) / "here.json"
        subprocess.run([sys.executable, str(HERE / "rail_poses.py"), name, str(ref_file)], check=True, capture_output=True)
        t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": 10.0})
        cmd = [ours.binary(), "replay", "--settle", "0.5", "--rail-poses", str(here_file)]
        for kv in MODEL:
            cmd += ["--set", kv]
        subprocess.run(cmd, input=json.dumps([r["targets"] for r in t["rows"]]), check=True, capture_output=True, text=True)
        for label, f in (("reference", ref_file), ("this model", here_file)):
            doc = json.loads(f.read_text())
            rr = json.loads(subprocess.run([ours.binary(), "rail-replay", str(f), "--found-within", "0.00001"],
                                           check=True, capture_output=True, text=True).stdout)
            cells = []
            for m in doc["pairs"]:
                turn, swing, gap = motion(doc, m)
                stale = np.array(rr["motors"][m]["stale"])[SKIP:]
                cells.append(f"motor {m}: stale {stale.mean():.2f}; normal turn p50/p95 {np.median(turn):.4f} / {np.percentile(turn, 95):.4f} deg per step;"
                             f" swing p50/p95 {np.median(swing):.2f} / {np.percentile(swing, 95):.2f} rad/s; gap p5/p50 {np.percentile(gap, 5):.1f} / {np.median(gap):.1f} um")
            print(f"{name}, {label}: " + " | ".join(cells), flush=True)
