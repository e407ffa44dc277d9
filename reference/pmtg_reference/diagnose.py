"""The measurements behind docs/fidelity.md's "what still differs, and why":

    python -m pmtg_reference.diagnose contacts      # link-link contact forces, both simulators
    python -m pmtg_reference.diagnose toggles       # the reference with its features switched off
    python -m pmtg_reference.diagnose spread        # the reference's own spread under tiny perturbations
    python -m pmtg_reference.diagnose bound-trace   # where the bound parts, every 50 ms
    python -m pmtg_reference.diagnose sweep KEY=V1,V2,...   # this project's replays over one config key
"""

from __future__ import annotations

import sys

import numpy as np

from . import experiments as X
from . import ours, suite


def _reference_variant(self_collision=True, feet=None):
    def make(**kw):
        env = X.make_reference(self_collision=self_collision, **kw)
        if feet:
            m = env.minitaur
            p = m._pybullet_client
            for j in range(p.getNumJoints(m.quadruped)):
                if "lower_leg" in p.getJointInfo(m.quadruped, j)[12].decode():
                    p.changeDynamics(m.quadruped, j, contactStiffness=feet[0], contactDamping=feet[1])
        return env
    return make


def _replay_with(make, targets, **kw):
    orig = X.make_reference
    X.make_reference = make
    try:
        return X.reference_replay(targets, **kw)
    finally:
        X.make_reference = orig


def contacts(steps: int = 1500) -> None:
    t = ours.trace(config={"pushes": False})
    f = np.array([r["self_contact_force"] for r in t["rows"][:steps]])
    print(f"here: link-link contact force per control step: median {np.median(f):.0f} N, p95 {np.percentile(f, 95):.0f}, "
          f"mean {f.mean():.0f}, max {f.max():.0f}")
    env = X.make_reference()
    m = env.minitaur
    p, q = m._pybullet_client, m.quadruped
    names = {-1: "base", **{j: p.getJointInfo(q, j)[12].decode() for j in range(p.getNumJoints(q))}}
    for _ in range(round(0.5 / env._time_step)):
        X._physics_step(m, [X.HALF_PI] * 8)
    sums, pairs, pen = [], {}, []
    for row in t["rows"][:steps]:
        n = 0.0
        for _ in range(env._action_repeat):
            X._physics_step(m, row["targets"])
        for c in p.getContactPoints(q, q):
            n += c[9]
            key = (names[c[3]], names[c[4]])
            pairs[key] = pairs.get(key, 0.0) + c[9]
            if c[9] > 100:
                pen.append(-c[8] * 1000)
        sums.append(n)
    s = np.array(sums)
    print(f"reference: median {np.median(s):.0f} N, p95 {np.percentile(s, 95):.0f}, mean {s.mean():.0f}, max {s.max():.0f}; "
          f"penetration at contacts over 100 N: {np.percentile(pen, 5):.2f}-{np.percentile(pen, 95):.2f} mm")
    for k, v in sorted(pairs.items(), key=lambda kv: -kv[1])[:4]:
        print(f"  {k[0]} / {k[1]}: {v / steps:.1f} N per control step")


def toggles() -> None:
    for name in suite.TG_FILES:
        t, a, _ = suite.replay(name)
        targets = [r["targets"] for r in t["rows"]]
        print(f"{name}: here {a['distance']:.2f} m, roll std {a['roll_std']:.3f}")
        for label, sc, feet in [("as shipped", True, None), ("self-collision off", False, None),
                                ("feet stiff 1e6/1e3", True, (1e6, 1e3)), ("feet 1e4/100", True, (1e4, 100))]:
            m = X.replay_metrics(_replay_with(_reference_variant(sc, feet), targets))
            print(f"  reference, {label}: {m['distance']:.2f} m, roll std {m['roll_std']:.3f}, pitch std {m['pitch_std']:.3f}")


def spread() -> None:
    for name in suite.TG_FILES:
        t, _, _ = suite.replay(name)
        targets = np.array([r["targets"] for r in t["rows"]])
        out = []
        for k, (settle, eps) in enumerate([(0.5, 0), (0.52, 0), (0.5, 1e-4), (0.48, 1e-4)]):
            noisy = targets + eps * np.random.default_rng(k).standard_normal(targets.shape)
            rows = X.reference_replay(noisy.tolist(), settle_seconds=settle)
            out.append(f"{rows[-1]['distance']:.2f} m (yaw {rows[-1]['yaw']:.2f})")
        print(f"{name}: settle 0.5 / 0.52 s, then 1e-4 rad noise with 0.5 / 0.48 s: " + ", ".join(out))


def bound_trace() -> None:
    t = ours.trace(config_file=suite.TG_FILES["bound"], config={"pushes": False})
    rows = t["rows"]
    env = X.make_reference()
    m = env.minitaur
    for _ in range(round(0.5 / env._time_step)):
        X._physics_step(m, [X.HALF_PI] * 8)
    for k, row in enumerate(rows[:120]):
        for _ in range(env._action_repeat):
            X._physics_step(m, row["targets"])
        if k % 5 == 4:
            pos = m.GetBasePosition()
            _, pitch = X.roll_pitch(m.GetTrueBaseOrientation())
            ang = m.GetTrueMotorAngles()
            print(f"t={(k + 1) * 0.01:.2f} target0 {row['targets'][0]:.3f} | here: motor0 {row['motor_angles'][0]:.3f} "
                  f"z {row['body_height']:.4f} pitch {row['obs'][1]:+.3f} | reference: motor0 {ang[0]:.3f} z {pos[2]:.4f} "
                  f"pitch {pitch:+.3f}")


def sweep(arg: str) -> None:
    key, _, values = arg.partition("=")
    for v in values.split(","):
        cfg = {key: float(v) if v.replace(".", "").isdigit() else v, "pushes": False}
        line = []
        for name in suite.TG_FILES:
            t = ours.trace(config_file=suite.TG_FILES[name], config=cfg)
            a = ours.trace_metrics(t)
            line.append(f"{name} {a['distance']:.2f} m (roll std {a['roll_std']:.3f})")
        print(f"{key}={v}: " + ", ".join(line))


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    what = argv[0] if argv else "contacts"
    {"contacts": contacts, "toggles": toggles, "spread": spread, "bound-trace": bound_trace}.get(
        what, lambda: sweep(argv[1]) if what == "sweep" else print(__doc__))()
    return 0


if __name__ == "__main__":
    sys.exit(main())
