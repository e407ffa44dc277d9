"""A Python mirror of this project's `minitaur` env, stepping the reference
simulator (PyBullet's MinitaurGymEnv) instead of rapier.

Everything but the physics is this project's, line for line
(`envs/src/minitaur/env.rs`, `core/src/tg.rs`, `core/src/pmtg.rs`,
`core/src/rng.rs`, `envs/src/minitaur/leg.rs`): the observation (roll,
pitch, their body-frame rates, the target speed, sin and cos of the TG
phase), the action (8 leg-pose residuals and 3 TG parameter deltas, or 8 leg
poses for the reactive controller), the TG, the speed profile, the reward,
the push schedule (the same random stream, so a seed gives the same pushes),
IMU noise and latency, and the fall rule. `check_tg` holds the TG half
against a trace of this project's env to 1e-6.

A policy file written by `pmtg-ars` runs in it unchanged (`run_policy`).
"""

from __future__ import annotations

import json
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from . import experiments as X
from .loader import make_reference

TAU = 2 * math.pi
MASK = (1 << 64) - 1
FALL_UP_Z = 0.85
RATE_LIMIT = 50.0
SPEED_LIMIT = 5.0  # env.rs: the bound on measured_speed
TG_FREQUENCY_MAX = 4.0
TG_AMPLITUDE_MAX = 0.8
TG_HEIGHT_RANGE = (-0.4, 0.6)
GAITS = {
    "walk": (0.0, 0.25, 0.5, 0.75),
    "trot": (0.0, 0.5, 0.5, 0.0),
    "bound": (0.0, 0.5, 0.0, 0.5),
    "pace": (0.0, 0.0, 0.5, 0.5),
    "pronk": (0.0, 0.0, 0.0, 0.0),
}
# The env's defaults for the keys the mirror reads (envs/src/minitaur/env.rs);
# a policy file's config overrides them.
DEFAULTS = {
    "controller": "pmtg", "gait": "walk", "v_max": 0.4, "sigma_ratio": 1.0, "episode_seconds": 25.0,
    "ramp_up_start": 0.08, "ramp_up_end": 0.32, "ramp_down_start": 0.68, "ramp_down_end": 0.92,
    "pushes": True, "push_count": 4, "push_vertical_max": 60.0, "push_horizontal_max": 10.0,
    "push_duration_min": 0.05, "push_duration_max": 0.2, "physics_dt": 0.002, "control_dt": 0.01,
    "imu_noise": 0.0, "latency": 0.0, "fall_height": 0.10, "residual_limit": 0.3, "settle_seconds": 0.5,
    "tg_nominal_frequency": 2.690551, "tg_nominal_amplitude": 0.325257, "tg_nominal_height": -0.070604,
    "tg_swing_center": -0.044927, "tg_extension_amplitude": 0.27403, "tg_extension_difference": -0.08746,
    "tg_swing_fraction": 0.166293, "kp": 1.0, "kd": 0.02, "speed_observation_tau": 0.0,
    "self_contact_cost": 0.0, "speed_integral_limit": 0.0, "yaw_observation": False, "heading_cost": 0.0,
}


class Rng:
    """core/src/rng.rs: xoshiro256** seeded by SplitMix64."""

    def __init__(self, seed: int):
        sm = seed & MASK
        s = []
        for _ in range(4):
            sm = (sm + 0x9E3779B97F4A7C15) & MASK
            z = sm
            z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
            z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
            s.append(z ^ (z >> 31))
        self.s = s

    @staticmethod
    def _rotl(x: int, k: int) -> int:
        return ((x << k) | (x >> (64 - k))) & MASK

    def next_u64(self) -> int:
        s = self.s
        result = (self._rotl((s[1] * 5) & MASK, 7) * 9) & MASK
        t = (s[1] << 17) & MASK
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = self._rotl(s[3], 45)
        return result

    def uniform(self) -> float:
        return (self.next_u64() >> 11) * (1.0 / (1 << 53))

    def range(self, lo: float, hi: float) -> float:
        return lo + (hi - lo) * self.uniform()

    def normal(self) -> float:
        u1 = 1.0 - self.uniform()
        u2 = self.uniform()
        return math.sqrt(-2.0 * math.log(u1)) * math.cos(TAU * u2)


def advance_phase(phase: float, frequency: float, dt: float) -> float:
    nxt = math.fmod(phase + TAU * frequency * dt, TAU)
    if nxt < 0:
        nxt += TAU
    return 0.0 if nxt >= TAU else nxt


def warped_leg_time(phi_leg: float, beta: float) -> float:
    if phi_leg < TAU * (1.0 - beta):
        return phi_leg / (2.0 * (1.0 - beta))
    return TAU - (TAU - phi_leg) / (2.0 * beta)


def _f32(x: float) -> float:
    return float(np.float32(x))


class LegTg:
    """core/src/tg.rs `LegTg` with the env's parameter bounds."""

    def __init__(self, c: dict):
        self.cs = c["tg_swing_center"]
        self.ae = c["tg_extension_amplitude"]
        self.theta = c["tg_extension_difference"]
        self.beta = c["tg_swing_fraction"]
        self.offsets = GAITS[c["gait"]]
        # The env keeps its bounds as f32 (TG_* constants); widen as Rust does.
        # tg_amplitude_cap lowers the amplitude's top (core/src/tg.rs: min(alpha_max, alpha_cap)).
        cap = min(TG_AMPLITUDE_MAX, c.get("tg_amplitude_cap", TG_AMPLITUDE_MAX))
        self.limits = [(0.0, _f32(TG_FREQUENCY_MAX)), (0.0, _f32(cap)),
                       (_f32(TG_HEIGHT_RANGE[0]), _f32(TG_HEIGHT_RANGE[1]))]
        nominal = [c["tg_nominal_frequency"], c["tg_nominal_amplitude"], c["tg_nominal_height"]]
        self.nominal = [min(max(v, lo), hi) for v, (lo, hi) in zip(nominal, self.limits)]
        # tg_height_band narrows the height's range around the clamped nominal (core/src/tg.rs `h_band`).
        band = float(c.get("tg_height_band", 1.0))
        lo, hi = self.limits[2]
        self.limits[2] = (max(lo, self.nominal[2] - band), min(hi, self.nominal[2] + band))
        self.reset()

    def reset(self) -> None:
        self.phase = 0.0
        self.applied = list(self.nominal)

    def step(self, deltas, dt: float) -> list[float]:
        self.applied = [min(max(n + d, lo), hi) for n, d, (lo, hi) in zip(self.nominal, deltas, self.limits)]
        f, alpha, h = self.applied
        self.phase = advance_phase(self.phase, f, dt)
        out = []
        for leg in range(4):
            phi = math.fmod(self.phase + TAU * self.offsets[leg], TAU)
            t = warped_leg_time(phi, self.beta)
            out += [self.cs + alpha * math.cos(t), h + self.ae * math.sin(t) + self.theta * math.cos(t)]
        return out


def clip_pose(s: float, e: float) -> tuple[float, float]:
    return (min(max(s, -(math.pi / 2 - 0.1)), math.pi / 2 - 0.1), min(max(e, -(math.pi / 2 - 0.05)), math.pi / 2 - 0.05))


class Controller:
    """The PMTG layer or the reactive controller: action to leg poses `u`
    (clipped as the env clips them) and the motor targets."""

    def __init__(self, c: dict):
        self.pmtg = c["controller"] == "pmtg"
        self.tg = LegTg(c)
        self.dt = c["control_dt"]

    def reset(self) -> None:
        self.tg.reset()

    def control(self, action) -> tuple[list[float], list[float]]:
        action = [float(a) for a in action]
        if self.pmtg:
            u_tg = self.tg.step(action[8:11], self.dt)
            u = [a + b for a, b in zip(u_tg, action[:8])]
        else:
            u = action[:8]
        for leg in range(4):
            u[2 * leg], u[2 * leg + 1] = clip_pose(u[2 * leg], u[2 * leg + 1])
        targets = []
        for leg in range(4):
            targets += X.leg_motor_angles(leg, u[2 * leg], u[2 * leg + 1])
        return u, targets


def resolve(config: dict | None) -> dict:
    c = dict(DEFAULTS)
    c.update(config or {})
    return c


def check_tg(trace: dict) -> float:
    """The largest difference between this project's leg poses and TG
    parameters (a `pmtg-fidelity trace` JSON) and the mirror's, for the
    trace's own actions."""
    c = resolve(trace["config"])
    ctl = Controller(c)
    worst = 0.0
    for row in trace["rows"]:
        u, _ = ctl.control(row["action"])
        ref = row["u"] + [row["tg_frequency"], row["tg_amplitude"], row["tg_height"], row["tg_phase"]]
        mine = u + list(ctl.tg.applied) + [ctl.tg.phase]
        # The env reports info as f32: compare at f32 resolution.
        worst = max(worst, max(abs(_f32(a) - b) for a, b in zip(mine, ref)))
    return worst


@dataclass
class Push:
    start: float
    end: float
    force: tuple[float, float, float]


class MirrorEnv:
    """This project's `minitaur` env on the reference simulator."""

    def __init__(self, config: dict | None = None, **reference_overrides):
        self.c = resolve(config)
        c = self.c
        disturbances = ("shake_roll_torque", "shake_pitch_torque", "surge_force", "yaw_torque", "stride_asymmetry")
        shaken = [k for k in disturbances if float(c.get(k, 0.0)) != 0.0]
        if shaken:
            # A training disturbance (a torque or force on the chassis, or a
            # skew of the commanded strides, this mirror does not apply): run
            # the policy without it, as transfer.nominal does.
            raise ValueError(f"{', '.join(shaken)} != 0: the chassis shake, surge and yaw torque and the stride asymmetry are training disturbances the mirror does not apply; drop them from the config")
        self.ctl = Controller(c)
        self.v_max = c["v_max"]
        self.sigma = c["sigma_ratio"] * c["v_max"]
        self.episode = c["episode_seconds"]
        self.knots = [c["ramp_up_start"], c["ramp_up_end"], c["ramp_down_start"], c["ramp_down_end"]]
        self.max_steps = max(1, round(self.episode / c["control_dt"]))
        self.reference_overrides = reference_overrides
        self.env = None

    def target_speed(self, t: float) -> float:
        k = [f * self.episode for f in self.knots]

        def ramp(a, b):
            if b > a:
                return min(max((t - a) / (b - a), 0.0), 1.0)
            return 1.0 if t >= a else 0.0

        return self.v_max * (ramp(k[0], k[1]) - ramp(k[2], k[3]))

    def reward(self, v: float, vt: float) -> float:
        return self.v_max * math.exp(-((v - vt) ** 2) / (2 * self.sigma * self.sigma))

    def _sample_pushes(self, rng: Rng) -> None:
        c = self.c
        self.pushes = []
        if not c["pushes"]:
            return
        for _ in range(int(c["push_count"])):
            start = rng.range(0.0, self.episode)
            duration = rng.range(c["push_duration_min"], c["push_duration_max"])
            angle = rng.range(0.0, TAU)
            horizontal = rng.range(0.0, c["push_horizontal_max"])
            vertical = rng.range(-c["push_vertical_max"], c["push_vertical_max"])
            self.pushes.append(Push(start, start + duration, (horizontal * math.cos(angle), horizontal * math.sin(angle), vertical)))
        self.pushes.sort(key=lambda p: p.start)

    def _push_at(self, t: float):
        f = [0.0, 0.0, 0.0]
        for p in self.pushes:
            if p.start <= t < p.end:
                f = [a + b for a, b in zip(f, p.force)]
        return f

    def _imu(self):
        m = self.env.minitaur
        p = m._pybullet_client
        _, q = p.getBasePositionAndOrientation(m.quadruped)
        roll, pitch = X.roll_pitch(q)
        _, w = p.getBaseVelocity(m.quadruped)
        rot = np.array(p.getMatrixFromQuaternion(q)).reshape(3, 3)
        wb = rot.T @ np.array(w)
        return [roll, pitch, float(wb[0]), float(wb[1])]

    def _record_imu(self) -> None:
        cap = math.ceil(self.c["latency"] / self.c["physics_dt"]) + 2
        self.imu_history.append(self._imu())
        while len(self.imu_history) > cap:
            self.imu_history.popleft()

    def _delayed_imu(self):
        newest = self.imu_history[-1]
        lat = self.c["latency"]
        if lat <= 0:
            return newest
        lag = lat / self.c["physics_dt"]
        n = len(self.imu_history)
        back = math.floor(lag)
        frac = lag - back

        def at(k):
            return self.imu_history[n - 1 - min(k, n - 1)]

        a, b = at(back), at(back + 1)
        return [x * (1 - frac) + y * frac for x, y in zip(a, b)]

    def _observe(self, rng: Rng):
        imu = self._delayed_imu()
        obs = []
        for v in imu:
            noise = self.c["imu_noise"] * rng.normal() if self.c["imu_noise"] > 0 else 0.0
            obs.append(v + noise)
        obs.append(self.target_speed(self.time))
        low = [-math.pi, -math.pi, -RATE_LIMIT, -RATE_LIMIT, 0.0]
        high = [math.pi, math.pi, RATE_LIMIT, RATE_LIMIT, self.v_max]
        if self.ctl.pmtg:
            obs += [math.sin(self.ctl.tg.phase), math.cos(self.ctl.tg.phase)]
            low += [-1.0, -1.0]
            high += [1.0, 1.0]
        if self.c["speed_observation_tau"] > 0:
            # measured_speed: the step's forward speed, low-passed (env.rs).
            obs.append(self.speed_estimate)
            low.append(-SPEED_LIMIT)
            high.append(SPEED_LIMIT)
        if self.c["speed_integral_limit"] > 0:
            # speed_error_integral: the clamped sum of (v_T - v) dt (env.rs).
            b = self.c["speed_integral_limit"]
            obs.append(self.speed_integral)
            low.append(-b)
            high.append(b)
        if self.c["yaw_observation"]:
            # yaw: the chassis' heading about world z, undelayed (robot.rs, Robot::yaw).
            obs.append(self.heading())
            low.append(-math.pi)
            high.append(math.pi)
        return np.array([min(max(o, lo), hi) for o, lo, hi in zip(obs, low, high)], dtype=np.float32)

    def _physics_step(self, targets, push) -> None:
        m = self.env.minitaur
        if push != [0.0, 0.0, 0.0]:
            p = m._pybullet_client
            pos, _ = p.getBasePositionAndOrientation(m.quadruped)
            p.applyExternalForce(m.quadruped, -1, push, pos, p.WORLD_FRAME)
        X._physics_step(m, targets)

    def reset(self, seed: int):
        if self.env is not None:
            self.env.close()
        self.env = make_reference(**self.reference_overrides)
        rng = Rng(seed)
        self.rng = rng
        self.ctl.reset()
        self.time = 0.0
        self.steps = 0
        self.speed_estimate = 0.0
        self.speed_integral = 0.0
        self.imu_history = deque()
        for _ in range(round(self.c["settle_seconds"] / self.c["physics_dt"])):
            X._physics_step(self.env.minitaur, [math.pi / 2] * 8)
        self._record_imu()
        self._sample_pushes(rng)
        return self._observe(rng)

    def step(self, action):
        u, targets = self.ctl.control(action)
        m = self.env.minitaur
        x0 = m.GetBasePosition()[0]
        substeps = round(self.c["control_dt"] / self.c["physics_dt"])
        for k in range(substeps):
            t = self.time + k * self.c["physics_dt"]
            self._physics_step(targets, self._push_at(t))
            self._record_imu()
        self.time += self.c["control_dt"]
        self.steps += 1
        pos = m.GetBasePosition()
        speed = (pos[0] - x0) / self.c["control_dt"]
        target = self.target_speed(self.time)
        reward = self.reward(speed, target)
        if self.c["self_contact_cost"] > 0:
            # The env's training term on the reference's own link-link contacts
            # (robot-robot contact points after the step's last physics step).
            reward -= self.c["self_contact_cost"] * self.self_contact_force()
        if self.c["heading_cost"] > 0:
            # The env's training term on the chassis' heading after the step.
            reward -= self.c["heading_cost"] * abs(self.heading())
        q = m.GetTrueBaseOrientation()
        fell = X.up_z(q) < FALL_UP_Z or pos[2] < self.c["fall_height"]
        tau = self.c["speed_observation_tau"]
        if tau > 0:
            dt = self.c["control_dt"]
            self.speed_estimate += dt / (tau + dt) * (speed - self.speed_estimate)
        limit = self.c["speed_integral_limit"]
        if limit > 0:
            self.speed_integral = min(max(self.speed_integral + (target - speed) * self.c["control_dt"], -limit), limit)
        obs = self._observe(self.rng)
        info = {"forward_speed": speed, "target_speed": target, "fell": fell, "distance": pos[0],
                "yaw": self.env._pybullet_client.getEulerFromQuaternion(q)[2], "u": u}
        truncated = self.steps >= self.max_steps and not fell
        return obs, reward, fell, truncated, info

    def heading(self) -> float:
        """The chassis' x axis' angle about world z (rad, 0 facing +x)."""
        m = self.env._pybullet_client.getMatrixFromQuaternion(self.env.minitaur.GetTrueBaseOrientation())
        return math.atan2(m[3], m[0])

    def self_contact_force(self) -> float:
        """Summed normal force (N) of the robot's contacts with itself after
        the last physics step (the env info's `self_contact_force`)."""
        m = self.env.minitaur
        return float(sum(c[9] for c in m._pybullet_client.getContactPoints(m.quadruped, m.quadruped)))

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
            self.env = None


def make_policy(policy: dict):
    """`pmtg-ars`'s policy (core/src/policy.rs) from a policy file: format 1
    (linear) or 2 (`architecture` linear or `mlp:W1,W2:tanh|relu`, with `layers`)."""
    mean = np.array(policy["obs_mean"], dtype=float)
    std = np.array(policy["obs_std"], dtype=float)
    output = policy["output"]
    arch = policy.get("architecture", "linear")
    if arch == "linear":
        layers = [(np.array(policy["weights"], dtype=float), None)]
        activation = None
    else:
        layers = [(np.array(l["weights"], dtype=float), np.array(l["bias"], dtype=float)) for l in policy["layers"]]
        activation = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0)}[arch.rsplit(":", 1)[1]]

    def act(obs, low, high):
        x = (np.asarray(obs, dtype=np.float64) - mean) / std
        for k, (w, b) in enumerate(layers):
            x = w @ x if b is None else w @ x + b
            if k + 1 < len(layers):
                x = activation(x)
        z = x
        a = np.clip(z, low, high) if output == "clip" else low + (np.tanh(z) + 1) / 2 * (high - low)
        return np.clip(a.astype(np.float32), low.astype(np.float32), high.astype(np.float32))

    return act


def action_bounds(c: dict):
    r = c["residual_limit"] if c["controller"] == "pmtg" else 0.8
    low, high = [-r] * 8, [r] * 8
    if c["controller"] == "pmtg":
        low += [-TG_FREQUENCY_MAX / 2, -TG_AMPLITUDE_MAX / 2, -(TG_HEIGHT_RANGE[1] - TG_HEIGHT_RANGE[0]) / 2]
        high += [TG_FREQUENCY_MAX / 2, TG_AMPLITUDE_MAX / 2, (TG_HEIGHT_RANGE[1] - TG_HEIGHT_RANGE[0]) / 2]
    return np.array(low, dtype=np.float32), np.array(high, dtype=np.float32)


def run_policy(path: str, seed: int, pushes: bool = True, on_step=None, **reference_overrides) -> dict:
    """One episode of a `pmtg-ars` policy file in the mirror: return, steps,
    fell, mean |v - v_T| (the success bar's metric), distance, final yaw.
    `on_step(env, info)`, if given, is called after the reset (`info` None)
    and after every step, for diagnostics that record more of the episode."""
    with open(path) as f:
        policy = json.load(f)
    config = dict(policy["config"])
    config["pushes"] = pushes
    env = MirrorEnv(config, **reference_overrides)
    act = make_policy(policy)
    low, high = action_bounds(env.c)
    obs = env.reset(seed)
    if on_step:
        on_step(env, None)
    x0 = env.env.minitaur.GetBasePosition()[0]
    ret, errs, info = 0.0, [], {}
    while True:
        obs, r, term, trunc, info = env.step(act(obs, low, high))
        if on_step:
            on_step(env, info)
        ret += r
        errs.append(abs(info["forward_speed"] - info["target_speed"]))
        if term or trunc:
            break
    env.close()
    return {"return": ret, "steps": len(errs), "fell": bool(info["fell"]), "speed_error": float(np.mean(errs)),
            "distance": info["distance"] - x0, "yaw": info["yaw"]}


def check_pushes(trace: dict) -> float:
    """The largest difference between the push force magnitude this
    project's env reported each control step (its last physics step's push)
    and the mirror's schedule drawn from the same seed."""
    c = resolve(trace["config"])
    env = MirrorEnv(c)
    env._sample_pushes(Rng(trace["seed"]))
    worst = 0.0
    dt, n = c["physics_dt"], round(c["control_dt"] / c["physics_dt"])
    for k, row in enumerate(trace["rows"]):
        t = k * c["control_dt"] + (n - 1) * dt
        f = math.sqrt(sum(v * v for v in env._push_at(t)))
        worst = max(worst, abs(_f32(f) - row["push_force"]))
    return worst
