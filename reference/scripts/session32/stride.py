# Session 32 diagnostic (docs/fidelity.md): what the env's `stride_asymmetry` key does to the slow walk's TG
# (reference/tgs/walk-session2.toml) open loop here, on the default model and on the slow-walk recipe's rail model
# (docs/results/reproduce.sh's FIX, BUL, STEP), no pushes, zero action: the yaw after 10 s and 25 s, the distance along
# world x and whether it fell, per k. steer.py (session 29) does the same skew on recorded motor targets in both
# simulators; this runs the key itself, through the env.
#   cd reference && PMTG_FIDELITY_BIN=../target/release/pmtg-fidelity PYTHONPATH=. ../.venv-ref/bin/python scripts/session32/stride.py
from pmtg_reference import ours
from pmtg_reference.suite import TG_FILES

RECIPE = {"contact_recycling": False, "rail_clearance": 0.000038, "rail_manifold": "bullet",
          "rail_stick_trigger": "stale", "rail_stale_test": "in_step"}
KS = (-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3)


def main():
    for label, model in (("default model", {}), ("recipe model", RECIPE)):
        print(f"walk-s2, {label}: k | yaw at 10 s, at 25 s (rad) | distance (m) | fell")
        for k in KS:
            rows = ours.trace(config_file=TG_FILES["walk-s2"], config={"pushes": False, "stride_asymmetry": k, **model})["rows"]
            print(f"  {k:+.1f} | {rows[999]['yaw']:+.2f} {rows[-1]['yaw']:+.2f} | {rows[-1]['distance']:5.2f} | {rows[-1]['fell']}")


if __name__ == "__main__":
    main()
