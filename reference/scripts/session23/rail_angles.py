# Session 23 diagnostic (docs/fidelity.md): per 0.1 rad bin of the back inboard motors' angle, the reference's
# deepest rail contact (mm) and mean rail force (N), held 1 m up and on the ground, over a TG's 10 s replay.
#   cd reference && PYTHONPATH=. ../.venv-ref/bin/python scripts/session23/rail_angles.py walk-s2 walk
import sys
import numpy as np
from pmtg_reference import experiments as X
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES
LINKS = {3: "upper_leg_back_leftR_link", 6: "upper_leg_back_rightL_link"}
for name in sys.argv[1:]:
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False, "episode_seconds": 10.0})
    targets = [r["targets"] for r in t["rows"]]
    for held in (True, False):
        env, m, p, q, idx = X.settled_reference(held)
        chassis = X.chassis_links(idx)
        rows = []
        for tg in targets:
            for _ in range(5):
                X._physics_step(m, list(tg))
                ang = m.GetTrueMotorAngles()
                for motor, link in LINKS.items():
                    cs = [c for c in p.getContactPoints(q, q) if {c[3], c[4]} & {idx[link]} and {c[3], c[4]} & chassis]
                    rows.append((motor, ang[motor], sum(c[9] for c in cs), min((c[8] for c in cs), default=np.nan), cs[0][5] if cs else None))
        env.close()
        for motor in LINKS:
            r = [x for x in rows[1000:] if x[0] == motor]
            a = np.array([x[1] for x in r]); f = np.array([x[2] for x in r]); d = np.array([x[3] for x in r])
            print(name, "held" if held else "ground", motor, "angle range %.2f..%.2f" % (a.min(), a.max()),
                  "forced angles p5-p95 %.2f..%.2f" % tuple(np.percentile(a[f > 1], [5, 95])) if (f > 1).any() else "",
                  "pen<-0.02mm angles %s" % (np.round(np.percentile(a[d < -2e-5], [5, 50, 95]), 2) if (d < -2e-5).any() else "-"))
            # binned: min distance by angle
            bins = np.arange(np.floor(a.min()*10)/10, a.max()+0.1, 0.1)
            out = []
            for lo in bins:
                sel = (a >= lo) & (a < lo + 0.1)
                if sel.any():
                    out.append("%.1f:%s/%.0f" % (lo, "%.3f" % (np.nanmin(d[sel]) * 1e3) if np.isfinite(d[sel]).any() else "-", f[sel].mean()))
            print("   ", " ".join(out))
