//! The `minitaur` environment: speed-controlled locomotion (the paper's
//! section 4, "Training").
//!
//! Each control step (10 ms by default) the policy's action becomes leg poses
//! `u` (swing, extension per leg), converted to motor angles that the motors
//! track for `control_dt / physics_dt` physics steps.
//!
//! * `pmtg`: action `[swing_0, extension_0, .., swing_3, extension_3,
//!   tg_frequency_delta, tg_amplitude_delta, tg_height_delta]`, `u = u_tg + u_fb`;
//!   the TG runs at the nominal `tg_nominal_*` parameters plus the deltas, so
//!   a zero action is the open-loop gait;
//!   observation `[roll, pitch, roll_rate, pitch_rate, target_speed, sin phi, cos phi]`.
//! * `reactive`: action the 8 leg-pose values around the neutral stance
//!   (`u = u_fb`); observation the first five of the above.
//!
//! With `speed_observation_tau` > 0 either observation ends in one more
//! element, `measured_speed`: the reward's forward speed `v` through a
//! first-order low-pass, `s += dt / (tau + dt) (v - s)` once per control
//! step, 0 at reset. The paper's policy sees no speed (0, the default), so its
//! speed is open loop: whatever the gait gives in the simulator at hand.
//! With `speed_integral_limit` > 0 it ends (after `measured_speed`, if that
//! is on) in `speed_error_integral`: `I += (v_T - v) control_dt` once per
//! control step, clamped to the limit, 0 at reset (how far, in m, the robot
//! is behind the target's distance): a linear policy on it and the speeds is
//! a PI speed controller. With `yaw_observation` the observation ends (after
//! all of those) in `yaw`, the chassis' heading about world z (rad, 0 facing
//! +x), undelayed and noise-free.
//!
//! Target speed: 0 until `ramp_up_start`, linear to `v_max` at `ramp_up_end`,
//! held until `ramp_down_start`, linear to 0 at `ramp_down_end`, then 0 (the
//! knots are fractions of the episode). Reward per control step:
//! `v_max exp(-(v - v_T)^2 / (2 sigma^2))`, `sigma = sigma_ratio v_max`, with
//! `v` the chassis' displacement along the world x axis (the initial heading,
//! as the reference env's base displacement) over the step divided by the
//! step: walking off at an angle or in a circle does not count as forward.
//! With `self_contact_cost` > 0 (a training term, not the paper's) the step's
//! reward also loses that much per newton of the info's `self_contact_force`;
//! with `heading_cost` > 0 (another) that much per radian of the info's `|yaw|`.
//! Random pushes (force on the chassis, vertical up to
//! `push_vertical_max`, horizontal up to `push_horizontal_max` in a random
//! direction) start at seeded random times with seeded random durations.
//! Terminated when the robot falls (the chassis' up axis has world z below
//! 0.85, i.e. tilted past 31.8 degrees, or the chassis is below
//! `fall_height`) or the physics state stops being finite; truncated at
//! `episode_seconds`.

use std::collections::VecDeque;

use pmtg_core::config::Config;
use pmtg_core::env::{Env, Transition};
use pmtg_core::error::EnvError;
use pmtg_core::pmtg::PmtgLayer;
use pmtg_core::render::{Camera, Projection, Scene, Shape};
use pmtg_core::rng::Rng;
use pmtg_core::snapshot::{Reader, Writer, bad};
use pmtg_core::spec::{EnvSpec, TensorSpec};
use pmtg_core::tg::{self, LegTg, LegTgConstants, LegTgParams, TrajectoryGenerator};

use super::info::{self, Moment, StepRecord};
use super::leg;
use super::robot::{RenderParts, Robot, RobotConfig};
use super::settings::Settings;
use super::task::{Push, SURGE_AXIS, Tone, push_at, sample_shake, shake_at, surge_at};

pub use super::info::INFO_KEYS;
pub use super::randomize::{RANDOMIZABLE, RandomKey, Randomized, randomization, randomize_overrides};
pub use super::schema::MinitaurKind;
pub use super::settings::robot_config;
pub use super::task::Task;

/// Env id.
pub const ID: &str = "minitaur";
/// Tilt threshold: fallen when the chassis up axis' world z is below this.
pub const FALL_UP_Z: f64 = 0.85;
/// Bounds of the TG parameters the policy sets.
pub const TG_FREQUENCY_MAX: f32 = 4.0;
/// Largest TG swing amplitude (rad).
pub const TG_AMPLITUDE_MAX: f32 = 0.8;
/// TG walking height range (rad of extension).
pub const TG_HEIGHT_RANGE: (f32, f32) = (-0.4, 0.6);
/// Bound of the reactive controller's leg-pose actions (rad).
pub const REACTIVE_LIMIT: f32 = 0.8;
/// Observation bound on the IMU rates (rad/s); readings are clamped to it.
pub const RATE_LIMIT: f32 = 50.0;
/// Observation bound on `measured_speed` (m/s); the estimate is clamped to it.
pub const SPEED_LIMIT: f32 = 5.0;

/// The values of one episode for the keys that may be randomised.
#[derive(Debug, Clone, Copy, PartialEq)]
struct EpisodeParams {
    latency: f64,
    imu_noise: f64,
    /// Roll and pitch shake torque RMS (N m), surge force RMS (N).
    shake: [f64; 3],
    /// Constant yaw torque (N m, chassis z axis).
    yaw_torque: f64,
    /// Left legs' swing times `1 + k`, right legs' times `1 - k`.
    stride_asymmetry: f64,
}

/// One Minitaur.
#[derive(Debug)]
pub struct Minitaur {
    spec: EnvSpec,
    s: Settings,
    layer: PmtgLayer<LegTg>,
    robot: Robot,
    pushes: Vec<Push>,
    /// This episode's chassis shake and surge tones (none unless `shake` has an RMS > 0).
    shake: Vec<Tone>,
    /// This episode's latency, IMU noise and shake (randomised or the config's).
    ep: EpisodeParams,
    /// This episode's randomised values, in [`Settings::randomize`] order.
    drawn: Vec<f64>,
    /// IMU readings of the last physics steps, newest last (for latency).
    imu_history: VecDeque<[f64; 4]>,
    /// The session's `v_max`: the observation spec's bound on the target
    /// speed, which a per-episode `v_max` may not exceed.
    v_max_bound: f64,
    /// The low-passed forward speed (m/s) `measured_speed` observes.
    speed_estimate: f64,
    /// The clamped integral (m) of the speed error `speed_error_integral` observes.
    speed_integral: f64,
    time: f64,
    steps: u32,
    max_steps: u32,
    last_obs: Vec<f32>,
}

/// Everything a Minitaur is made of but its physics world: the typed
/// settings, the PMTG layer and the spec, from a resolved config.
struct Plan {
    s: Settings,
    layer: PmtgLayer<LegTg>,
    spec: EnvSpec,
    max_steps: u32,
}

impl Minitaur {
    /// A Minitaur for a resolved config.
    pub fn new(c: &Config) -> Result<Self, EnvError> {
        let Plan { s, layer, spec, max_steps } = Self::plan(c)?;
        let obs_dim = spec.observation.dim();
        let ep = EpisodeParams {
            latency: s.latency,
            imu_noise: s.imu_noise,
            shake: s.shake,
            yaw_torque: s.yaw_torque,
            stride_asymmetry: s.stride_asymmetry,
        };
        let v_max_bound = s.task.v_max;
        Ok(Self {
            spec,
            robot: Robot::new(s.robot),
            s,
            layer,
            pushes: Vec::new(),
            shake: Vec::new(),
            ep,
            drawn: Vec::new(),
            imu_history: VecDeque::new(),
            v_max_bound,
            speed_estimate: 0.0,
            speed_integral: 0.0,
            time: 0.0,
            steps: 0,
            max_steps,
            last_obs: vec![0.0; obs_dim],
        })
    }

    /// The spec for a resolved config, without building a physics world.
    pub fn spec_of(c: &Config) -> Result<EnvSpec, EnvError> {
        Self::plan(c).map(|p| p.spec)
    }

    fn plan(c: &Config) -> Result<Plan, EnvError> {
        let s = Settings::from_config(c)?;
        let (pmtg, v_max, control_dt, max_steps) = (s.pmtg, s.task.v_max, s.control_dt, s.max_steps());
        let constants = LegTgConstants {
            swing_center: c.number("tg_swing_center"),
            extension_amplitude: c.number("tg_extension_amplitude"),
            extension_difference: c.number("tg_extension_difference"),
            swing_fraction: c.number("tg_swing_fraction"),
        };
        let gait = tg::gait(c.choice("gait")).expect("schema lists known gaits");
        let nominal =
            [c.number("tg_nominal_frequency"), c.number("tg_nominal_amplitude"), c.number("tg_nominal_height")];
        let params = LegTgParams {
            nominal,
            f_max: TG_FREQUENCY_MAX,
            alpha_max: TG_AMPLITUDE_MAX,
            h_range: TG_HEIGHT_RANGE,
            alpha_cap: c.number("tg_amplitude_cap") as f32,
            h_band: c.number("tg_height_band"),
        };
        let layer = PmtgLayer::new(LegTg::new(constants, gait, params));

        let imu = [
            ("roll", -std::f32::consts::PI, std::f32::consts::PI),
            ("pitch", -std::f32::consts::PI, std::f32::consts::PI),
            ("roll_rate", -RATE_LIMIT, RATE_LIMIT),
            ("pitch_rate", -RATE_LIMIT, RATE_LIMIT),
            ("target_speed", 0.0, v_max as f32),
        ];
        let mut observation = TensorSpec::from_elements("observation", &imu);
        let pose_names: Vec<(String, String)> =
            (0..4).map(|l| (format!("swing_{l}"), format!("extension_{l}"))).collect();
        let limit = if pmtg { c.number("residual_limit") as f32 } else { REACTIVE_LIMIT };
        let mut elements = Vec::new();
        for (sw, ex) in &pose_names {
            elements.push((sw.as_str(), -limit, limit));
            elements.push((ex.as_str(), -limit, limit));
        }
        let legs = TensorSpec::from_elements("action", &elements);
        let action = if pmtg {
            observation.extend(&PmtgLayer::<LegTg>::observation_extension());
            layer.action_spec(&legs)
        } else {
            legs
        };
        if s.speed_tau > 0.0 {
            observation.extend(&TensorSpec::from_elements("speed", &[("measured_speed", -SPEED_LIMIT, SPEED_LIMIT)]));
        }
        if s.speed_integral_limit > 0.0 {
            let b = s.speed_integral_limit as f32;
            observation.extend(&TensorSpec::from_elements("speed_integral", &[("speed_error_integral", -b, b)]));
        }
        if s.yaw_observation {
            let pi = std::f32::consts::PI;
            observation.extend(&TensorSpec::from_elements("heading", &[("yaw", -pi, pi)]));
        }
        let info_keys = info::info_keys(s.poses, &s.randomize);
        let spec = EnvSpec { observation, action, info_keys, max_episode_steps: max_steps, control_dt };
        Ok(Plan { s, layer, spec, max_steps })
    }

    /// The simulated robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The task: speed profile, reward, pushes.
    pub fn task(&self) -> &Task {
        &self.s.task
    }

    /// The IMU reading `latency` seconds ago, linearly interpolated between physics steps.
    fn delayed_imu(&self) -> [f64; 4] {
        let newest = *self.imu_history.back().expect("history is never empty after reset");
        if self.ep.latency <= 0.0 {
            return newest;
        }
        let lag = self.ep.latency / self.s.robot.physics_dt;
        let n = self.imu_history.len();
        let back = lag.floor() as usize;
        let frac = lag - lag.floor();
        let at = |k: usize| self.imu_history[n - 1 - k.min(n - 1)];
        let (a, b) = (at(back), at(back + 1));
        std::array::from_fn(|i| a[i] * (1.0 - frac) + b[i] * frac)
    }

    fn record_imu(&mut self) {
        let cap = (self.ep.latency / self.s.robot.physics_dt).ceil() as usize + 2;
        self.imu_history.push_back(self.robot.imu());
        while self.imu_history.len() > cap {
            self.imu_history.pop_front();
        }
    }

    fn observe(&mut self, rng: &mut Rng, obs: &mut [f32]) {
        let imu = self.delayed_imu();
        for (o, v) in obs.iter_mut().zip(imu) {
            let noise = if self.ep.imu_noise > 0.0 { self.ep.imu_noise * rng.normal() } else { 0.0 };
            *o = (v + noise) as f32;
        }
        obs[4] = self.s.task.target_speed(self.time) as f32;
        if self.s.pmtg {
            self.layer.write_phase(&mut obs[5..7]);
        }
        let mut tail = obs.len();
        if self.s.yaw_observation {
            tail -= 1;
            obs[tail] = self.robot.yaw() as f32;
        }
        if self.s.speed_integral_limit > 0.0 {
            tail -= 1;
            obs[tail] = self.speed_integral as f32;
        }
        if self.s.speed_tau > 0.0 {
            obs[tail - 1] = self.speed_estimate as f32;
        }
        self.spec.observation.clamp(obs);
        self.last_obs.copy_from_slice(obs);
    }

    fn write_info(&self, info: &mut [f32], r: &StepRecord) {
        let at = Moment {
            target_speed: self.s.task.target_speed(self.time),
            tg_phase: self.layer.tg().phase(),
            drawn: &self.drawn,
            poses: self.s.poses,
        };
        info::write(info, &self.robot, r, &at);
    }

    /// Draws this episode's randomised values (one uniform draw per
    /// randomised key, in [`RANDOMIZABLE`] order, before the pushes) and
    /// returns the robot settings for the episode.
    fn sample_episode(&mut self, rng: &mut Rng) -> RobotConfig {
        self.drawn = self.s.randomize.iter().map(|r| rng.range(r.low, r.high)).collect();
        let (robot, ep) = self.episode_settings(&self.drawn);
        self.ep = ep;
        robot
    }

    /// The robot settings and episode values for drawn values `drawn` (in
    /// [`Settings::randomize`] order).
    fn episode_settings(&self, drawn: &[f64]) -> (RobotConfig, EpisodeParams) {
        let mut robot = self.s.robot;
        let mut ep = EpisodeParams {
            latency: self.s.latency,
            imu_noise: self.s.imu_noise,
            shake: self.s.shake,
            yaw_torque: self.s.yaw_torque,
            stride_asymmetry: self.s.stride_asymmetry,
        };
        for (r, &v) in self.s.randomize.iter().zip(drawn) {
            match r.key {
                RandomKey::Friction => robot.friction = v,
                RandomKey::MassScale => robot.mass_scale = v,
                RandomKey::MotorStrength => robot.motor.strength = v,
                RandomKey::Latency => ep.latency = v,
                RandomKey::ImuNoise => ep.imu_noise = v,
                RandomKey::GroundContactFrequency => robot.model.ground_contact_frequency = v,
                RandomKey::SelfContactFrequency => robot.model.self_contact_frequency = v,
                RandomKey::ShakeRollTorque => ep.shake[0] = v,
                RandomKey::ShakePitchTorque => ep.shake[1] = v,
                RandomKey::SurgeForce => ep.shake[SURGE_AXIS] = v,
                RandomKey::RailClearance => robot.model.rail_clearance = v,
                RandomKey::LinkFriction => robot.model.link_friction = v,
                RandomKey::RailStick => robot.model.rail_stick = v,
                RandomKey::RailBrakeTorque => robot.model.rail_brake_torque = v,
                RandomKey::RailStaleDepth => robot.model.rail_stale_depth = v,
                RandomKey::RailStaleLead => robot.model.rail_stale_lead = v,
                RandomKey::YawTorque => ep.yaw_torque = v,
                RandomKey::StrideAsymmetry => ep.stride_asymmetry = v,
            }
        }
        (robot, ep)
    }
}

/// Metres of push arrow per newton.
const ARROW_PER_NEWTON: f64 = 0.005;

/// A frame of the robot: a camera that follows the chassis from the right
/// and a little behind, a checkerboard of 0.25 m tiles, the chassis (body
/// and side rails), per leg its motor drum, upper links, lower links and
/// feet, and the push arrow (pointing at the chassis centre) while one acts.
pub fn scene(parts: &RenderParts, push: [f64; 3]) -> Scene {
    use pmtg_core::render::rotate;
    let (c, q) = parts.chassis;
    let target = [c[0], c[1], 0.12];
    let camera = Camera {
        eye: [target[0] - 0.45, target[1] - 1.05, target[2] + 0.38],
        target,
        up: [0.0, 0.0, 1.0],
        projection: Projection::Perspective { fov_y_deg: 40.0 },
    };
    let mut s = Scene::new(camera, [205, 222, 240]);
    s.add(
        Shape::Checker { center: [c[0], c[1]], z: 0.0, tile: 0.25, tiles_each_way: 12, other: [185, 190, 195] },
        [238, 238, 238],
    );
    let at = |local: [f64; 3]| {
        let r = rotate(q, local);
        [c[0] + r[0], c[1] + r[1], c[2] + r[2]]
    };
    s.add(Shape::Box { center: c, rotation: q, half: [0.15, 0.05, 0.035] }, [70, 72, 82]);
    for side in [1.0, -1.0] {
        for (y, z) in [(0.065, -0.003), (0.135, 0.003)] {
            s.add(
                Shape::Box { center: at([0.0, side * y, z]), rotation: q, half: [0.17, 0.005, 0.02] },
                [150, 152, 160],
            );
        }
    }
    for l in 0..4 {
        let (a, b) = (parts.hips[2 * l], parts.hips[2 * l + 1]);
        let axis = rotate(q, [0.0, 1.0, 0.0]);
        let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, (a[2] + b[2]) / 2.0];
        let end = |k: f64| [mid[0] + k * axis[0], mid[1] + k * axis[1], mid[2] + k * axis[2]];
        s.add(Shape::Cylinder { a: end(-0.022), b: end(0.022), radius: 0.038 }, [45, 45, 50]);
    }
    for i in 0..8 {
        let (hip, knee, foot) = (parts.hips[i], parts.knees[i], parts.feet[i]);
        s.add(Shape::Cylinder { a: hip, b: knee, radius: 0.008 }, [205, 80, 45]);
        s.add(Shape::Sphere { center: knee, radius: 0.009 }, [205, 80, 45]);
        s.add(Shape::Cylinder { a: knee, b: foot, radius: 0.0065 }, [60, 115, 195]);
        s.add(Shape::Sphere { center: foot, radius: 0.0095 }, [25, 25, 30]);
    }
    let len = (push[0] * push[0] + push[1] * push[1] + push[2] * push[2]).sqrt();
    if len > 0.0 {
        let k = ARROW_PER_NEWTON.max(0.06 / len);
        let from = [c[0] - k * push[0], c[1] - k * push[1], c[2] - k * push[2]];
        s.arrow(from, c, 0.008, [225, 40, 190]);
    }
    s
}

impl Env for Minitaur {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32], info: &mut [f32]) {
        let robot = self.sample_episode(rng);
        self.robot = Robot::new(robot);
        self.layer.reset();
        self.time = 0.0;
        self.steps = 0;
        self.speed_estimate = 0.0;
        self.speed_integral = 0.0;
        self.imu_history.clear();
        let neutral = leg::motor_targets(&[0.0; 8]);
        for _ in 0..(self.s.settle / self.s.robot.physics_dt).round() as usize {
            self.robot.step(&neutral, None, [0.0; 3]);
        }
        self.record_imu();
        self.s.task.sample_pushes(rng, &mut self.pushes);
        sample_shake(rng, self.ep.shake, &mut self.shake);
        self.observe(rng, obs);
        info.iter_mut().for_each(|v| *v = 0.0);
        self.write_info(info, &StepRecord::default());
    }

    fn step(&mut self, action: &[f32], rng: &mut Rng, obs: &mut [f32], info: &mut [f32]) -> Transition {
        let mut u = [0.0f64; 8];
        let mut params = [0.0; 3];
        if self.s.pmtg {
            self.layer.control(action, self.s.control_dt, &mut u);
            params = self.layer.tg().applied();
        } else {
            for (u, a) in u.iter_mut().zip(action) {
                *u = f64::from(*a);
            }
        }
        if self.ep.stride_asymmetry != 0.0 {
            // Skipped at 0, so an episode without it keeps its bits.
            for l in 0..4 {
                let k = if leg::is_left(l) { self.ep.stride_asymmetry } else { -self.ep.stride_asymmetry };
                u[2 * l] *= 1.0 + k;
            }
        }
        for l in 0..4 {
            let (s, e) = leg::clip_pose(u[2 * l], u[2 * l + 1]);
            u[2 * l] = s;
            u[2 * l + 1] = e;
        }
        let targets = leg::motor_targets(&u);
        let start = self.robot.base_position();
        if self.s.blowup_at > 0 && self.steps + 1 == self.s.blowup_at {
            self.robot.corrupt_state();
        }
        let mut push = [0.0; 3];
        for k in 0..self.s.substeps {
            let t = self.time + k as f64 * self.s.robot.physics_dt;
            push = push_at(&self.pushes, t);
            let mut force = push;
            if !self.shake.is_empty() {
                self.robot.apply_chassis_torque(shake_at(&self.shake, self.ep.shake, t));
                if self.ep.shake[SURGE_AXIS] > 0.0 {
                    // A training disturbance, not a push: info's push stays the pushes'.
                    force[0] += surge_at(&self.shake, self.ep.shake, t)[0];
                }
            }
            if self.ep.yaw_torque != 0.0 {
                // Skipped at 0, so an episode without it keeps its bits.
                self.robot.apply_chassis_torque([0.0, 0.0, self.ep.yaw_torque]);
            }
            self.robot.step(&targets, None, force);
            self.record_imu();
        }
        self.time += self.s.control_dt;
        self.steps += 1;
        let truncated = self.steps >= self.max_steps;
        if !self.robot.is_finite() {
            // A physics blow-up ends the episode; the client never sees NaN.
            obs.copy_from_slice(&self.last_obs);
            info.iter_mut().for_each(|v| *v = 0.0);
            self.write_info(info, &StepRecord { u, params, push, fell: true, error: true, ..StepRecord::default() });
            return Transition { reward: 0.0, terminated: true, truncated: false };
        }
        let end = self.robot.base_position();
        let speed = (end[0] - start[0]) / self.s.control_dt;
        let target = self.s.task.target_speed(self.time);
        let mut reward = self.s.task.reward(speed, target);
        if self.s.task.contact_cost > 0.0 {
            reward -= self.s.task.contact_penalty(self.robot.self_contact_force());
        }
        if self.s.task.heading_cost > 0.0 {
            reward -= self.s.task.heading_penalty(self.robot.yaw());
        }
        let fell = self.robot.up_z() < FALL_UP_Z || end[2] < self.s.fall_height;
        if self.s.speed_tau > 0.0 {
            let dt = self.s.control_dt;
            self.speed_estimate += dt / (self.s.speed_tau + dt) * (speed - self.speed_estimate);
        }
        if self.s.speed_integral_limit > 0.0 {
            let limit = self.s.speed_integral_limit;
            self.speed_integral = (self.speed_integral + (target - speed) * self.s.control_dt).clamp(-limit, limit);
        }
        self.observe(rng, obs);
        self.write_info(info, &StepRecord { u, params, speed, push, fell, error: false });
        Transition { reward: reward as f32, terminated: fell, truncated: truncated && !fell }
    }

    fn scene(&self) -> Option<Scene> {
        Some(scene(&self.robot.render_parts(), push_at(&self.pushes, self.time)))
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        let mut w = Writer::new();
        w.str(ID);
        w.f64s(&self.drawn);
        w.bytes(&self.robot.save_world());
        self.layer.save(&mut w);
        w.u64(self.pushes.len() as u64);
        for p in &self.pushes {
            w.f64s(&[p.start, p.end, p.force[0], p.force[1], p.force[2]]);
        }
        w.u64(self.shake.len() as u64);
        for tone in &self.shake {
            w.f64s(&[tone.axis as f64, tone.frequency, tone.phase]);
        }
        w.u64(self.imu_history.len() as u64);
        for r in &self.imu_history {
            w.f64s(r);
        }
        w.f64(self.speed_estimate);
        if self.s.speed_integral_limit > 0.0 {
            // Only when observed: states without the key keep their bytes.
            w.f64(self.speed_integral);
        }
        w.f64(self.time);
        w.u64(u64::from(self.steps));
        w.f32s(&self.last_obs);
        Some(w.into_bytes())
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), EnvError> {
        let mut r = Reader::new(bytes, "minitaur state");
        if r.str()? != ID {
            return Err(bad("its state is not a minitaur's"));
        }
        let drawn = r.f64s_exact(self.s.randomize.len(), "randomised values")?;
        for (k, (v, range)) in drawn.iter().zip(&self.s.randomize).enumerate() {
            if !(range.low..=range.high).contains(v) {
                return Err(bad(format!(
                    "randomised value {k} ({}) = {v} is outside [{}, {}]",
                    range.key.name(),
                    range.low,
                    range.high
                )));
            }
        }
        let (config, ep) = self.episode_settings(&drawn);
        let mut robot = Robot::new(config);
        robot.load_world(r.bytes()?).map_err(bad)?;
        let mut layer = self.layer.clone();
        layer.load(&mut r)?;
        let n = r.u64()?;
        if n > 1000 {
            return Err(bad(format!("{n} pushes is more than an episode has")));
        }
        let pushes = (0..n)
            .map(|_| {
                let v = r.f64s_exact(5, "push")?;
                Ok(Push { start: v[0], end: v[1], force: [v[2], v[3], v[4]] })
            })
            .collect::<Result<Vec<_>, EnvError>>()?;
        let n = r.u64()?;
        let tones = ep.shake.iter().filter(|&&a| a > 0.0).count() as u64 * super::task::SHAKE_TONES as u64;
        if n != tones {
            return Err(bad(format!("{n} shake tones where this episode has {tones}")));
        }
        let shake = (0..n)
            .map(|_| {
                let v = r.f64s_exact(3, "shake tone")?;
                let axis = match v[0] {
                    0.0 if ep.shake[0] > 0.0 => 0,
                    1.0 if ep.shake[1] > 0.0 => 1,
                    2.0 if ep.shake[SURGE_AXIS] > 0.0 => SURGE_AXIS,
                    _ => return Err(bad("a shake tone's axis is not one this episode shakes")),
                };
                if !(v[1].is_finite() && v[2].is_finite()) {
                    return Err(bad("a shake tone is not finite"));
                }
                Ok(Tone { axis, frequency: v[1], phase: v[2] })
            })
            .collect::<Result<Vec<_>, EnvError>>()?;
        let n = r.u64()?;
        if n > 10_000 {
            return Err(bad(format!("an IMU history of {n} readings is longer than any latency needs")));
        }
        let history = (0..n)
            .map(|_| r.f64s_exact(4, "IMU reading").map(|v| [v[0], v[1], v[2], v[3]]))
            .collect::<Result<VecDeque<_>, EnvError>>()?;
        let speed_estimate = r.f64()?;
        let speed_integral = if self.s.speed_integral_limit > 0.0 { r.f64()? } else { 0.0 };
        let time = r.f64()?;
        let steps = u32::try_from(r.u64()?).map_err(|_| bad("step counter out of range"))?;
        let last_obs = r.f32s()?;
        r.finish()?;
        if last_obs.len() != self.last_obs.len() || !time.is_finite() || steps > self.max_steps {
            return Err(bad("its observation size, time or step counter does not fit this env"));
        }
        if !speed_estimate.is_finite() {
            return Err(bad("its speed estimate is not finite"));
        }
        if !speed_integral.is_finite() || speed_integral.abs() > self.s.speed_integral_limit {
            return Err(bad(format!(
                "its speed-error integral {speed_integral} is outside +-{} (speed_integral_limit)",
                self.s.speed_integral_limit
            )));
        }
        (self.drawn, self.ep, self.robot, self.layer, self.pushes, self.shake) =
            (drawn, ep, robot, layer, pushes, shake);
        (self.imu_history, self.time, self.steps, self.last_obs) = (history, time, steps, last_obs);
        self.speed_estimate = speed_estimate;
        self.speed_integral = speed_integral;
        Ok(())
    }

    fn set_episode_config(&mut self, config: &Config) -> Result<(), EnvError> {
        // Only the schema's per-episode keys differ from the session's config:
        // the settings parse as at creation (the same cross-key checks), and
        // of those keys only v_max reaches the spec (the target speed's bound).
        let s = Settings::from_config(config)?;
        if s.task.v_max > self.v_max_bound {
            return Err(super::settings::invalid(
                "v_max",
                format!(
                    "{} exceeds the session's v_max = {} (the observation spec's bound on target_speed); create a session with a larger v_max",
                    s.task.v_max, self.v_max_bound
                ),
            ));
        }
        self.s = s;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pmtg_core::config::{Overrides, Value};
    use pmtg_core::env::EnvKind;

    fn make(pairs: &[(&str, Value)]) -> Minitaur {
        let o: Overrides = pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect();
        Minitaur::new(&MinitaurKind::new().schema().resolve(&o).unwrap()).unwrap()
    }

    #[test]
    fn the_speed_profile_ramps_holds_and_returns() {
        let env = make(&[]);
        assert_eq!(env.s.task.target_speed(0.0), 0.0);
        assert_eq!(env.s.task.target_speed(2.0), 0.0);
        assert!((env.s.task.target_speed(5.0) - 0.2).abs() < 1e-12);
        assert!((env.s.task.target_speed(12.0) - 0.4).abs() < 1e-12);
        assert!((env.s.task.target_speed(20.0) - 0.2).abs() < 1e-12);
        assert_eq!(env.s.task.target_speed(24.0), 0.0);
    }

    #[test]
    fn the_reward_is_the_paper_formula() {
        let env = make(&[("v_max", Value::Number(0.8))]);
        assert!((env.s.task.reward(0.3, 0.3) - 0.8).abs() < 1e-12);
        let r = env.s.task.reward(0.0, 0.8); // one sigma (= v_max) off
        assert!((r - 0.8 * (-0.5f64).exp()).abs() < 1e-12);
        let narrow = make(&[("v_max", Value::Number(0.8)), ("sigma_ratio", Value::Number(0.2))]);
        assert!((narrow.s.task.reward(0.16, 0.0) - 0.8 * (-0.5f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn cross_key_config_errors_name_the_key() {
        let schema = MinitaurKind::new().schema().clone();
        let bad = |pairs: &[(&str, f64)]| {
            let o: Overrides = pairs.iter().map(|(k, v)| ((*k).to_owned(), Value::Number(*v))).collect();
            Minitaur::new(&schema.resolve(&o).unwrap()).unwrap_err().to_string()
        };
        assert!(
            bad(&[("control_dt", 0.005), ("physics_dt", 0.002)])
                .contains("config.control_dt: 0.005 s is not a whole multiple")
        );
        assert!(bad(&[("ramp_up_end", 0.05)]).contains("config.ramp_up_end"));
        assert!(bad(&[("push_duration_max", 0.01)]).contains("config.push_duration_max"));
    }

    #[test]
    fn specs_follow_the_controller() {
        let p = make(&[]);
        assert_eq!(p.spec().observation.dim(), 7);
        assert_eq!(p.spec().action.dim(), 11);
        assert_eq!(
            &p.spec().action.element_names[8..],
            ["tg_frequency_delta", "tg_amplitude_delta", "tg_height_delta"]
        );
        assert_eq!(p.spec().max_episode_steps, 2500);
        let r = make(&[("controller", Value::Text("reactive".into()))]);
        assert_eq!((r.spec().observation.dim(), r.spec().action.dim()), (5, 8));
        let with_poses = make(&[("info_body_poses", Value::Flag(true))]);
        assert_eq!(with_poses.spec().info_keys.len(), INFO_KEYS.len() + 17 * 7 + 4 * 3 + 3);
    }
}

#[cfg(test)]
mod randomization_tests {
    use super::*;
    use pmtg_core::config::{Overrides, Value};
    use pmtg_core::env::EnvKind;

    /// Number overrides `pairs`, without the settling time.
    fn overrides(pairs: &[(&str, f64)]) -> Overrides {
        let mut o: Overrides = pairs.iter().map(|(k, v)| ((*k).to_owned(), Value::Number(*v))).collect();
        o.insert("settle_seconds".into(), Value::Number(0.0));
        o
    }

    fn make(pairs: &[(&str, f64)]) -> Result<Minitaur, EnvError> {
        Minitaur::new(&MinitaurKind::new().schema().resolve(&overrides(pairs)).unwrap())
    }

    fn drawn(env: &mut Minitaur, seed: u64) -> Vec<f32> {
        let mut obs = vec![0.0; env.spec().observation.dim()];
        let mut info = vec![0.0; env.spec().info_keys.len()];
        env.reset(&mut Rng::new(seed), &mut obs, &mut info);
        let keys = env.spec().info_keys.clone();
        keys.iter().zip(&info).filter(|(k, _)| k.starts_with("episode_")).map(|(_, v)| *v).collect()
    }

    #[test]
    fn each_episode_draws_its_values_from_its_seed_within_the_ranges() {
        let spec = [
            ("friction", 0.9),
            ("randomize_friction", 0.3),
            ("randomize_mass_scale", 0.1),
            ("randomize_motor_strength", 0.2),
            ("randomize_latency", 0.01),
            ("latency", 0.01),
            ("randomize_imu_noise", 0.01),
            ("imu_noise", 0.01),
            ("randomize_ground_contact_frequency", 40.0),
        ];
        let mut env = make(&spec).unwrap();
        let names: Vec<String> = env.spec().info_keys.iter().filter(|k| k.starts_with("episode_")).cloned().collect();
        assert_eq!(names.len(), 6, "{names:?}");
        let a = drawn(&mut env, 7);
        let b = drawn(&mut env, 7);
        let c = drawn(&mut env, 8);
        assert_eq!(a, b, "a seed fixes the episode's values");
        assert_ne!(a, c);
        let ranges = [(0.6, 1.2), (0.9, 1.1), (0.8, 1.2), (0.0, 0.02), (0.0, 0.02), (40.0, 120.0)];
        for ((v, (lo, hi)), n) in a.iter().zip(ranges).zip(&names) {
            assert!((lo as f32..=hi as f32).contains(v), "{n} = {v} outside [{lo}, {hi}]");
        }
    }

    #[test]
    fn without_randomisation_nothing_is_drawn_and_episodes_are_as_before() {
        let env = make(&[]).unwrap();
        assert!(!env.spec().info_keys.iter().any(|k| k.starts_with("episode_")));
        assert!(env.s.randomize.is_empty());
    }

    #[test]
    fn the_cli_spec_becomes_middle_and_half_width() {
        let o = randomize_overrides("friction=0.6:1.2, latency=0:0.02").unwrap();
        assert!(matches!(o["friction"], Value::Number(v) if (v - 0.9).abs() < 1e-12), "{o:?}");
        assert!(matches!(o["randomize_friction"], Value::Number(w) if (w - 0.3).abs() < 1e-12));
        assert_eq!(o["randomize_latency"], Value::Number(0.01));
        // The extreme range of a key round-trips within its bounds.
        let full = randomize_overrides("friction=0.05:3").unwrap();
        let pairs: Vec<(&str, f64)> = full
            .iter()
            .map(|(k, v)| (k.as_str(), if let Value::Number(x) = v { *x } else { unreachable!() }))
            .collect();
        assert_eq!(make(&pairs).unwrap().s.randomize[0].low, 0.05);
        for bad in ["mass=0.9:1.1", "friction=1.2:0.6", "friction=0.6", "friction=a:b"] {
            assert!(randomize_overrides(bad).unwrap_err().contains("--randomize"), "{bad}");
        }
    }

    /// `N` figures of each of `steps` zero-action control steps from a reset
    /// with `seed`, picked from the observation and the info row.
    fn zero_action_rows<const N: usize>(
        env: &mut Minitaur,
        seed: u64,
        steps: usize,
        pick: impl Fn(&[f32], &[f32]) -> [f32; N],
    ) -> Vec<[f32; N]> {
        let mut obs = vec![0.0; env.spec().observation.dim()];
        let mut info = vec![0.0; env.spec().info_keys.len()];
        let mut rng = Rng::new(seed);
        env.reset(&mut rng, &mut obs, &mut info);
        let action = vec![0.0; env.spec().action.dim()];
        (0..steps)
            .map(|_| {
                env.step(&action, &mut rng, &mut obs, &mut info);
                pick(&obs, &info)
            })
            .collect()
    }

    /// Roll and pitch (observation 0, 1) of `steps` zero-action control steps.
    fn tilt(env: &mut Minitaur, seed: u64, steps: usize) -> Vec<[f32; 2]> {
        zero_action_rows(env, seed, steps, |obs, _| [obs[0], obs[1]])
    }

    fn rms(v: &[[f32; 2]], axis: usize) -> f64 {
        let mean = v.iter().map(|r| f64::from(r[axis])).sum::<f64>() / v.len() as f64;
        (v.iter().map(|r| (f64::from(r[axis]) - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    }

    /// A disturbance `key` = `value` against none, in the rows `rows` gives
    /// (seed, steps): the same seed gives the same rows, another seed other
    /// ones; column `axis` moves 1.2 times as much; `key` = 0 draws nothing,
    /// so it is the undisturbed episode bit for bit. Returns the disturbed
    /// rows and the undisturbed ones, seed 3.
    fn check_disturbance(
        key: &str,
        value: f64,
        axis: usize,
        rows: impl Fn(&mut Minitaur, u64) -> Vec<[f32; 2]>,
    ) -> (Vec<[f32; 2]>, Vec<[f32; 2]>) {
        let still = rows(&mut make(&[]).unwrap(), 3);
        let mut env = make(&[(key, value)]).unwrap();
        let a = rows(&mut env, 3);
        assert_eq!(a, rows(&mut env, 3), "{key}: the same seed gives the same tones");
        assert_ne!(a, rows(&mut env, 4), "{key}: another seed, other tones");
        assert!(
            rms(&a, axis) > 1.2 * rms(&still, axis),
            "{key}: rms {} against {} without",
            rms(&a, axis),
            rms(&still, axis)
        );
        assert_eq!(rows(&mut make(&[(key, 0.0)]).unwrap(), 3), still, "{key} = 0 is the undisturbed episode");
        (a, still)
    }

    #[test]
    fn the_chassis_shake_moves_the_body_on_its_axis_and_a_seed_fixes_it() {
        // Column 1: pitch.
        check_disturbance("shake_pitch_torque", 8.0, 1, |env, seed| tilt(env, seed, 300));
    }

    /// Info's `forward_speed` and `push_force` of `steps` zero-action control steps.
    fn speeds(env: &mut Minitaur, seed: u64, steps: usize) -> Vec<[f32; 2]> {
        let keys = &env.spec().info_keys;
        let at = |name: &str| keys.iter().position(|k| k == name).unwrap();
        let (v, push) = (at("forward_speed"), at("push_force"));
        zero_action_rows(env, seed, steps, |_, info| [info[v], info[push]])
    }

    #[test]
    fn the_surge_moves_the_forward_speed_is_not_a_push_and_a_seed_fixes_it() {
        // Column 0: the forward speed.
        let (a, still) = check_disturbance("surge_force", 20.0, 0, |env, seed| speeds(env, seed, 400));
        // Drawn after the pushes, the surge leaves their schedule alone, and
        // info's push is the pushes' force only.
        assert!(a.iter().zip(&still).all(|(a, b)| a[1] == b[1]), "the surge is not reported as a push");
        assert!(still.iter().any(|r| r[1] != 0.0), "a push happens in these steps");
    }

    /// Info's `yaw` and `distance` of `steps` zero-action control steps (no pushes).
    fn headings(env: &mut Minitaur, seed: u64, steps: usize) -> Vec<[f32; 2]> {
        let keys = &env.spec().info_keys;
        let at = |name: &str| keys.iter().position(|k| k == name).unwrap();
        let (yaw, distance) = (at("yaw"), at("distance"));
        zero_action_rows(env, seed, steps, |_, info| [info[yaw], info[distance]])
    }

    /// [`make`] with the pushes off.
    fn unpushed(pairs: &[(&str, f64)]) -> Minitaur {
        let mut o = overrides(pairs);
        o.insert("pushes".into(), Value::Flag(false));
        Minitaur::new(&MinitaurKind::new().schema().resolve(&o).unwrap()).unwrap()
    }

    #[test]
    fn the_yaw_torque_turns_the_walk_its_way_and_a_range_draws_both_signs() {
        let walk = |torque: f64| {
            let mut env = unpushed(&[("yaw_torque", torque)]);
            headings(&mut env, 3, 1000)
        };
        let still = walk(0.0);
        let absent = headings(&mut unpushed(&[]), 3, 1000);
        assert_eq!(still, absent, "yaw_torque = 0 is the undisturbed episode bit for bit");
        let (left, right) = (walk(2.0), walk(-2.0));
        let last = |rows: &[[f32; 2]]| rows[rows.len() - 1][0];
        // A torque of 2 N m turns the open-loop walk by more than half a
        // radian in 10 s beyond its own drift, counter-clockwise when positive.
        assert!(last(&left) > last(&still) + 0.5, "+2 N m: yaw {} against {}", last(&left), last(&still));
        assert!(last(&right) < last(&still) - 0.5, "-2 N m: yaw {} against {}", last(&right), last(&still));
        // Randomised over both signs: each episode's torque is its seed's,
        // reported in info, and the heading follows it.
        let mut env = unpushed(&[("randomize_yaw_torque", 2.0)]);
        let torques: Vec<f32> = (0..12).map(|seed| drawn(&mut env, seed)[0]).collect();
        assert!(torques.iter().all(|t| (-2.0..=2.0).contains(t)), "{torques:?}");
        assert!(torques.iter().any(|&t| t < -1.5) && torques.iter().any(|&t| t > 1.5), "{torques:?}");
        assert_eq!(drawn(&mut env, 5), drawn(&mut env, 5), "a seed fixes the torque");
        // Without pushes the seed draws nothing else: the two strongest
        // torques of either sign turn the walk their way from the still one.
        for sign in [1.0f32, -1.0] {
            let seed =
                (0..12u64).max_by(|&a, &b| (sign * torques[a as usize]).total_cmp(&(sign * torques[b as usize])));
            let seed = seed.unwrap();
            let turned = last(&headings(&mut env, seed, 1000)) - last(&still);
            assert!(
                sign * turned > 0.3,
                "seed {seed}, {} N m: yaw {turned} from the still walk's",
                torques[seed as usize]
            );
        }
    }

    /// [`unpushed`] on the slow-walk recipe's rail model (`docs/results/reproduce.sh`'s `FIX`, `BUL`, `STEP`).
    fn recipe_unpushed(pairs: &[(&str, f64)]) -> Minitaur {
        let mut o = overrides(pairs);
        o.insert("pushes".into(), Value::Flag(false));
        o.insert("contact_recycling".into(), Value::Flag(false));
        o.insert("rail_clearance".into(), Value::Number(0.000038));
        for (k, v) in [("rail_manifold", "bullet"), ("rail_stick_trigger", "stale"), ("rail_stale_test", "in_step")] {
            o.insert(k.into(), Value::Text(v.into()));
        }
        Minitaur::new(&MinitaurKind::new().schema().resolve(&o).unwrap()).unwrap()
    }

    #[test]
    fn the_stride_asymmetry_steers_the_walk_its_way_and_a_range_draws_both_signs() {
        let walk = |k: f64| headings(&mut recipe_unpushed(&[("stride_asymmetry", k)]), 3, 2500);
        let still = walk(0.0);
        let absent = headings(&mut recipe_unpushed(&[]), 3, 2500);
        assert_eq!(still, absent, "stride_asymmetry = 0 is the undisturbed episode bit for bit");
        let last = |rows: &[[f32; 2]]| rows[rows.len() - 1][0];
        // On the recipe's model a longer left stride turns the open-loop
        // walk clockwise (yaw falls), a longer right stride counter-clockwise:
        // by more than half a radian in 25 s beyond its own drift at k = 0.2
        // (-1.7 and +1.1 rad when written).
        let (left_long, right_long) = (walk(0.2), walk(-0.2));
        assert!(last(&left_long) < last(&still) - 0.5, "k = +0.2: yaw {} against {}", last(&left_long), last(&still));
        assert!(last(&right_long) > last(&still) + 0.5, "k = -0.2: yaw {} against {}", last(&right_long), last(&still));
        // The swing is scaled per side; the extension is untouched.
        let keys = unpushed(&[]).spec().info_keys.clone();
        let at = |name: &str| keys.iter().position(|k| k == name).unwrap();
        let (s0, e0, s2, e2) = (at("swing_0"), at("extension_0"), at("swing_2"), at("extension_2"));
        let poses = |k: f64| {
            zero_action_rows(&mut unpushed(&[("stride_asymmetry", k)]), 3, 40, |_, i| [i[s0], i[e0], i[s2], i[e2]])
        };
        let (plain, skewed) = (poses(0.0), poses(0.1));
        let moving: Vec<_> =
            plain.iter().zip(&skewed).filter(|(p, _)| p[0].abs() > 1e-3 && p[2].abs() > 1e-3).collect();
        assert!(moving.len() > 20, "the legs swing in {} of 40 steps", moving.len());
        for (p, q) in moving {
            assert!((q[0] / p[0] - 1.1).abs() < 1e-4 && (q[2] / p[2] - 0.9).abs() < 1e-4, "{p:?} -> {q:?}");
            assert!(q[1] == p[1] && q[3] == p[3], "{p:?} -> {q:?}");
        }
        // Randomised over both signs: each episode's k is its seed's.
        let mut env = unpushed(&[("randomize_stride_asymmetry", 0.2)]);
        let ks: Vec<f32> = (0..12).map(|seed| drawn(&mut env, seed)[0]).collect();
        assert!(ks.iter().all(|k| (-0.2..=0.2).contains(k)), "{ks:?}");
        assert!(ks.iter().any(|&k| k < -0.15) && ks.iter().any(|&k| k > 0.15), "{ks:?}");
        assert_eq!(drawn(&mut env, 5), drawn(&mut env, 5), "a seed fixes k");
    }

    #[test]
    fn a_range_outside_the_keys_bounds_is_refused_by_name() {
        let e = make(&[("friction", 0.2), ("randomize_friction", 0.3)]).unwrap_err().to_string();
        assert!(e.contains("config.randomize_friction") && e.contains("[0.05, 3]"), "{e}");
        let e = make(&[("randomize_latency", 0.05)]).unwrap_err().to_string();
        assert!(e.contains("config.randomize_latency") && e.contains("outside latency's bounds"), "{e}");
    }
}
