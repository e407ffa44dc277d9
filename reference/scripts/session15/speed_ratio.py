# Session 15 diagnostic (docs/fidelity.md): cd reference && PYTHONPATH=. PMTG_ARS_BIN=../target/release/pmtg-ars ../.venv-ref/bin/python scripts/session15/speed_ratio.py TRANSFER_JSON
"""Mean speed here and there for every slow-walk PMTG policy of the last transfer table (seed 1000003)."""
import csv, json, subprocess, sys, tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from pmtg_reference import transfer
rows = json.load(open(sys.argv[1]))
sel = [r for r in rows if r["bar"] == 0.08 and "walk" in r["policy"] and "vanilla" not in r["policy"]]
def here(r):
    with tempfile.TemporaryDirectory() as d:
        nom = transfer.nominal(Path("..") / r["path"], Path(d))
        subprocess.run([transfer.ars_binary(), "eval", "--policy", str(nom), "--seed", "1000003", "--pushes", "true", "--out", d], check=True, capture_output=True)
        t = list(csv.DictReader(open(Path(d) / "trace.csv")))
        return float(t[-1]["distance"]) - float(t[0]["distance"]) , len(t)
with ThreadPoolExecutor(2) as ex:
    res = list(ex.map(here, sel))
out = []
for r, (dh, n) in zip(sel, res):
    t = r["there"][0]
    out.append(dict(policy=r["policy"], here_err=r["here"][0]["speed_error"], there_err=t["speed_error"], here_v=dh / (n * 0.01),
                    there_v=t["distance"] / (t["steps"] * 0.01), there_fell=t["fell"], there_yaw=t["yaw"]))
    o = out[-1]
    print(f"{Path(o['policy']).name:60s} here {o['here_err']:.3f} v={o['here_v']:.3f} | there {o['there_err']:.3f} v={o['there_v']:.3f} fell={o['there_fell']}")
