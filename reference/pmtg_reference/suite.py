"""The cross-simulator suite: each check runs the same inputs in this
project's Minitaur (`pmtg-fidelity`) and in the reference (PyBullet's
MinitaurGymEnv), and holds the two against the tolerance of issue 10.

    python -m pmtg_reference.suite [--json out.json] [--markdown out.md] [--set KEY=VALUE ...]

prints every check with both figures (`--set` runs this project's side with
a model key changed, e.g. `--set solver_iterations=3`, to see what a model
change does to the whole suite); `reference/tests/test_cross_sim.py`
asserts them. Tolerances live here, once.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from . import experiments as X
from . import ours

REPO = Path(__file__).resolve().parents[2]
# Open-loop TGs replayed in both. The session-2 TGs (optimised on the
# pre-suite model) are frozen copies so that these checks do not move when
# docs/results is re-run; the current ones are docs/results/tg-*/tg.toml
# (optimised on the matched model: the walk in session 5 over 25 s episodes,
# the fast walk and the bound in session 3).
TG_FILES = {
    "walk-s2": REPO / "reference/tgs/walk-session2.toml",
    "fast-s2": REPO / "reference/tgs/fast-session2.toml",
    "bound-s2": REPO / "reference/tgs/bound-session2.toml",
    "walk": REPO / "docs/results/tg-walk/tg.toml",
    "fast": REPO / "docs/results/tg-fast/tg.toml",
    "bound": REPO / "docs/results/tg-bound/tg.toml",
}
# Motor steps: (name, motors, chassis held). Motor 1 (front-left R) carries
# the reference's rotor-inertia quirk.
STEPS = [("one motor (front-left L)", [0], True), ("one motor (front-left R, quirk rotor)", [1], True),
         ("one leg's extension (front-left)", [0, 1], True)]
# Standing: every leg at this extension (0: all motors pi/2; the default
# walking height h0 of the walk TG).
STANDS = [("all motors pi/2", 0.0), ("default walking height", -0.070604)]

RISE_TOLERANCE_S = 0.003
PEAK_TORQUE_TOLERANCE = 0.05
HEIGHT_TOLERANCE_M = 0.0015
DISTANCE_TOLERANCE = (0.15, 0.3)  # relative, plus absolute metres
STD_TOLERANCE = 0.30


@dataclass
class Check:
    """One compared figure."""

    group: str
    case: str
    metric: str
    ours: float
    reference: float
    tolerance: str
    passed: bool

    def row(self) -> str:
        mark = "pass" if self.passed else "FAIL"
        return f"| {self.group} | {self.case} | {self.metric} | {_fmt(self.ours)} | {_fmt(self.reference)} | {self.tolerance} | {mark} |"


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "fell" if v else "no fall"
    if abs(v) < 0.01:
        return f"{v:.5f}"
    return f"{v:.4g}"


def motor_step_checks(name, motors, held) -> list[Check]:
    a = X.step_metrics(ours.motor_step(motors, held=held))
    b = X.step_metrics(X.reference_motor_step(motors, held=held))
    return [
        Check("motor step 0.3 rad", name, "10-90% rise (ms)", a["rise_s"] * 1e3, b["rise_s"] * 1e3, "+-3 ms",
              abs(a["rise_s"] - b["rise_s"]) <= RISE_TOLERANCE_S),
        Check("motor step 0.3 rad", name, "peak torque (N m)", a["peak_torque"], b["peak_torque"], "+-5%",
              abs(a["peak_torque"] - b["peak_torque"]) <= PEAK_TORQUE_TOLERANCE * b["peak_torque"]),
    ]


def stand_checks(name, extension) -> list[Check]:
    a = ours.stand(extension)["height"]
    b = X.reference_stand(extension)["height"]
    return [Check("standing height", name, "chassis height (m)", a, b, "+-1.5 mm", abs(a - b) <= HEIGHT_TOLERANCE_M)]


def replay(name: str) -> tuple[dict, dict, dict]:
    """This project's open-loop trace of TG `name` (25 s, no pushes) and its
    commanded motor angles replayed in the reference."""
    t = ours.trace(config_file=TG_FILES[name], config={"pushes": False})
    rows = X.reference_replay([r["targets"] for r in t["rows"]])
    return t, ours.trace_metrics(t), X.replay_metrics(rows)


def replay_checks(name: str) -> list[Check]:
    _, a, b = replay(name)
    rel, absolute = DISTANCE_TOLERANCE
    case = f"{name} TG, open loop, 25 s"
    return [
        Check("TG replay", case, "fall", a["fell"], b["fell"], "same", a["fell"] == b["fell"]),
        Check("TG replay", case, "forward distance (m)", a["distance"], b["distance"], "+-15% +0.3 m",
              abs(a["distance"] - b["distance"]) <= rel * abs(b["distance"]) + absolute),
        Check("TG replay", case, "roll std (rad)", a["roll_std"], b["roll_std"], "+-30%",
              abs(a["roll_std"] - b["roll_std"]) <= STD_TOLERANCE * b["roll_std"]),
        Check("TG replay", case, "pitch std (rad)", a["pitch_std"], b["pitch_std"], "+-30%",
              abs(a["pitch_std"] - b["pitch_std"]) <= STD_TOLERANCE * b["pitch_std"]),
    ]


def mirror_checks() -> list[Check]:
    from . import mirror

    checks = []
    for name in TG_FILES:
        t = ours.trace(config_file=TG_FILES[name], config={"episode_seconds": 5.0}, random_actions=11)
        worst = mirror.check_tg(t)
        checks.append(Check("mirror", f"{name} TG, seeded random actions, 5 s", "max abs TG output difference", worst, 0.0,
                            "<= 1e-6", worst <= 1e-6))
    t = ours.trace(config_file=TG_FILES["walk"], config={"episode_seconds": 5.0, "tg_amplitude_cap": 0.55},
                   random_actions=11)
    worst = mirror.check_tg(t)
    checks.append(Check("mirror", "walk TG, amplitude cap 0.55, seeded random actions, 5 s", "max abs TG output difference",
                        worst, 0.0, "<= 1e-6", worst <= 1e-6))
    t = ours.trace(config={"push_count": 20, "episode_seconds": 10.0}, seed=1000003)
    worst = mirror.check_pushes(t)
    checks.append(Check("mirror", "push schedule, seed 1000003, 20 pushes", "max abs push force difference (N)", worst, 0.0,
                        "<= 1e-6", worst <= 1e-6))
    return checks


def all_checks(progress=print) -> list[Check]:
    out = []
    for name, motors, held in STEPS:
        out += motor_step_checks(name, motors, held)
        progress(f"  motor step: {name}")
    for name, ext in STANDS:
        out += stand_checks(name, ext)
        progress(f"  stand: {name}")
    for name in TG_FILES:
        out += replay_checks(name)
        progress(f"  TG replay: {name}")
    out += mirror_checks()
    progress("  mirror")
    return out


def markdown(checks) -> str:
    lines = ["| group | case | metric | here | reference | tolerance | |", "|---|---|---|---|---|---|---|"]
    lines += [c.row() for c in checks]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--markdown", type=Path)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config key for this project's side of every check (repeatable)")
    a = ap.parse_args(argv)
    for kv in a.set:
        key, eq, value = kv.partition("=")
        if not eq or not key:
            ap.error(f"--set {kv!r}: expected KEY=VALUE")
        ours.MODEL_OVERRIDES[key] = value
    if ours.MODEL_OVERRIDES:
        print(f"this project's side with {ours.MODEL_OVERRIDES}", file=sys.stderr, flush=True)
    t0 = time.time()
    checks = all_checks(progress=lambda s: print(s, file=sys.stderr, flush=True))
    md = markdown(checks)
    print(md)
    passed = sum(c.passed for c in checks)
    print(f"\n{passed} of {len(checks)} checks within tolerance ({time.time() - t0:.0f} s)")
    if a.json:
        a.json.write_text(json.dumps([asdict(c) for c in checks], indent=1))
    if a.markdown:
        a.markdown.write_text(md + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
