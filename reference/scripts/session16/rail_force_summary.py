# Session 16 (docs/fidelity.md): ../.venv-ref/bin/python scripts/session16/rail_force_summary.py ../docs/fidelity/session16/rail-force.txt
"""rail_force.py's printed rows, summarised: rank correlations over the files that do not fall there,
and the there-error of the files that lean little on the rails here against the rest."""
import re, sys

import numpy as np

ROW = re.compile(r"(\S+)\s+here err ([\d.]+) noise (\S+) force\s+([\d.]+) \| there err ([\d.]+) noise (\S+) force\s+([\d.]+) fell=(\w+)")


def spearman(x, y):
    rx, ry = np.argsort(np.argsort(x)), np.argsort(np.argsort(y))
    return float(np.corrcoef(rx, ry)[0, 1])


rows = []
for line in open(sys.argv[1]):
    m = ROW.match(line)
    if m:
        rows.append(dict(name=m[1], he=float(m[2]), hf=float(m[4]), te=float(m[5]), tn=float(m[6]), tf=float(m[7]),
                         fell=m[8] == "True"))
ok = [r for r in rows if not r["fell"] and np.isfinite(r["tn"])]
col = lambda rs, k: np.array([r[k] for r in rs])
print(f"{len(rows)} files, {len(ok)} without a fall there (and 2 s or more)")
print(f"Spearman over those: force here / error there {spearman(col(ok, 'hf'), col(ok, 'te')):+.2f}, "
      f"force here / noise there {spearman(col(ok, 'hf'), col(ok, 'tn')):+.2f}, "
      f"force there / error there {spearman(col(ok, 'tf'), col(ok, 'te')):+.2f}; "
      f"force here / force there (all files) {spearman(col(rows, 'hf'), col(rows, 'tf')):+.2f}")
print(f"mean link force: here median {np.median(col(rows, 'hf')):.1f} N, there median {np.median(col(rows, 'tf')):.1f} N")
for label, sel in (("under 20 N here", [r for r in rows if r["hf"] < 20]), ("20 N or more", [r for r in rows if r["hf"] >= 20])):
    nf = [r for r in sel if not r["fell"]]
    print(f"{label}: {len(sel)} files, {len(sel) - len(nf)} fall there; without a fall: median error here "
          f"{np.median(col(nf, 'he')):.3f}, there {np.median(col(nf, 'te')):.3f} m/s; meet the bar there: "
          f"{sum(r['te'] <= 0.08 for r in nf)}")
