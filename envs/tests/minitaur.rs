//! Physical validation of the Minitaur model and env: each test asserts a
//! physical fact. Figures worth recording are printed (run with --nocapture).

use std::f64::consts::FRAC_PI_2;

use pmtg_core::config::{Overrides, Value};
use pmtg_core::env::{Env, EnvKind};
use pmtg_core::rng::Rng;
use pmtg_envs::minitaur::env::{Minitaur, MinitaurKind};
use pmtg_envs::minitaur::motor::Motor;
use pmtg_envs::minitaur::robot::{self, Robot, RobotConfig};

/// The reference (MinitaurGymEnv with the accurate motor model) rests at
/// 0.1575 m with every motor at pi/2 (measured by `reference/`).
const NOMINAL_HEIGHT: f32 = 0.1575;

struct Run {
    env: Box<dyn Env>,
    rng: Rng,
    obs: Vec<f32>,
    info: Vec<f32>,
    keys: Vec<String>,
}

impl Run {
    fn new(pairs: &[(&str, Value)], seed: u64) -> Self {
        let kind = MinitaurKind::new();
        let o: Overrides = pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect();
        let mut env = kind.make(&kind.schema().resolve(&o).unwrap()).unwrap();
        let mut rng = Rng::new(seed);
        let mut obs = vec![0.0; env.spec().observation.dim()];
        let mut info = vec![0.0; env.spec().info_keys.len()];
        env.reset(&mut rng, &mut obs, &mut info);
        let keys = env.spec().info_keys.clone();
        Self { env, rng, obs, info, keys }
    }
    fn get(&self, key: &str) -> f32 {
        self.info[self.keys.iter().position(|k| k == key).unwrap()]
    }
    /// Steps `action` for `seconds`; returns the steps done before a fall (if any).
    fn run(&mut self, action: &[f32], seconds: f64, mut each: impl FnMut(&Run)) -> Result<usize, usize> {
        let n = (seconds / 0.01).round() as usize;
        for k in 0..n {
            let tr = self.env.step(action, &mut self.rng, &mut self.obs, &mut self.info);
            assert!(self.obs.iter().all(|v| v.is_finite()) && self.info.iter().all(|v| v.is_finite()));
            each(self);
            if tr.terminated {
                return Err(k + 1);
            }
        }
        Ok(n)
    }
}

fn no_pushes() -> (&'static str, Value) {
    ("pushes", Value::Flag(false))
}

/// TG-only walk: zero residual and zero deltas, i.e. the nominal open-loop gait.
fn walk_action() -> [f32; 11] {
    [0.0; 11]
}

#[test]
fn neutral_action_stands_ten_seconds_at_the_nominal_height() {
    // Zero residual, TG amplitude 0 (alpha and the TG's own extension terms).
    let cfg = [
        no_pushes(),
        ("tg_extension_amplitude", Value::Number(0.0)),
        ("tg_extension_difference", Value::Number(0.0)),
        ("tg_swing_center", Value::Number(0.0)),
        ("tg_nominal_frequency", Value::Number(0.0)),
        ("tg_nominal_amplitude", Value::Number(0.0)),
        ("tg_nominal_height", Value::Number(0.0)),
    ];
    let mut r = Run::new(&cfg, 0);
    let mut worst: f32 = 0.0;
    let steps = r.run(&[0.0; 11], 10.0, |r| worst = worst.max((r.get("body_height") - NOMINAL_HEIGHT).abs()));
    assert_eq!(steps, Ok(1000), "fell");
    assert!(worst < 0.01, "height off the nominal by {worst} m");
    eprintln!(
        "neutral stand: height {:.4} m after 10 s (nominal {NOMINAL_HEIGHT}), worst deviation {worst:.4} m",
        r.get("body_height")
    );
    // The reactive controller's zero action is the same neutral stance.
    let mut r = Run::new(&[no_pushes(), ("controller", Value::Text("reactive".into()))], 0);
    assert_eq!(r.run(&[0.0; 8], 10.0, |_| {}), Ok(1000));
    assert!((r.get("body_height") - NOMINAL_HEIGHT).abs() < 0.01);
}

#[test]
fn tg_only_walk_does_not_fall_in_five_seconds_and_keeps_the_loops_closed() {
    let mut r = Run::new(&[no_pushes()], 0);
    let mut gaps = Vec::new();
    let outcome = r.run(&walk_action(), 25.0, |r| gaps.push(r.get("loop_gap_max")));
    let survived = outcome.unwrap_or_else(|k| k);
    assert!(survived >= 500, "the TG-only walk fell after {survived} steps");
    gaps.sort_by(f32::total_cmp);
    let p99 = gaps[gaps.len() * 99 / 100];
    let gap = gaps[gaps.len() - 1];
    // The closure is an impulse joint: it gives under load. Most steps stay
    // under a millimetre (p99 0.60 mm here); a rare touchdown spike may pass
    // it (max 1.05 mm).
    assert!(p99 < 1e-3, "loop closure p99 {:.3} mm", p99 * 1e3);
    assert!(gap < 1.5e-3, "loop closure opened to {:.3} mm", gap * 1e3);
    // The default TG is session 2's open-loop optimum for 0.4 m/s (reference/tgs/walk-session2.toml).
    assert!(r.get("distance") > 5.0, "the nominal gait went {} m in 25 s", r.get("distance"));
    eprintln!(
        "TG-only walk (the default nominal gait): {outcome:?} steps, forward {:.2} m in {:.1} s, loop gap p99 {:.3} mm, max {:.3} mm",
        r.get("distance"),
        survived as f64 * 0.01,
        p99 * 1e3,
        gap * 1e3
    );
}

#[test]
fn tg_only_bound_is_recorded() {
    let mut r = Run::new(
        &[
            no_pushes(),
            ("gait", Value::Text("bound".into())),
            ("tg_swing_fraction", Value::Number(0.5)),
            ("tg_nominal_frequency", Value::Number(1.5)),
            ("tg_nominal_amplitude", Value::Number(0.3)),
        ],
        0,
    );
    let outcome = r.run(&walk_action(), 10.0, |_| {});
    // The paper's open-loop bound fails at once; here it is recorded, not required.
    eprintln!("TG-only bound (f 1.5 Hz, alpha 0.3, beta 0.5): {outcome:?}, forward {:.2} m", r.get("distance"));
    assert!(r.get("body_height").is_finite());
}

#[test]
fn a_push_changes_momentum_by_its_impulse() {
    // Free-floating robot (no ground, no gravity): only the push is external.
    let mut robot = Robot::new(RobotConfig { ground: false, gravity: 0.0, ..RobotConfig::default() });
    let hold = [FRAC_PI_2; 8];
    robot.step(&hold, None, [0.0; 3]);
    let before = robot.momentum();
    let (force, steps) = ([10.0, 0.0, 60.0], 50); // 0.1 s at 2 ms
    for _ in 0..steps {
        robot.step(&hold, None, force);
    }
    let after = robot.momentum();
    let impulse = [force[0] * 0.1, force[1] * 0.1, force[2] * 0.1];
    for k in 0..3 {
        assert!(
            (after[k] - before[k] - impulse[k]).abs() < 0.01 * 6.0,
            "axis {k}: {} vs {}",
            after[k] - before[k],
            impulse[k]
        );
    }
    let dv = (after[0] - before[0]) / robot.mass();
    assert!((dv - 1.0 / 6.0).abs() < 2e-3, "horizontal velocity change {dv}, impulse / mass = {}", 1.0 / 6.0);
}

#[test]
fn the_explicit_pd_is_stable_at_the_default_dt_and_unstable_gains_are_refused() {
    let m = Motor::default();
    let r = robot::pd_stability_ratio(&m, 0.002);
    assert!(r < 2.0, "damping x dt / inertia = {r}");
    eprintln!("PD stability ratio at 2 ms, kd 0.02: {r:.3} (stable below 2)");
    let kind = MinitaurKind::new();
    let o = Overrides::from([("kd".to_owned(), Value::Number(0.2))]);
    let err = kind.make(&kind.schema().resolve(&o).unwrap()).unwrap_err().to_string();
    assert!(err.contains("config.kd: 0.2 makes the explicit motor PD unstable"), "{err}");
    // The same kd is fine at a smaller physics step.
    let o = Overrides::from([("kd".to_owned(), Value::Number(0.2)), ("physics_dt".to_owned(), Value::Number(0.0002))]);
    assert!(kind.make(&kind.schema().resolve(&o).unwrap()).is_ok());
}

#[test]
fn huge_pushes_never_put_nan_in_front_of_the_client() {
    let cfg = [
        ("push_count", Value::Integer(20)),
        ("push_vertical_max", Value::Number(1e4)),
        ("push_horizontal_max", Value::Number(1e4)),
        ("push_duration_max", Value::Number(1.0)),
        ("episode_seconds", Value::Number(3.0)),
    ];
    let mut r = Run::new(&cfg, 3);
    let spec = r.env.spec().observation.clone();
    let _ = r.run(&walk_action(), 3.0, |r| assert!(spec.contains(&r.obs), "{:?}", r.obs));
}

#[test]
fn noise_latency_and_pushes_are_deterministic_per_seed() {
    let cfg =
        [("imu_noise", Value::Number(0.05)), ("latency", Value::Number(0.02)), ("episode_seconds", Value::Number(2.0))];
    let trace = |seed| {
        let mut r = Run::new(&cfg, seed);
        let mut t = Vec::new();
        let _ = r.run(&walk_action(), 2.0, |r| t.extend(r.obs.iter().chain(&r.info).map(|v| v.to_bits())));
        t
    };
    assert_eq!(trace(5), trace(5));
    assert_ne!(trace(5), trace(6));
}

#[test]
fn body_poses_in_info_describe_the_robot() {
    let mut r = Run::new(&[no_pushes(), ("info_body_poses", Value::Flag(true))], 0);
    let _ = r.run(&walk_action(), 0.5, |_| {});
    assert_eq!(r.get("pose_chassis_pz"), r.get("body_height"));
    for body in robot::body_names() {
        let q: f32 = ["qx", "qy", "qz", "qw"].iter().map(|c| r.get(&format!("pose_{body}_{c}")).powi(2)).sum();
        assert!((q - 1.0).abs() < 1e-4, "{body}: |q|^2 = {q}");
    }
    // Lower links hang below their upper links' hips.
    assert!(r.get("pose_lower_front_left_L_pz") < r.get("pose_upper_front_left_L_pz") + 0.12);
}

#[test]
fn feet_in_info_rest_on_the_ground_when_standing() {
    // (foot shape, lowest and highest foot-point height): the capsule's foot
    // point is its end cap's centre, a radius up; the reference's box feet
    // end at the foot point, so a box corner (half a 0.01 m width, the link
    // slanted ~35 degrees) holds it about 3 mm up. rapier's soft contact lets
    // either sink a few millimetres under the robot's weight.
    let cases = [("capsule", robot::FOOT_RADIUS - 0.005, robot::FOOT_RADIUS + 0.001), ("box", -0.002, 0.004)];
    for (shape, low, high) in cases {
        let cfg = [
            no_pushes(),
            ("info_body_poses", Value::Flag(true)),
            ("tg_extension_amplitude", Value::Number(0.0)),
            ("foot_shape", Value::Text(shape.into())),
        ];
        let mut r = Run::new(&cfg, 0);
        let _ = r.run(&[0.0; 11], 1.0, |_| {});
        for l in 0..4 {
            let z = r.get(&format!("foot_{l}_z"));
            eprintln!("{shape} foot {l}: z = {z:.4} m");
            assert!(z > low && z < high, "{shape} foot {l} at z = {z}");
        }
        assert_eq!(r.get("push_z"), 0.0);
    }
}

#[test]
fn a_blow_up_ends_the_episode_with_physics_error_and_finite_values() {
    // rapier quarantines a body whose state goes NaN (rolls it back and
    // disables it); the env must notice that and end the episode.
    let mut r = Run::new(&[no_pushes(), ("debug_blowup_at_step", Value::Integer(5))], 0);
    let mut errors = Vec::new();
    let out = r.run(&walk_action(), 1.0, |r| errors.push((r.get("physics_error"), r.get("fell"))));
    assert_eq!(out, Err(5), "the episode ends at the blow-up");
    assert_eq!(errors, [(0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (1.0, 1.0)]);
}

/// Link-link forces across a gap (m) wider than `gap` over `seconds` of the
/// TG-only walk, as (count, largest gap).
/// The concrete env (its robot readable), reset from seed 0, with its rng
/// and buffers.
fn minitaur_at_reset(pairs: &[(&str, Value)]) -> (Minitaur, Rng, Vec<f32>, Vec<f32>) {
    let kind = MinitaurKind::new();
    let o: Overrides = pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect();
    let mut env = Minitaur::new(&kind.schema().resolve(&o).unwrap()).unwrap();
    let mut rng = Rng::new(0);
    let mut obs = vec![0.0; env.spec().observation.dim()];
    let mut info = vec![0.0; env.spec().info_keys.len()];
    env.reset(&mut rng, &mut obs, &mut info);
    (env, rng, obs, info)
}

fn forces_across_gaps(prediction: f64, seconds: f64, gap: f64) -> (usize, f64) {
    let (mut env, mut rng, mut obs, mut info) =
        minitaur_at_reset(&[no_pushes(), ("contact_prediction_distance", Value::Number(prediction))]);
    let (mut count, mut widest) = (0, 0.0f64);
    for _ in 0..(seconds / 0.01).round() as usize {
        env.step(&walk_action(), &mut rng, &mut obs, &mut info);
        for (_, _, force, _, g) in env.robot().self_contacts() {
            if force > 0.0 && g > gap {
                count += 1;
                widest = widest.max(g);
            }
        }
    }
    (count, widest)
}

#[test]
fn links_push_on_each_other_only_in_contact() {
    // rapier's default prediction distance (2 cm) let the lower links push on
    // the chassis side boxes across 12-19 mm gaps (docs/fidelity.md); the
    // default 2 mm does not.
    let (n, widest) = forces_across_gaps(0.02, 3.0, 0.002);
    assert!(n > 0, "the 2 cm prediction distance no longer shows the far-gap forces");
    eprintln!("prediction 2 cm: {n} link-link forces across gaps over 2 mm in 3 s, widest {:.1} mm", widest * 1e3);
    let (n, widest) = forces_across_gaps(0.002, 3.0, 0.002);
    assert_eq!(n, 0, "link-link forces across gaps up to {:.1} mm", widest * 1e3);
}

#[test]
fn the_spec_is_the_built_envs_without_building_a_world() {
    let kind = MinitaurKind::new();
    let cases: Vec<Vec<(&str, Value)>> = vec![
        vec![],
        vec![("controller", Value::Text("reactive".into()))],
        vec![("info_body_poses", Value::Flag(true)), ("episode_seconds", Value::Number(3.0))],
        vec![
            ("randomize_friction", Value::Number(0.2)),
            ("randomize_latency", Value::Number(0.01)),
            ("latency", Value::Number(0.01)),
        ],
    ];
    for pairs in cases {
        let o: Overrides = pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect();
        let config = kind.schema().resolve(&o).unwrap();
        let built = kind.make(&config).unwrap().spec().clone();
        assert_eq!(kind.spec(&config).unwrap(), built, "{pairs:?}");
    }
}

#[test]
fn measured_speed_is_the_reward_speed_low_passed_and_leaves_the_rest_of_the_observation_alone() {
    let tau = 0.25;
    let base = [no_pushes(), ("episode_seconds", Value::Number(3.0))];
    let mut with = base.to_vec();
    with.push(("speed_observation_tau", Value::Number(tau)));
    let mut plain = Run::new(&base, 4);
    let mut sped = Run::new(&with, 4);
    assert_eq!(plain.env.spec().observation.dim(), 7);
    assert_eq!(sped.env.spec().observation.dim(), 8);
    assert_eq!(sped.env.spec().observation.element_names[7], "measured_speed");
    assert_eq!(sped.obs[7], 0.0, "the estimate starts at rest");
    let (mut rows_plain, mut rows_sped) = (Vec::new(), Vec::new());
    let _ = plain.run(&walk_action(), 3.0, |r| rows_plain.push((r.obs.clone(), r.get("forward_speed"))));
    let _ = sped.run(&walk_action(), 3.0, |r| rows_sped.push((r.obs.clone(), r.get("forward_speed"))));
    assert_eq!(rows_plain.len(), rows_sped.len());
    let alpha = 0.01 / (tau + 0.01);
    let (mut s, mut moved) = (0.0f64, 0.0f64);
    for ((op, vp), (os, vs)) in rows_plain.iter().zip(&rows_sped) {
        // The physics and the first seven elements do not see the key.
        assert_eq!(op[..], os[..7]);
        assert_eq!(vp, vs);
        s += alpha * (f64::from(*vs) - s);
        assert!((f64::from(os[7]) - s).abs() < 1e-5, "{} against {s}", os[7]);
        moved = moved.max(s.abs());
    }
    assert!(moved > 0.1, "the walk's estimate never rose ({moved} m/s)");
}

#[test]
fn the_speed_error_integral_sums_the_reward_speeds_shortfall_clamped_after_measured_speed() {
    let limit = 0.05;
    let base = [
        no_pushes(),
        ("episode_seconds", Value::Number(4.0)),
        ("speed_observation_tau", Value::Number(0.3)),
        // A target the open-loop walk cannot keep up with in the hold.
        ("v_max", Value::Number(0.8)),
    ];
    let mut with = base.to_vec();
    with.push(("speed_integral_limit", Value::Number(limit)));
    let mut plain = Run::new(&base, 4);
    let mut summed = Run::new(&with, 4);
    let names = &summed.env.spec().observation.element_names;
    assert_eq!(names.len(), 9);
    assert_eq!((names[7].as_str(), names[8].as_str()), ("measured_speed", "speed_error_integral"));
    assert_eq!(summed.obs[8], 0.0, "the integral starts at zero");
    let (mut rows_plain, mut rows_summed) = (Vec::new(), Vec::new());
    let get = |r: &Run| (r.obs.clone(), r.get("forward_speed"), r.get("target_speed"));
    let _ = plain.run(&walk_action(), 4.0, |r| rows_plain.push(get(r)));
    let _ = summed.run(&walk_action(), 4.0, |r| rows_summed.push(get(r)));
    assert_eq!(rows_plain.len(), rows_summed.len());
    let (mut i, mut clamped, mut behind) = (0.0f64, 0, 0);
    for ((op, vp, _), (os, vs, ts)) in rows_plain.iter().zip(&rows_summed) {
        // The physics and the first eight elements do not see the key.
        assert_eq!(op[..], os[..8]);
        assert_eq!(vp, vs);
        i = (i + (f64::from(*ts) - f64::from(*vs)) * 0.01).clamp(-limit, limit);
        assert!((f64::from(os[8]) - i).abs() < 1e-5, "{} against {i}", os[8]);
        clamped += usize::from(i.abs() == limit);
        behind += usize::from(i > 0.0);
    }
    // The walk runs ahead of the ramp's start, then falls behind the hold.
    assert!(clamped > 10 && behind > 10, "the integral never reached its bound ({clamped} steps, {behind} behind)");
}

/// 300 walking steps of a 3 s episode without and with the training term
/// `key` = `cost`: the spec, observations and info rows agree, and each step's
/// reward loses `cost x term(info[column])`. Returns the column's values and
/// the reward the term took in all.
fn a_reward_term_on_the_walk(key: &str, cost: f64, column: &str, term: fn(f64) -> f64) -> (Vec<f64>, f64) {
    let base = [no_pushes(), ("episode_seconds", Value::Number(3.0))];
    let mut with = base.to_vec();
    with.push((key, Value::Number(cost)));
    let mut plain = Run::new(&base, 4);
    let mut costed = Run::new(&with, 4);
    assert_eq!(plain.env.spec(), costed.env.spec(), "a reward term: the spec does not change");
    let (mut seen, mut taken) = (Vec::new(), 0.0f64);
    for _ in 0..300 {
        let a = walk_action();
        let rp = plain.env.step(&a, &mut plain.rng, &mut plain.obs, &mut plain.info);
        let rc = costed.env.step(&a, &mut costed.rng, &mut costed.obs, &mut costed.info);
        assert_eq!(plain.obs, costed.obs);
        assert_eq!(plain.info, costed.info);
        let x = f64::from(costed.get(column));
        let want = f64::from(rp.reward) - cost * term(x);
        assert!((f64::from(rc.reward) - want).abs() < 1e-5, "{} against {want}", rc.reward);
        seen.push(x);
        taken += f64::from(rp.reward) - f64::from(rc.reward);
        assert!(!rp.terminated);
    }
    (seen, taken)
}

#[test]
fn the_self_contact_cost_takes_the_link_force_off_the_reward_and_leaves_the_physics_alone() {
    let (forces, taken) = a_reward_term_on_the_walk("self_contact_cost", 0.002, "self_contact_force", |f| f);
    let touched = forces.iter().filter(|&&f| f > 0.0).count();
    assert!(touched > 100 && taken > 1.0, "the walk hardly touched a rail ({touched} steps, {taken} reward)");
}

#[test]
fn the_heading_cost_takes_the_turn_off_the_reward_and_leaves_the_physics_alone() {
    let (yaws, taken) = a_reward_term_on_the_walk("heading_cost", 0.05, "yaw", f64::abs);
    let turned = yaws.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    assert!(turned > 0.005 && taken > 0.01, "the walk never turned ({turned} rad at most, {taken} reward taken)");
}

#[test]
fn a_rail_clearance_lifts_the_inboard_upper_links_off_the_rails() {
    // The reference's inner rail plates and inboard upper links are coplanar,
    // so the walk rubs on them; a 2 mm gap leaves the walk almost rail-free
    // (docs/fidelity.md, session 21), and an episode's drawn clearance is its own.
    let mean_force = |pairs: &[(&str, Value)]| {
        let mut r = Run::new(pairs, 0);
        let mut sum = 0.0f64;
        let steps = r.run(&walk_action(), 3.0, |r| sum += f64::from(r.get("self_contact_force"))).unwrap();
        sum / steps as f64
    };
    let coplanar = mean_force(&[no_pushes()]);
    let gap = mean_force(&[no_pushes(), ("rail_clearance", Value::Number(0.002))]);
    eprintln!(
        "mean link-link force over 3 s of the walk: {coplanar:.1} N coplanar, {gap:.1} N with a 2 mm rail clearance"
    );
    assert!(coplanar > 10.0, "the coplanar rails carry {coplanar:.1} N");
    assert!(gap < 0.1 * coplanar, "a 2 mm gap still leaves {gap:.1} N of {coplanar:.1}");
    let drawn = Run::new(
        &[no_pushes(), ("rail_clearance", Value::Number(0.001)), ("randomize_rail_clearance", Value::Number(0.001))],
        7,
    );
    let c = drawn.get("episode_rail_clearance");
    assert!(c > 0.0 && c < 0.002 && c != 0.001, "episode_rail_clearance {c}");
}

/// The walk's chassis-upper link contacts after each control step, with the
/// touching hip's velocity relative to the chassis (rad/s), over `seconds`.
fn rail_hip_velocities(pairs: &[(&str, Value)], seconds: f64) -> Vec<f64> {
    let (mut env, mut rng, mut obs, mut info) = minitaur_at_reset(pairs);
    let names = robot::body_names();
    let mut out = Vec::new();
    for _ in 0..(seconds / 0.01).round() as usize {
        env.step(&walk_action(), &mut rng, &mut obs, &mut info);
        for (a, b, force, _, _) in env.robot().self_contacts() {
            let upper = if a == "chassis" {
                b
            } else if b == "chassis" {
                a
            } else {
                continue;
            };
            if force > 0.0 && upper.starts_with("upper_") {
                let i = names.iter().position(|n| *n == upper).unwrap() - 1;
                out.push(env.robot().motor_velocity(i));
            }
        }
    }
    out
}

#[test]
fn rail_stick_stops_a_hip_that_pushed_on_the_chassis() {
    // rail_stick = 1 removes the whole relative hip velocity after a physics
    // step with a chassis contact (docs/fidelity.md, session 22); without it
    // the rubbing hips keep moving.
    let rubbing = rail_hip_velocities(&[no_pushes()], 3.0);
    let stuck = rail_hip_velocities(&[no_pushes(), ("rail_stick", Value::Number(1.0))], 3.0);
    let fast = |v: &[f64]| v.iter().filter(|w| w.abs() > 0.5).count();
    eprintln!(
        "hips touching the chassis after a control step over 3 s of the walk: {} ({} above 0.5 rad/s) without, {} ({} above 0.5 rad/s) with rail_stick = 1",
        rubbing.len(),
        fast(&rubbing),
        stuck.len(),
        fast(&stuck)
    );
    assert!(rubbing.len() > 50 && fast(&rubbing) > 10, "the walk no longer rubs the rails with moving hips");
    assert!(stuck.len() > 50, "with rail_stick the walk hardly touches the rails ({})", stuck.len());
    let worst = stuck.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    assert!(worst < 1e-3, "a hip that pushed on the chassis still turns at {worst} rad/s");
}

#[test]
fn link_friction_and_rail_stick_are_drawn_per_episode() {
    let r = Run::new(
        &[
            no_pushes(),
            ("link_friction", Value::Number(1.0)),
            ("randomize_link_friction", Value::Number(0.5)),
            ("rail_stick", Value::Number(0.5)),
            ("randomize_rail_stick", Value::Number(0.5)),
        ],
        11,
    );
    let (f, s) = (r.get("episode_link_friction"), r.get("episode_rail_stick"));
    assert!(f > 0.5 && f < 1.5 && f != 1.0, "episode_link_friction {f}");
    assert!((0.0..=1.0).contains(&s) && s != 0.5, "episode_rail_stick {s}");
    // A rougher link contact changes the walk.
    let walk = |pairs: &[(&str, Value)]| {
        let mut r = Run::new(pairs, 0);
        r.run(&walk_action(), 1.0, |_| {}).unwrap();
        r.obs.clone()
    };
    assert_ne!(walk(&[no_pushes()]), walk(&[no_pushes(), ("link_friction", Value::Number(2.0))]));
}

#[test]
fn every_randomizable_key_is_in_the_docs_and_the_ppo_help() {
    // The hand-written lists of docs/environments.md and of the PPO script's
    // --randomize help follow RANDOMIZABLE (pmtg-ars builds its help from it).
    use pmtg_envs::minitaur::env::RANDOMIZABLE;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let ppo = std::fs::read_to_string(root.join("training/src/pmtg_train/ppo.py")).unwrap();
    let help: String = ppo.lines().skip_while(|l| !l.contains("\"--randomize\"")).take(4).collect();
    let docs = std::fs::read_to_string(root.join("docs/environments.md")).unwrap();
    let row = |start: &str| docs.lines().find(|l| l.starts_with(start)).unwrap_or_else(|| panic!("no {start} row"));
    let (per_episode, randomize) = (row("| (per episode) |"), row("| `randomize_friction`"));
    for key in RANDOMIZABLE {
        assert!(help.contains(key), "ppo.py's --randomize help does not list {key}");
        assert!(per_episode.contains(&format!("`{key}`")), "environments.md's per-episode row does not list {key}");
        assert!(randomize.contains(&format!("`randomize_{key}`")), "environments.md does not list randomize_{key}");
    }
}

/// The held robot (chassis fixed 1 m up, the reference's on-rack stand) with
/// every leg on a 3 Hz swing and extension sweep, as a walk TG drives them:
/// per motor, the RMS of motor angle minus target (rad) after the first
/// second, and the physics steps in which an upper link pushed on the chassis.
/// `rail_clearance` 0.000038 m makes the inner rail plates exactly coplanar
/// with the inboard upper links, as in the reference (0 overlaps them by
/// 0.038 mm: the unrolled boxes' rounded centres).
fn held_sweep(pairs: &[(&str, Value)], seconds: f64) -> ([f64; 8], usize) {
    let kind = MinitaurKind::new();
    let o: Overrides = pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect();
    let mut rc = pmtg_envs::minitaur::env::robot_config(&kind.schema().resolve(&o).unwrap()).unwrap();
    rc.fixed_base = true;
    rc.initial_height = 1.0;
    let dt = rc.physics_dt;
    let mut robot = Robot::new(rc);
    let (mut sq, mut n, mut pushing) = ([0.0; 8], 0usize, 0usize);
    for k in 0..(seconds / dt).round() as usize {
        let t = k as f64 * dt;
        let mut poses = [0.0; 8];
        for l in 0..4 {
            let phase = 2.0 * std::f64::consts::PI * (3.0 * t + 0.25 * l as f64);
            poses[2 * l] = 0.5 * phase.cos();
            poses[2 * l + 1] = 0.2 + 0.25 * phase.sin();
        }
        let targets = pmtg_envs::minitaur::leg::motor_targets(&poses);
        robot.step(&targets, None, [0.0; 3]);
        if t >= 1.0 {
            for (s, (a, b)) in sq.iter_mut().zip(robot.motor_angles().iter().zip(targets)) {
                *s += (a - b) * (a - b);
            }
            n += 1;
            pushing += usize::from(robot.self_contacts().iter().any(|(a, b, f, _, _)| {
                *f > 1.0 && (a == "chassis" || b == "chassis") && (a.starts_with("upper") || b.starts_with("upper"))
            }));
        }
    }
    (sq.map(|s| (s / n as f64).sqrt()), pushing)
}

/// The `rail_clearance` of the fixed rail contact (docs/fidelity.md session
/// 23): the inner rail plates 8 um from the inboard upper links (rapier's
/// distance there is 7.99e-6 m; 0.000030 would make them coplanar).
const COPLANAR_RAILS: f64 = 0.000038;

#[test]
fn without_contact_recycling_the_held_legs_swing_free_of_the_rails() {
    // The reference's held legs all track alike (the walk TG: 0.13-0.19 rad,
    // its back inboard chains 0.185 like the outboard ones), where rapier's
    // recycled rail contact held those two hips (0.47 / 0.55 rad:
    // `reference/scripts/session23/rack.py`, docs/fidelity.md session 23).
    let fixed = |recycling: bool| {
        [("contact_recycling", Value::Flag(recycling)), ("rail_clearance", Value::Number(COPLANAR_RAILS))]
    };
    let (free, free_pushing) = held_sweep(&fixed(false), 3.0);
    let (held, held_pushing) = held_sweep(&fixed(true), 3.0);
    eprintln!(
        "tracking rms without recycling {free:.3?} ({free_pushing} steps pushing), with {held:.3?} ({held_pushing})"
    );
    let outboard = free[0].max(free[1]).max(free[4]).max(free[5]);
    for m in [3, 6] {
        assert!(
            free[m] < 1.5 * outboard,
            "motor {m} tracks {:.3} rad against {outboard:.3} for the front legs",
            free[m]
        );
    }
    assert!(
        held[3].max(held[6]) > 1.5 * held[0].max(held[1]).max(held[4]).max(held[5]),
        "recycling no longer holds a hip: {held:.3?}"
    );
}

/// Mean |speed| (rad/s) of the back inboard hips (motors 3 and 6) after each
/// control step over `seconds` of the walk.
fn back_inboard_hip_speed(pairs: &[(&str, Value)], seconds: f64) -> f64 {
    let (mut env, mut rng, mut obs, mut info) = minitaur_at_reset(pairs);
    let (mut sum, mut n) = (0.0, 0usize);
    for _ in 0..(seconds / 0.01).round() as usize {
        env.step(&walk_action(), &mut rng, &mut obs, &mut info);
        sum += env.robot().motor_velocity(3).abs() + env.robot().motor_velocity(6).abs();
        n += 2;
    }
    sum / n as f64
}

#[test]
fn rail_stick_on_touch_brakes_the_hips_the_fixed_rail_contact_leaves_free() {
    // With the reference's rail geometry and no contact recycling the plates
    // seldom push, so rail_stick engaged by a push hardly acts; engaged by a
    // touch it stops the back inboard hips wherever their links lie on the
    // plates (docs/fidelity.md, session 23).
    let fixed = |trigger: &str| {
        back_inboard_hip_speed(
            &[
                no_pushes(),
                ("contact_recycling", Value::Flag(false)),
                ("rail_clearance", Value::Number(COPLANAR_RAILS)),
                ("rail_stick", Value::Number(1.0)),
                ("rail_stick_trigger", Value::Text(trigger.to_owned())),
            ],
            3.0,
        )
    };
    let (push, touch) = (fixed("push"), fixed("touch"));
    eprintln!(
        "back inboard hips' mean speed over 3 s of the walk, rail_stick 1: {push:.2} rad/s on a push, {touch:.2} on a touch"
    );
    assert!(touch < 0.7 * push, "on a touch the hips still turn at {touch:.2} rad/s against {push:.2}");
}

/// The overrides of Bullet's rail contact (`rail_manifold=bullet`) at a link
/// contact frequency, on the fixed rail contact (no contact recycling, the
/// plates 8 um from the links).
fn bullet_rails(manifold: &str, frequency: f64) -> Vec<(&'static str, Value)> {
    vec![
        ("contact_recycling", Value::Flag(false)),
        ("rail_clearance", Value::Number(COPLANAR_RAILS)),
        ("rail_manifold", Value::Text(manifold.to_owned())),
        ("self_contact_frequency", Value::Number(frequency)),
    ]
}

/// `seconds` of the walk on the ground without pushes, `each` called on the
/// robot after every control step; returns the number of steps.
fn walk_on_ground(pairs: &[(&str, Value)], seconds: f64, mut each: impl FnMut(&Robot)) -> usize {
    let mut pairs = pairs.to_vec();
    pairs.push(no_pushes());
    let (mut env, mut rng, mut obs, mut info) = minitaur_at_reset(&pairs);
    let steps = (seconds / 0.01).round() as usize;
    for _ in 0..steps {
        env.step(&walk_action(), &mut rng, &mut obs, &mut info);
        each(env.robot());
    }
    steps
}

/// Over `seconds` of the walk on the ground: the share of control steps in
/// which a back inboard upper link pushed on the chassis with over 1 N, and the
/// back inboard hips' mean |speed| (rad/s).
fn ground_rail_push(pairs: &[(&str, Value)], seconds: f64) -> (f64, f64) {
    let (mut pushed, mut speed) = (0usize, 0.0);
    let n = walk_on_ground(pairs, seconds, |r| {
        pushed += usize::from(r.self_contacts().iter().any(|(a, b, f, _, _)| {
            *f > 1.0
                && (a == "chassis" || b == "chassis")
                && [a, b].iter().any(|l| l.ends_with("back_left_R") || l.ends_with("back_right_L"))
        }));
        speed += r.motor_velocity(3).abs() + r.motor_velocity(6).abs();
    });
    (pushed as f64 / n as f64, speed / (2 * n) as f64)
}

/// Bullet's rail points (the rail contact at 30 Hz) with the stale trigger,
/// and one more key.
fn stale_rails(key: &'static str, value: f64) -> Vec<(&'static str, Value)> {
    let mut pairs = bullet_rails("bullet", 30.0);
    pairs.push(("rail_stick_trigger", Value::Text("stale".to_owned())));
    pairs.push((key, Value::Number(value)));
    pairs
}

#[test]
fn bullet_rail_contacts_brake_the_hips_on_the_ground_and_leave_them_free_in_the_air() {
    // The reference's rail force is Bullet's persistent manifold: points kept
    // with their world normals, which a rolling chassis tilts
    // (reference/scripts/session24/rail_manifold.py): on the ground its back
    // inboard links push in 13-33% of steps, held in the air in none, where
    // they track like the other chains (docs/fidelity.md, session 24).
    let (held, held_pushing) = held_sweep(&bullet_rails("bullet", 600.0), 3.0);
    let outboard = held[0].max(held[1]).max(held[4]).max(held[5]);
    eprintln!("held, bullet rail contacts: tracking rms {held:.3?}, pushing in {held_pushing} physics steps");
    for m in [3, 6] {
        assert!(held[m] < 1.5 * outboard, "held: motor {m} tracks {:.3} rad against {outboard:.3}", held[m]);
    }
    let (fresh, fresh_speed) = ground_rail_push(&bullet_rails("fresh", 600.0), 3.0);
    let (bullet, bullet_speed) = ground_rail_push(&bullet_rails("bullet", 600.0), 3.0);
    eprintln!(
        "on the ground: back inboard links push in {fresh:.2} of control steps with fresh contacts ({fresh_speed:.2} rad/s), {bullet:.2} with Bullet's ({bullet_speed:.2} rad/s)"
    );
    assert!(
        bullet > 0.1 && bullet > 3.0 * fresh,
        "Bullet's points push in {bullet:.2} of steps, fresh ones in {fresh:.2}"
    );
    assert!(
        bullet_speed < fresh_speed,
        "the hips turn at {bullet_speed:.2} rad/s with Bullet's points, {fresh_speed:.2} without"
    );
}

#[test]
fn bullet_rail_contacts_need_contact_recycling_off() {
    let kind = MinitaurKind::new();
    let o: Overrides = [("rail_manifold".to_owned(), Value::Text("bullet".to_owned()))].into_iter().collect();
    let err = Minitaur::new(&kind.schema().resolve(&o).unwrap()).unwrap_err().to_string();
    assert!(err.contains("rail_manifold") && err.contains("contact_recycling=false"), "{err}");
}

#[test]
fn the_stale_rail_brake_holds_the_hips_on_the_ground_and_not_in_the_air() {
    // rail_brake_torque engaged by Bullet's stale rail points: the reference's
    // hips stick in its forced steps (0.0-0.3 rad/s) on the ground, and held in
    // the air swing like the other chains (docs/fidelity.md, session 24).
    let braked = |torque: f64| stale_rails("rail_brake_torque", torque);
    let (held, _) = held_sweep(&braked(8.0), 3.0);
    let outboard = held[0].max(held[1]).max(held[4]).max(held[5]);
    for m in [3, 6] {
        assert!(held[m] < 1.5 * outboard, "held: motor {m} tracks {:.3} rad against {outboard:.3}", held[m]);
    }
    let (_, free) = ground_rail_push(&braked(0.0), 3.0);
    let (_, stuck) = ground_rail_push(&braked(8.0), 3.0);
    eprintln!(
        "held, braked: tracking rms {held:.3?}; on the ground the back inboard hips turn at {free:.2} rad/s unbraked, {stuck:.2} braked"
    );
    assert!(stuck < 0.8 * free, "braked, the hips still turn at {stuck:.2} rad/s against {free:.2}");
}

#[test]
fn the_yaw_observation_ends_the_observation_with_the_chassis_heading() {
    // yaw_observation appends the heading after every other element
    // (docs/fidelity.md, session 25), as the reference mirror does.
    let base =
        [no_pushes(), ("speed_observation_tau", Value::Number(0.3)), ("speed_integral_limit", Value::Number(0.3))];
    let (plain, ..) = minitaur_at_reset(&base);
    let mut pairs = base.to_vec();
    pairs.push(("yaw_observation", Value::Flag(true)));
    let (mut env, mut rng, mut obs, mut info) = minitaur_at_reset(&pairs);
    let (dim, plain_dim) = (env.spec().observation.dim(), plain.spec().observation.dim());
    assert_eq!(dim, plain_dim + 1);
    assert_eq!(env.spec().observation.element_names.last().map(String::as_str), Some("yaw"));
    assert_eq!(env.spec().observation.element_names[..plain_dim], plain.spec().observation.element_names[..]);
    let mut turned = 0.0f32;
    for _ in 0..300 {
        // A swing offset on one side's legs turns the robot.
        let mut a = walk_action();
        a[0] = 0.1;
        a[2] = 0.1;
        env.step(&a, &mut rng, &mut obs, &mut info);
        assert_eq!(obs[dim - 1], env.robot().yaw() as f32);
        turned = turned.max(obs[dim - 1].abs());
    }
    assert!(turned > 0.01, "the heading never moved ({turned} rad)");
}

/// Over `seconds` of the walk on the ground: the share of control steps
/// after which a back inboard hip engages the rails.
fn ground_rail_engaged(pairs: &[(&str, Value)], seconds: f64) -> f64 {
    let mut engaged = 0usize;
    let steps = walk_on_ground(pairs, seconds, |r| {
        let e = r.rail_engaged_hips();
        engaged += usize::from(e[3] || e[6]);
    });
    engaged as f64 / steps as f64
}

#[test]
fn a_deeper_stale_depth_engages_the_rails_less_often() {
    // The reference's kept rail points carry force only from 5-10 um deep
    // (docs/fidelity.md, session 25): rail_stale_depth sets where the stale
    // trigger engages, and at its bound (0.1 mm) a point never gets there.
    let at = |depth: f64| ground_rail_engaged(&stale_rails("rail_stale_depth", depth), 3.0);
    let (shallow, deep, never) = (at(1e-6), at(8e-6), at(1e-4));
    eprintln!("engaged after a control step: {shallow:.2} at 1 um, {deep:.2} at 8 um, {never:.2} at 0.1 mm");
    assert!(shallow > 0.05, "at 1 um the back inboard hips engage after only {shallow:.2} of steps");
    assert!(deep < 0.8 * shallow, "at 8 um they engage after {deep:.2} of steps against {shallow:.2} at 1 um");
    assert!(never < 0.25 * shallow, "at 0.1 mm they engage after {never:.2} of steps");
}

#[test]
fn the_in_step_stale_test_engages_less_often_than_after_the_step() {
    // Tested at the bodies' poses after the step, a kept point also carries
    // the step's own motion along its stored normal; tested where the step's
    // narrow phase saw it (where Bullet's solver pushes), it engages 2-10 times
    // less often on the same TG (docs/fidelity.md, session 26).
    let mut in_step = stale_rails("rail_stale_depth", 1e-6);
    in_step.push(("rail_stale_test", Value::Text("in_step".to_owned())));
    let (after, during) =
        (ground_rail_engaged(&stale_rails("rail_stale_depth", 1e-6), 3.0), ground_rail_engaged(&in_step, 3.0));
    eprintln!("engaged after a control step: {after:.2} tested after the step, {during:.2} in it");
    assert!(during > 0.0, "in_step never engages");
    assert!(during < 0.7 * after, "in_step engages after {during:.2} of steps against {after:.2}");
    // It needs the stale trigger.
    let kind = MinitaurKind::new();
    let o: Overrides = [("rail_stale_test".to_owned(), Value::Text("in_step".to_owned()))].into_iter().collect();
    let err = Minitaur::new(&kind.schema().resolve(&o).unwrap()).unwrap_err().to_string();
    assert!(err.contains("rail_stale_test") && err.contains("rail_stick_trigger=stale"), "{err}");
}

#[test]
fn the_stale_lead_runs_the_in_step_test_towards_the_after_step_one() {
    // rail_stale_lead blends each rail pair's deepest kept point from the
    // step's own poses (0: in_step) to the bodies' poses after the step (1:
    // the after-step test on the pairs the step visited); with the 8 N m brake
    // the reference's walk-s2 share lies between the two (docs/fidelity.md,
    // session 27).
    let mut in_step = stale_rails("rail_stale_depth", 1e-6);
    in_step.push(("rail_stale_test", Value::Text("in_step".to_owned())));
    let at = |lead: f64| {
        let mut pairs = in_step.clone();
        pairs.push(("rail_stale_lead", Value::Number(lead)));
        ground_rail_engaged(&pairs, 3.0)
    };
    let (zero, half, one) = (at(0.0), at(0.5), at(1.0));
    let (during, after) =
        (ground_rail_engaged(&in_step, 3.0), ground_rail_engaged(&stale_rails("rail_stale_depth", 1e-6), 3.0));
    eprintln!(
        "engaged after a control step: lead 0 {zero:.3}, 0.5 {half:.3}, 1 {one:.3}; in_step {during:.3}, after_step {after:.3}"
    );
    assert_eq!(zero.to_bits(), during.to_bits(), "lead 0 is not the in-step test");
    assert!(zero < half && half < one, "the share does not grow with the lead: {zero:.3}, {half:.3}, {one:.3}");
    assert!(
        (one - after).abs() <= 0.05 * after,
        "lead 1 engages after {one:.3} of steps, the after-step test {after:.3}"
    );
    // It needs the in-step test, set or randomised.
    let kind = MinitaurKind::new();
    for key in ["rail_stale_lead", "randomize_rail_stale_lead"] {
        let o: Overrides = stale_rails(key, 0.5).into_iter().map(|(k, v)| (k.to_owned(), v)).collect();
        let err = Minitaur::new(&kind.schema().resolve(&o).unwrap()).unwrap_err().to_string();
        assert!(err.contains("rail_stale_lead") && err.contains("rail_stale_test=in_step"), "{key}: {err}");
    }
}

#[test]
fn the_stale_trigger_needs_bullet_rail_contacts() {
    let kind = MinitaurKind::new();
    let o: Overrides = [
        ("contact_recycling".to_owned(), Value::Flag(false)),
        ("rail_stick_trigger".to_owned(), Value::Text("stale".to_owned())),
    ]
    .into_iter()
    .collect();
    let err = Minitaur::new(&kind.schema().resolve(&o).unwrap()).unwrap_err().to_string();
    assert!(err.contains("rail_stick_trigger") && err.contains("rail_manifold=bullet"), "{err}");
}

#[test]
fn bullets_point_source_needs_bullet_rail_contacts_and_walks_with_them() {
    let kind = MinitaurKind::new();
    let with =
        |pairs: &[(&str, Value)]| -> Overrides { pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect() };
    let o = with(&[("contact_recycling", Value::Flag(false)), ("rail_point_source", Value::Text("bullet".into()))]);
    let err = Minitaur::new(&kind.schema().resolve(&o).unwrap()).unwrap_err().to_string();
    assert!(err.contains("rail_point_source") && err.contains("rail_manifold=bullet"), "{err}");
    // With Bullet's rail points, both sources keep points on the ground, and they differ.
    let mut heights = Vec::new();
    for source in ["solver", "bullet"] {
        let (mut env, mut rng, mut obs, mut info) = minitaur_at_reset(&[
            no_pushes(),
            ("contact_recycling", Value::Flag(false)),
            ("rail_clearance", Value::Number(0.000038)),
            ("rail_manifold", Value::Text("bullet".into())),
            ("rail_point_source", Value::Text(source.into())),
        ]);
        let mut stored = 0;
        for _ in 0..300 {
            env.step(&walk_action(), &mut rng, &mut obs, &mut info);
            stored = stored.max(env.robot().stored_rail_points());
        }
        assert!(stored > 0, "{source}: no rail point kept");
        heights.push(env.robot().base_position()[2]);
    }
    assert_ne!(heights[0], heights[1], "the point source changes the walk");
}
