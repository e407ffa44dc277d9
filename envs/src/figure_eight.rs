//! The paper's 2D synthetic control problem (section 3, "figure-eight").
//!
//! A point moves in the 2 m x 2 m square `[-1, 1]^2`. The action is the
//! desired next position `u`; the point moves towards `u` by at most
//! `max_step` metres per step (it cannot teleport) and stays in the square.
//!
//! The target is a fixed, deformed and displaced figure-eight, a function of
//! the step index `k` through `tau_k = 2 pi k / period_steps`:
//!
//! ```text
//! x*(tau) =  0.15 + 0.60 sin(tau) + 0.15 sin(2 tau)
//! y*(tau) = -0.10 + 0.45 sin(tau) cos(tau) + 0.15 cos(tau)
//! ```
//!
//! The reward of step `k` is `-|p_k - p*(tau_k)|` (Euclidean, metres).
//! Controllers (config `controller`):
//! * `pmtg`: action `[u_fb_x, u_fb_y, a_x, a_y]`, `u = u_tg + u_fb` with the
//!   eight-curve TG `u_tg = [a_x sin(phi), (a_y/2) sin(phi) cos(phi)]`;
//!   observation `[x, y, sin(phi), cos(phi)]`.
//! * `reactive`: no TG, `u = u_fb`, observation `[x, y]` ("Vanilla PPO").
//! * `reactive_time`: as `reactive` plus the time signal `k / episode_steps`.

use std::f64::consts::TAU;

use pmtg_core::config::{Config, ConfigKey, ConfigSchema};
use pmtg_core::env::{Env, EnvKind, Transition};
use pmtg_core::error::EnvError;
use pmtg_core::pmtg::PmtgLayer;
use pmtg_core::render::{Camera, Projection, Scene, Shape};
use pmtg_core::rng::Rng;
use pmtg_core::snapshot::{Reader, Writer, bad};
use pmtg_core::spec::{EnvSpec, TensorSpec};
use pmtg_core::tg::{FigureEightTg, TrajectoryGenerator};

/// Env id.
pub const ID: &str = "figure-eight";
/// Simulated seconds per step (a nominal clock: the TG frequency is
/// `1 / (period_steps * CONTROL_DT)`).
pub const CONTROL_DT: f64 = 0.01;
/// Bound on the TG amplitudes `a_x`, `a_y` (the target needs 0.6 and 0.9; a
/// normalised range keeps Gymnasium's checker quiet).
pub const MAX_AMPLITUDE: f32 = 1.0;

/// The target figure-eight at `tau`.
pub fn target(tau: f64) -> [f64; 2] {
    [0.15 + 0.6 * tau.sin() + 0.15 * (2.0 * tau).sin(), -0.1 + 0.45 * tau.sin() * tau.cos() + 0.15 * tau.cos()]
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Controller {
    Pmtg,
    Reactive,
    ReactiveTime,
}

/// The figure-eight env family.
#[derive(Debug)]
pub struct FigureEightKind {
    schema: ConfigSchema,
}

impl FigureEightKind {
    /// The family with its config schema.
    pub fn new() -> Self {
        Self {
            schema: ConfigSchema {
                env: ID,
                keys: vec![
                    ConfigKey::choice(
                        "controller",
                        "pmtg: TG + residual, phase observed; reactive: no TG (vanilla); reactive_time: no TG, time observed",
                        "pmtg",
                        &["pmtg", "reactive", "reactive_time"],
                    ),
                    ConfigKey::integer("episode_steps", "episode length in steps (truncated there)", 500, 1, 1_000_000),
                    ConfigKey::integer(
                        "period_steps",
                        "steps per turn of the target figure-eight and of the TG",
                        100,
                        4,
                        100_000,
                    ),
                    ConfigKey::number("max_step", "largest distance the point moves in one step (m)", 0.2, 0.001, 3.0)
                        .per_episode(),
                    ConfigKey::number(
                        "init_noise",
                        "half-width of the uniform noise on the start position around the target's start (m)",
                        0.05,
                        0.0,
                        0.5,
                    )
                    .per_episode(),
                ],
            },
        }
    }
}

impl Default for FigureEightKind {
    fn default() -> Self {
        Self::new()
    }
}

impl EnvKind for FigureEightKind {
    fn id(&self) -> &'static str {
        ID
    }
    fn description(&self) -> &'static str {
        "The PMTG paper's 2D synthetic control problem: move a point in a 2 m x 2 m square along a deformed, \
         displaced figure-eight; the action is the desired next position; reward = -distance to the target."
    }
    fn schema(&self) -> &ConfigSchema {
        &self.schema
    }
    fn make(&self, config: &Config) -> Result<Box<dyn Env>, EnvError> {
        Ok(Box::new(FigureEight::new(config)))
    }
    fn step_cost_hint(&self) -> std::time::Duration {
        // Measured by pmtg-bench: about 0.3 us per step in a release build.
        std::time::Duration::from_micros(1)
    }
}

/// One copy of the figure-eight problem.
#[derive(Debug)]
pub struct FigureEight {
    spec: EnvSpec,
    controller: Controller,
    layer: PmtgLayer<FigureEightTg>,
    episode_steps: u32,
    period_steps: f64,
    max_step: f64,
    init_noise: f64,
    pos: [f64; 2],
    k: u32,
}

impl FigureEight {
    /// A copy for a resolved config.
    pub fn new(config: &Config) -> Self {
        let controller = match config.choice("controller") {
            "pmtg" => Controller::Pmtg,
            "reactive" => Controller::Reactive,
            _ => Controller::ReactiveTime,
        };
        let episode_steps = config.integer("episode_steps") as u32;
        let period_steps = config.integer("period_steps") as f64;
        let layer = PmtgLayer::new(FigureEightTg::new(1.0 / (period_steps * CONTROL_DT), MAX_AMPLITUDE));

        let position = [("x", -1.0, 1.0), ("y", -1.0, 1.0)];
        let mut observation = TensorSpec::from_elements("observation", &position);
        let residual = TensorSpec::from_elements("action", &[("u_fb_x", -1.0, 1.0), ("u_fb_y", -1.0, 1.0)]);
        let mut info_keys: Vec<String> = ["target_x", "target_y", "distance"].map(String::from).to_vec();
        let action = match controller {
            Controller::Pmtg => {
                observation.extend(&PmtgLayer::<FigureEightTg>::observation_extension());
                info_keys.extend(["tg_x", "tg_y", "tg_phase"].map(String::from));
                layer.action_spec(&residual)
            }
            Controller::Reactive => TensorSpec::from_elements("action", &[("u_x", -1.0, 1.0), ("u_y", -1.0, 1.0)]),
            Controller::ReactiveTime => {
                observation.extend(&TensorSpec::from_elements("time", &[("time", 0.0, 1.0)]));
                TensorSpec::from_elements("action", &[("u_x", -1.0, 1.0), ("u_y", -1.0, 1.0)])
            }
        };
        Self {
            spec: EnvSpec { observation, action, info_keys, max_episode_steps: episode_steps, control_dt: CONTROL_DT },
            controller,
            layer,
            episode_steps,
            period_steps,
            max_step: config.number("max_step"),
            init_noise: config.number("init_noise"),
            pos: [0.0; 2],
            k: 0,
        }
    }

    fn target_now(&self) -> [f64; 2] {
        target(TAU * f64::from(self.k) / self.period_steps)
    }

    fn observe(&self, obs: &mut [f32], info: &mut [f32]) {
        obs[0] = self.pos[0] as f32;
        obs[1] = self.pos[1] as f32;
        let t = self.target_now();
        info[0] = t[0] as f32;
        info[1] = t[1] as f32;
        info[2] = ((self.pos[0] - t[0]).hypot(self.pos[1] - t[1])) as f32;
        match self.controller {
            Controller::Pmtg => {
                self.layer.write_phase(&mut obs[2..4]);
                let u_tg = self.layer.u_tg();
                info[3] = u_tg[0] as f32;
                info[4] = u_tg[1] as f32;
                info[5] = self.layer.tg().phase() as f32;
            }
            Controller::Reactive => {}
            Controller::ReactiveTime => obs[2] = (f64::from(self.k) / f64::from(self.episode_steps)) as f32,
        }
        self.spec.observation.clamp(obs);
    }
}

impl Env for FigureEight {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, rng: &mut Rng, obs: &mut [f32], info: &mut [f32]) {
        self.k = 0;
        self.layer.reset();
        let start = target(0.0);
        let n = self.init_noise;
        self.pos = [start[0] + rng.range(-n, n), start[1] + rng.range(-n, n)];
        self.observe(obs, info);
    }

    fn step(&mut self, action: &[f32], _rng: &mut Rng, obs: &mut [f32], info: &mut [f32]) -> Transition {
        let mut u = [0.0; 2];
        match self.controller {
            Controller::Pmtg => self.layer.control(action, CONTROL_DT, &mut u),
            Controller::Reactive | Controller::ReactiveTime => {
                u = [f64::from(action[0]), f64::from(action[1])];
            }
        }
        let desired = [u[0].clamp(-1.0, 1.0), u[1].clamp(-1.0, 1.0)];
        let (dx, dy) = (desired[0] - self.pos[0], desired[1] - self.pos[1]);
        let len = dx.hypot(dy);
        let scale = if len > self.max_step { self.max_step / len } else { 1.0 };
        self.pos = [(self.pos[0] + dx * scale).clamp(-1.0, 1.0), (self.pos[1] + dy * scale).clamp(-1.0, 1.0)];
        self.k += 1;
        self.observe(obs, info);
        Transition { reward: -info[2], terminated: false, truncated: self.k >= self.episode_steps }
    }

    fn scene(&self) -> Option<Scene> {
        // Seen from above: the square, a 0.5 m grid, the target curve and
        // its current point, the TG's curve at the last amplitudes and its
        // output (PMTG), and the point.
        let camera = Camera {
            eye: [0.0, 0.0, 5.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            projection: Projection::Orthographic { half_height: 1.1 },
        };
        let mut s = Scene::new(camera, [255, 255, 255]);
        for i in -1..=1 {
            let c = f64::from(i) * 0.5;
            s.add(Shape::Polyline { points: vec![[c, -1.0, 0.0], [c, 1.0, 0.0]], width_px: 1.0 }, [225, 225, 225]);
            s.add(Shape::Polyline { points: vec![[-1.0, c, 0.0], [1.0, c, 0.0]], width_px: 1.0 }, [225, 225, 225]);
        }
        let square = vec![[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0]];
        s.add(Shape::Polyline { points: square, width_px: 2.0 }, [120, 120, 120]);
        let curve = |f: &dyn Fn(f64) -> [f64; 2], z: f64| -> Vec<[f64; 3]> {
            (0..=200).map(|i| f(TAU * f64::from(i) / 200.0)).map(|p| [p[0], p[1], z]).collect()
        };
        s.add(Shape::Polyline { points: curve(&target, 0.01), width_px: 2.0 }, [40, 90, 200]);
        if self.controller == Controller::Pmtg {
            let a = self.layer.params();
            let (ax, ay) = (a[0], a[1]);
            s.add(
                Shape::Polyline { points: curve(&|phi| FigureEightTg::curve(phi, ax, ay), 0.02), width_px: 2.0 },
                [240, 150, 30],
            );
            let u = self.layer.u_tg();
            s.add(Shape::Sphere { center: [u[0], u[1], 0.1], radius: 0.025 }, [240, 150, 30]);
        }
        let t = self.target_now();
        s.add(Shape::Sphere { center: [t[0], t[1], 0.1], radius: 0.03 }, [40, 90, 200]);
        s.add(Shape::Sphere { center: [self.pos[0], self.pos[1], 0.2], radius: 0.04 }, [210, 30, 30]);
        Some(s)
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        let mut w = Writer::new();
        w.str(ID);
        w.f64s(&self.pos);
        w.u64(u64::from(self.k));
        self.layer.save(&mut w);
        Some(w.into_bytes())
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), EnvError> {
        let mut r = Reader::new(bytes, "figure-eight state");
        if r.str()? != ID {
            return Err(bad("its state is not a figure-eight's"));
        }
        let pos = r.f64s_exact(2, "position")?;
        let k = r.u64()?;
        let mut layer = self.layer.clone();
        layer.load(&mut r)?;
        r.finish()?;
        if pos.iter().any(|p| !(-1.0..=1.0).contains(p)) || k > u64::from(self.episode_steps) {
            return Err(bad(format!("position {pos:?} or step {k} is outside this env's square or episode")));
        }
        (self.pos, self.k, self.layer) = ([pos[0], pos[1]], k as u32, layer);
        Ok(())
    }

    fn set_episode_config(&mut self, config: &Config) -> Result<(), EnvError> {
        // The per-episode keys (the schema's) change no spec field.
        self.max_step = config.number("max_step");
        self.init_noise = config.number("init_noise");
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pmtg_core::config::{Overrides, Value};

    fn make(controller: &str) -> FigureEight {
        let o = Overrides::from([("controller".to_owned(), Value::Text(controller.to_owned()))]);
        FigureEight::new(&FigureEightKind::new().schema().resolve(&o).unwrap())
    }

    #[test]
    fn specs_follow_the_controller() {
        let p = make("pmtg");
        assert_eq!(p.spec().observation.element_names, ["x", "y", "tg_phase_sin", "tg_phase_cos"]);
        assert_eq!(p.spec().action.element_names, ["u_fb_x", "u_fb_y", "tg_amplitude_x", "tg_amplitude_y"]);
        assert_eq!(p.spec().info_keys.len(), 6);
        assert_eq!(make("reactive").spec().observation.dim(), 2);
        assert_eq!(make("reactive_time").spec().observation.element_names, ["x", "y", "time"]);
    }

    #[test]
    fn tracking_the_target_exactly_gives_zero_reward() {
        // Reactive control that commands the target itself: after the first
        // step the point sits on the target and the reward is 0.
        let mut env = make("reactive");
        let mut rng = Rng::new(3);
        let (mut obs, mut info) = ([0.0f32; 2], [0.0f32; 3]);
        env.reset(&mut rng, &mut obs, &mut info);
        for k in 1..=200u32 {
            let t = target(TAU * f64::from(k) / 100.0);
            let tr = env.step(&[t[0] as f32, t[1] as f32], &mut rng, &mut obs, &mut info);
            assert!(tr.reward > -1e-6, "step {k}: reward {}", tr.reward);
            assert!(!tr.terminated);
        }
    }

    #[test]
    fn pmtg_with_zero_action_goes_to_the_origin_and_truncates() {
        let mut env = make("pmtg");
        let mut rng = Rng::new(0);
        let (mut obs, mut info) = ([0.0f32; 4], [0.0f32; 6]);
        env.reset(&mut rng, &mut obs, &mut info);
        assert_eq!(&obs[2..], &[0.0, 1.0]);
        let mut last = None;
        for _ in 0..500 {
            last = Some(env.step(&[0.0; 4], &mut rng, &mut obs, &mut info));
        }
        assert!(last.unwrap().truncated);
        assert_eq!(&obs[..2], &[0.0, 0.0]);
        // After 500 steps of period 100 the phase is back at 0 (within rounding).
        assert!(obs[3] > 0.999_999, "{obs:?}");
    }

    #[test]
    fn the_point_moves_at_most_max_step() {
        let mut env = make("reactive");
        let mut rng = Rng::new(1);
        let (mut obs, mut info) = ([0.0f32; 2], [0.0f32; 3]);
        env.reset(&mut rng, &mut obs, &mut info);
        let before = [obs[0], obs[1]];
        env.step(&[-1.0, -1.0], &mut rng, &mut obs, &mut info);
        let moved = f64::from(obs[0] - before[0]).hypot(f64::from(obs[1] - before[1]));
        assert!((moved - 0.2).abs() < 1e-6, "{moved}");
    }
}
