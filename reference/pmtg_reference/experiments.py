"""The reference side of each experiment of the cross-simulator suite, and
the metrics both sides are judged by.

Every function here drives pybullet's own `Minitaur` object (from
`MinitaurGymEnv`, built by `loader.make_reference`) with motor angles in the
motor convention of `minitaur-facts.md` section 4: the same numbers this
project's robot receives.
"""

from __future__ import annotations

import math

import numpy as np

from .loader import make_reference

HALF_PI = math.pi / 2


def leg_motor_angles(leg: int, swing: float, extension: float) -> tuple[float, float]:
    """This project's leg model (envs/src/minitaur/leg.rs): (swing,
    extension) of leg `leg` to its two motor angles, L then R."""
    s = min(max(swing, -(HALF_PI - 0.1)), HALF_PI - 0.1)
    e = min(max(extension, -(HALF_PI - 0.05)), HALF_PI - 0.05)
    front, back = HALF_PI - s + e, HALF_PI + s + e
    return (back, front) if leg < 2 else (front, back)


def rise_time(t, y, y0: float, y1: float) -> float:
    """10-90% rise time of `y(t)` going from `y0` to `y1` (s), linearly
    interpolated between samples; inf when it never gets there."""
    t = np.asarray(t, dtype=float)
    y = (np.asarray(y, dtype=float) - y0) / (y1 - y0)

    def crossing(level: float) -> float:
        above = np.nonzero(y >= level)[0]
        if len(above) == 0:
            return math.inf
        k = above[0]
        if k == 0:
            return float(t[0])
        return float(t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]))

    return crossing(0.9) - crossing(0.1)


def _physics_step(m, targets) -> np.ndarray:
    """One 2 ms physics step of the reference, as `Minitaur.Step` does it
    five times per control step; returns the applied torques (motor convention)."""
    m.ApplyAction(list(targets))
    m._pybullet_client.stepSimulation()
    m.ReceiveObservation()
    m._step_counter += 1
    return np.asarray(m._applied_motor_torque) * np.asarray(m._motor_direction)


def settled_reference(held: bool = False, seconds: float = 0.5):
    """The reference built (held 1 m up or on the ground) and settled for
    `seconds` at all motors pi/2, for diagnostics that read its contacts: the
    env (close it after), its `Minitaur`, the pybullet client, the robot's body
    id, and its link indices by link name."""
    env = make_reference(on_rack=held)
    m = env.minitaur
    p, q = m._pybullet_client, m.quadruped
    links = {p.getJointInfo(q, j)[12].decode(): j for j in range(p.getNumJoints(q))}
    for _ in range(round(seconds / env._time_step)):
        _physics_step(m, [HALF_PI] * 8)
    return env, m, p, q, links


def chassis_links(links) -> set:
    """The chassis' link indices (the base, -1, and the side rails)."""
    return {-1} | {j for n, j in links.items() if n.startswith("chassis")}


def reference_motor_step(motors, delta: float = 0.3, held: bool = True, before: float = 0.2, seconds: float = 0.2):
    env = make_reference(on_rack=held)
    m = env.minitaur
    dt = env._time_step
    targets = [HALF_PI] * 8
    for _ in range(round(before / dt)):
        _physics_step(m, targets)
    for i in motors:
        targets[i] += delta
    t, angles, torques = [], [], []
    for k in range(round(seconds / dt)):
        tau = _physics_step(m, targets)
        t.append((k + 1) * dt)
        angles.append(list(m.GetTrueMotorAngles()))
        torques.append(list(tau))
    env.close()
    return {"dt": dt, "motors": list(motors), "delta": delta, "held": held, "t": t, "angles": angles, "torques": torques}


def step_metrics(run) -> dict:
    """Rise time (10-90%) of the first stepped motor and the peak |torque|."""
    i = run["motors"][0]
    angles = np.asarray(run["angles"])
    y0 = HALF_PI
    y1 = HALF_PI + run["delta"]
    torques = np.abs(np.asarray(run["torques"])[:, i])
    return {"rise_s": rise_time(run["t"], angles[:, i], y0, y1), "peak_torque": float(torques.max()),
            "final_angle": float(angles[-1, i])}


def reference_stand(extension: float = 0.0, seconds: float = 3.0, **overrides):
    env = make_reference(**overrides)
    m = env.minitaur
    dt = env._time_step
    targets = []
    for leg in range(4):
        targets.extend(leg_motor_angles(leg, 0.0, extension))
    heights = []
    for k in range(round(seconds / dt)):
        _physics_step(m, targets)
        if (k + 1) % 5 == 0:
            heights.append(m.GetBasePosition()[2])
    h = m.GetBasePosition()[2]
    env.close()
    return {"extension": extension, "seconds": seconds, "height": h, "heights_every_10ms": heights}


def up_z(quaternion) -> float:
    """World z of the body's up axis for an (x, y, z, w) quaternion."""
    x, y, z, w = quaternion
    return 1.0 - 2.0 * (x * x + y * y)


def roll_pitch(quaternion) -> tuple[float, float]:
    """ZYX Euler roll and pitch (rad), as this project's IMU reports them."""
    x, y, z, w = quaternion
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return roll, pitch


FALL_UP_Z = 0.85


def reference_replay(targets_per_step, fall_height: float = 0.10, settle_seconds: float = 0.5, **overrides):
    """Replays a sequence of control-step motor targets (10 ms each) in the
    reference, after its own reset and `settle_seconds` standing at pi/2 (as
    this project's env settles before an episode). Stops at a fall (this
    project's rule: up-axis z below 0.85 or the chassis below `fall_height`)."""
    env = make_reference(**overrides)
    m = env.minitaur
    dt = env._time_step
    for _ in range(round(settle_seconds / dt)):
        _physics_step(m, [HALF_PI] * 8)
    x0 = m.GetBasePosition()[0]
    rows = []
    for step, targets in enumerate(targets_per_step, start=1):
        for _ in range(env._action_repeat):
            _physics_step(m, targets)
        pos = m.GetBasePosition()
        q = m.GetTrueBaseOrientation()
        roll, pitch = roll_pitch(q)
        fell = up_z(q) < FALL_UP_Z or pos[2] < fall_height
        rows.append({"step": step, "distance": pos[0] - x0, "y": pos[1], "z": pos[2], "roll": roll, "pitch": pitch,
                     "yaw": env._pybullet_client.getEulerFromQuaternion(q)[2], "fell": fell})
        if fell:
            break
    env.close()
    return rows


def replay_metrics(rows) -> dict:
    """Forward distance, fall, and roll/pitch standard deviations of a replay."""
    roll = np.array([r["roll"] for r in rows])
    pitch = np.array([r["pitch"] for r in rows])
    return {"distance": float(rows[-1]["distance"]), "fell": bool(rows[-1]["fell"]), "steps": len(rows),
            "roll_std": float(roll.std()), "pitch_std": float(pitch.std())}
