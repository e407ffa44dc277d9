//! `pmtg-fidelity`: runs this project's Minitaur through the experiments of
//! the cross-simulator suite (`reference/`) and prints the results as JSON on
//! standard output, for the suite to hold against PyBullet's MinitaurGymEnv.
//!
//! * `motor-step`: motors step by `--delta` from pi/2 (chassis held or free).
//! * `stand`: every leg at one extension; the settled chassis height.
//! * `trace`: an episode of the `minitaur` env, zero or seeded random actions,
//!   every control step's leg poses, motor targets, TG parameters, base
//!   position, roll, pitch and fall flag.
//! * `replay`: given motor targets per control step (a JSON list of 8-vectors
//!   on standard input), the robot alone (no env, no pushes), chassis held or
//!   free, every control step's motor angles, velocities and torques, contacts,
//!   and the share of its physics steps each hip engaged the rails in.
//! * `rail-replay`: given recorded box poses per physics step (the reference's
//!   rail plates and inboard upper links, `reference/scripts/session26/
//!   rail_poses.py`), this model's Bullet-style rail points run on exactly
//!   that motion: per step and link, stale or not, points kept, deepest.
//!
//! Every command takes the env's config keys (`--set key=value`, repeatable;
//! `--config-file` with an `[env]` table, as `pmtg-ars` writes them), so the
//! model being probed is the one the env builds.

use std::f64::consts::FRAC_PI_2;
use std::path::PathBuf;

use clap::{Parser, Subcommand};
use pmtg_core::rng::Rng;
use pmtg_core::{Config, Env, EnvKind, Overrides, Value};
use pmtg_envs::minitaur::env::{Minitaur, MinitaurKind, robot_config};
use pmtg_envs::minitaur::leg;
use pmtg_envs::minitaur::robot::Robot;
use serde_json::{Value as Json, json};

#[derive(Parser, Debug)]
#[command(name = "pmtg-fidelity", about = "Probes of this project's Minitaur, as JSON, for the cross-simulator suite")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args, Debug, Clone)]
struct ConfigArgs {
    /// A TOML file whose `[env]` table holds config overrides.
    #[arg(long)]
    config_file: Option<PathBuf>,
    /// One config override `key=value` (repeatable; after the file).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Step motors by `--delta` rad from pi/2 and record every physics step.
    MotorStep {
        #[command(flatten)]
        config: ConfigArgs,
        /// Motors to step (motor order 0..7), comma separated.
        #[arg(long, value_delimiter = ',', default_value = "0")]
        motors: Vec<usize>,
        /// Step size (rad); positive raises the motor angle.
        #[arg(long, default_value_t = 0.3)]
        delta: f64,
        /// Hold the chassis fixed (the reference's on-rack stand).
        #[arg(long)]
        held: bool,
        /// Time standing at pi/2 before the step (s).
        #[arg(long, default_value_t = 0.2)]
        before: f64,
        /// Recorded time after the step (s).
        #[arg(long, default_value_t = 0.2)]
        seconds: f64,
    },
    /// Stand with every leg at `--extension` (swing 0) and report the height.
    Stand {
        #[command(flatten)]
        config: ConfigArgs,
        /// Leg extension (rad) of every leg; 0 is all motors at pi/2.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        extension: f64,
        /// Standing time (s).
        #[arg(long, default_value_t = 3.0)]
        seconds: f64,
    },
    /// Control steps per second of one env in-process on one thread (the
    /// zero action: the open-loop TG), for the benchmark beside the reference.
    Bench {
        #[command(flatten)]
        config: ConfigArgs,
        /// Control steps to time.
        #[arg(long, default_value_t = 2000)]
        steps: u32,
    },
    /// One episode of the env, recorded every control step.
    Trace {
        #[command(flatten)]
        config: ConfigArgs,
        /// Episode seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Seeded uniform random actions within the action bounds, scaled by
        /// `--action-scale` (default: the zero action, the open-loop TG).
        #[arg(long)]
        random_actions: Option<u64>,
        /// Scale of the random actions (a fraction of the bounds).
        #[arg(long, default_value_t = 1.0)]
        action_scale: f64,
    },
    /// Replay motor targets (a JSON list of 8-vectors, one per control step,
    /// on standard input) on the robot alone, after `--settle` s at pi/2.
    Replay {
        #[command(flatten)]
        config: ConfigArgs,
        /// Hold the chassis fixed 1 m up (the reference's on-rack stand).
        #[arg(long)]
        held: bool,
        /// Time standing at pi/2 before the replay (s).
        #[arg(long, default_value_t = 0.5)]
        settle: f64,
        /// Also write the back inboard upper links' and their rail plates'
        /// box poses before every physics step to this file, in
        /// `rail_poses.py`'s format (`force`: 1 where the hip engaged after
        /// the step), for `rail-replay` and for comparing the motion.
        #[arg(long)]
        rail_poses: Option<PathBuf>,
    },
    /// Run this model's Bullet-style rail points (`rail_manifold=bullet`) on
    /// recorded motion: a JSON file from `rail_poses.py` with `pairs` (motor ->
    /// [link, rail]), `sizes` (link -> its boxes' full extents) and `steps`
    /// (each with `poses`: link -> each box's world pose before the step).
    RailReplay {
        /// The recorded poses (JSON).
        poses: PathBuf,
        /// `rail_stale_depth` (m).
        #[arg(long, default_value_t = pmtg_envs::minitaur::manifold::STALE_DEPTH)]
        depth: f64,
        /// `contact_prediction_distance` (m).
        #[arg(long, default_value_t = 0.002)]
        prediction_distance: f64,
        /// How far apart (m) rapier's fresh points may be and still count as
        /// found (the robot's is 1e-5, for plates 8 um off the links; Bullet
        /// finds a box pair's points only where the boxes overlap).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        found_within: f64,
        /// Where fresh points come from: `solver` (rapier's reduced solver
        /// contacts, session 24) or `bullet` (the full polygon culled as
        /// Bullet's box-box detector does).
        #[arg(long, default_value = "solver")]
        source: String,
        /// Physics step (s).
        #[arg(long, default_value_t = 0.002)]
        dt: f64,
    },
}

/// `rail-replay`: the recorded boxes as replay bodies, in the file's order
/// (each motor's link boxes, then its rail's), and per motor the steps'
/// findings over its link's boxes.
fn rail_replay(
    path: &PathBuf,
    depth: f64,
    prediction_distance: f64,
    found_within: f64,
    source: &str,
    dt: f64,
) -> Result<Json, String> {
    use pmtg_envs::minitaur::manifold::{PointSource, ReplayBox, replay_rail_contacts};
    let point_source =
        PointSource::from_name(source).ok_or_else(|| format!("--source: {source:?} is not one of solver, bullet"))?;
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let doc: Json = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let bad = |what: &str| format!("{}: {what}", path.display());
    let pairs = doc["pairs"].as_object().ok_or_else(|| bad("no `pairs` object"))?;
    let f32s = |v: &Json, n: usize, what: &str| -> Result<Vec<f32>, String> {
        let a = v.as_array().filter(|a| a.len() == n).ok_or_else(|| bad(&format!("{what}: not {n} numbers")))?;
        a.iter().map(|x| x.as_f64().map(|x| x as f32).ok_or_else(|| bad(&format!("{what}: not a number")))).collect()
    };
    // (motor, link name, rail?, box index within its link)
    let mut order: Vec<(String, String, bool, usize)> = Vec::new();
    let mut boxes = Vec::new();
    for (motor, pr) in pairs {
        let names = pr.as_array().filter(|a| a.len() == 2).ok_or_else(|| bad("a pair is not [link, rail]"))?;
        for (j, rail) in [(0, false), (1, true)] {
            let name = names[j].as_str().ok_or_else(|| bad("a pair's name is not a string"))?;
            let sizes = doc["sizes"][name].as_array().ok_or_else(|| bad(&format!("no sizes for {name}")))?;
            for (b, size) in sizes.iter().enumerate() {
                let full = f32s(size, 3, &format!("sizes.{name}"))?;
                boxes.push(ReplayBox { half_extents: [full[0] / 2.0, full[1] / 2.0, full[2] / 2.0], rail });
                order.push((motor.clone(), name.to_owned(), rail, b));
            }
        }
    }
    let steps = doc["steps"].as_array().ok_or_else(|| bad("no `steps` list"))?;
    let mut poses = Vec::with_capacity(steps.len());
    for (k, s) in steps.iter().enumerate() {
        let mut row = Vec::with_capacity(order.len());
        for (_, name, _, b) in &order {
            let p = f32s(&s["poses"][name][*b], 7, &format!("steps[{k}].poses.{name}[{b}]"))?;
            row.push([p[0], p[1], p[2], p[3], p[4], p[5], p[6]]);
        }
        poses.push(row);
    }
    let found = replay_rail_contacts(
        &boxes,
        &poses,
        depth as f32,
        point_source,
        found_within as f32,
        prediction_distance as f32,
        dt as f32,
    )?;
    let mut motors = serde_json::Map::new();
    for motor in pairs.keys() {
        let mine: Vec<usize> =
            order.iter().enumerate().filter(|(_, o)| &o.0 == motor && !o.2).map(|(i, _)| i).collect();
        let stale: Vec<bool> = found.iter().map(|r| mine.iter().any(|&i| r.stale[i])).collect();
        let points: Vec<usize> = found.iter().map(|r| mine.iter().map(|&i| r.points[i]).sum()).collect();
        let deepest: Vec<Json> = found
            .iter()
            .map(|r| {
                let d = mine.iter().map(|&i| r.deepest[i]).fold(f32::INFINITY, f32::min);
                if d.is_finite() { json!(d) } else { Json::Null }
            })
            .collect();
        let kept: Vec<Vec<[f32; 11]>> =
            found.iter().map(|r| mine.iter().flat_map(|&i| r.kept[i].iter().copied()).collect()).collect();
        motors.insert(motor.clone(), json!({"stale": stale, "points": points, "deepest": deepest, "kept": kept}));
    }
    Ok(
        json!({"depth": depth, "source": source, "found_within": found_within, "prediction_distance": prediction_distance, "steps": found.len(), "motors": motors}),
    )
}

fn resolve(args: &ConfigArgs, extra: &[(&str, Value)]) -> Result<Config, String> {
    let mut o = Overrides::new();
    if let Some(p) = &args.config_file {
        let text = std::fs::read_to_string(p).map_err(|e| format!("--config-file {}: {e}", p.display()))?;
        let doc: toml::Table = toml::from_str(&text).map_err(|e| format!("--config-file {}: {e}", p.display()))?;
        if let Some(toml::Value::Table(env)) = doc.get("env") {
            for (k, v) in env {
                o.insert(k.clone(), toml_value(k, v)?);
            }
        }
    }
    for (k, v) in extra {
        o.insert((*k).to_owned(), v.clone());
    }
    pmtg_core::config::parse_overrides(&args.set, "--set", &mut o)?;
    MinitaurKind::new().schema().resolve(&o).map_err(|e| e.to_string())
}

fn toml_value(key: &str, v: &toml::Value) -> Result<Value, String> {
    Ok(match v {
        toml::Value::Float(f) => Value::Number(*f),
        toml::Value::Integer(i) => Value::Integer(*i),
        toml::Value::Boolean(b) => Value::Flag(*b),
        toml::Value::String(s) => Value::Text(s.clone()),
        other => return Err(format!("config {key}: unsupported TOML value {other}")),
    })
}

/// The robot alone, chassis held 1 m up (the reference's on-rack stand) or
/// free, after `seconds` with every motor at pi/2; and its physics step (s).
fn robot_at_rest(c: &Config, held: bool, seconds: f64) -> Result<(Robot, f64), String> {
    let mut rc = robot_config(c).map_err(|e| e.to_string())?;
    rc.fixed_base = held;
    if held {
        rc.initial_height = 1.0;
    }
    let dt = rc.physics_dt;
    let mut robot = Robot::new(rc);
    for _ in 0..(seconds / dt).round() as usize {
        robot.step(&[FRAC_PI_2; 8], None, [0.0; 3]);
    }
    Ok((robot, dt))
}

fn motor_step(c: &Config, motors: &[usize], delta: f64, held: bool, before: f64, seconds: f64) -> Result<Json, String> {
    if let Some(m) = motors.iter().find(|&&m| m >= 8) {
        return Err(format!("--motors: {m} is not a motor index (0..7)"));
    }
    let (mut robot, dt) = robot_at_rest(c, held, before)?;
    let mut targets = [FRAC_PI_2; 8];
    for &m in motors {
        targets[m] += delta;
    }
    let (mut t, mut angles, mut torques) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..(seconds / dt).round() as usize {
        let tau = robot.step(&targets, None, [0.0; 3]);
        t.push((k + 1) as f64 * dt);
        angles.push(robot.motor_angles().to_vec());
        torques.push(tau.to_vec());
    }
    Ok(json!({"dt": dt, "motors": motors, "delta": delta, "held": held, "t": t, "angles": angles, "torques": torques}))
}

fn stand(c: &Config, extension: f64, seconds: f64) -> Result<Json, String> {
    let rc = robot_config(c).map_err(|e| e.to_string())?;
    let dt = rc.physics_dt;
    let mut robot = Robot::new(rc);
    let targets = leg::motor_targets(&[0.0, extension, 0.0, extension, 0.0, extension, 0.0, extension]);
    let mut heights = Vec::new();
    for k in 0..(seconds / dt).round() as usize {
        robot.step(&targets, None, [0.0; 3]);
        if (k + 1) % 5 == 0 {
            heights.push(robot.base_position()[2]);
        }
    }
    Ok(
        json!({"extension": extension, "seconds": seconds, "height": robot.base_position()[2], "heights_every_10ms": heights, "up_z": robot.up_z()}),
    )
}

fn bench(c: &Config, steps: u32) -> Result<Json, String> {
    let mut env = Minitaur::new(c).map_err(|e| e.to_string())?;
    let spec = env.spec().clone();
    let mut rng = Rng::new(0);
    let mut obs = vec![0.0f32; spec.observation.dim()];
    let mut info = vec![0.0f32; spec.info_keys.len()];
    let action = vec![0.0f32; spec.action.dim()];
    env.reset(&mut rng, &mut obs, &mut info);
    let (mut resets, mut done) = (0u32, 0u32);
    let t0 = std::time::Instant::now();
    while done < steps {
        let tr = env.step(&action, &mut rng, &mut obs, &mut info);
        done += 1;
        if tr.terminated || tr.truncated {
            env.reset(&mut rng, &mut obs, &mut info);
            resets += 1;
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    Ok(json!({"steps": steps, "seconds": secs, "steps_per_second": f64::from(steps) / secs, "resets": resets}))
}

fn trace(c: &Config, seed: u64, random_actions: Option<u64>, scale: f64) -> Result<Json, String> {
    let mut env = Minitaur::new(c).map_err(|e| e.to_string())?;
    let spec = env.spec().clone();
    let keys = spec.info_keys.clone();
    let idx = |name: &str| keys.iter().position(|k| k == name).expect("info key");
    let mut rng = Rng::new(seed);
    let mut obs = vec![0.0f32; spec.observation.dim()];
    let mut info = vec![0.0f32; keys.len()];
    env.reset(&mut rng, &mut obs, &mut info);
    let x0 = info[idx("distance")];
    let mut action_rng = random_actions.map(Rng::new);
    let mut action = vec![0.0f32; spec.action.dim()];
    let mut rows = Vec::new();
    let names = [
        "forward_speed",
        "target_speed",
        "tg_frequency",
        "tg_amplitude",
        "tg_height",
        "tg_phase",
        "distance",
        "body_height",
        "yaw",
        "self_contact_force",
        "push_force",
    ];
    for step in 0..spec.max_episode_steps {
        if let Some(r) = action_rng.as_mut() {
            for (i, a) in action.iter_mut().enumerate() {
                let (lo, hi) = (f64::from(spec.action.low[i]), f64::from(spec.action.high[i]));
                let mid = (lo + hi) / 2.0;
                *a = (mid + scale * (r.range(lo, hi) - mid)) as f32;
            }
        }
        let tr = env.step(&action, &mut rng, &mut obs, &mut info);
        let u: Vec<f64> = (0..4)
            .flat_map(|l| {
                [f64::from(info[idx(&format!("swing_{l}"))]), f64::from(info[idx(&format!("extension_{l}"))])]
            })
            .collect();
        let targets: Vec<f64> = (0..4).flat_map(|l| leg::motor_angles(l, u[2 * l], u[2 * l + 1])).collect();
        let mut row = serde_json::Map::new();
        row.insert("step".into(), json!(step + 1));
        row.insert("action".into(), json!(action));
        row.insert("obs".into(), json!(obs));
        row.insert("reward".into(), json!(tr.reward));
        row.insert("u".into(), json!(u));
        row.insert("targets".into(), json!(targets));
        row.insert("motor_angles".into(), json!(env.robot().motor_angles()));
        row.insert("feet".into(), json!(env.robot().foot_positions()));
        row.insert("ground_forces".into(), json!(env.robot().ground_normal_forces()));
        row.insert("self_contacts".into(), json!(env.robot().self_contacts()));
        row.insert("knees".into(), json!(env.robot().knee_positions()));
        for n in names {
            row.insert(n.into(), json!(info[idx(n)]));
        }
        row.insert("fell".into(), json!(tr.terminated));
        rows.push(Json::Object(row));
        if tr.terminated || tr.truncated {
            break;
        }
    }
    let config: serde_json::Map<String, Json> = c
        .values()
        .iter()
        .map(|(k, v)| {
            let j = match v {
                Value::Number(f) => json!(f),
                Value::Integer(i) => json!(i),
                Value::Flag(b) => json!(b),
                Value::Text(s) => json!(s),
            };
            (k.clone(), j)
        })
        .collect();
    Ok(json!({"seed": seed, "x0": x0, "control_dt": spec.control_dt, "config": config, "rows": rows}))
}

fn replay(c: &Config, held: bool, settle: f64, rail_poses: Option<&PathBuf>) -> Result<Json, String> {
    let mut text = String::new();
    std::io::Read::read_to_string(&mut std::io::stdin(), &mut text).map_err(|e| format!("standard input: {e}"))?;
    let targets: Vec<[f64; 8]> =
        serde_json::from_str(&text).map_err(|e| format!("standard input: not a JSON list of 8-vectors: {e}"))?;
    let (mut robot, dt) = robot_at_rest(c, held, settle)?;
    if rail_poses.is_some() && robot.rail_boxes(3).is_empty() {
        return Err("--rail-poses needs rail_manifold=bullet".to_owned());
    }
    // The settings check that control_dt is a whole multiple of physics_dt.
    let repeat = (c.number("control_dt") / dt).round() as usize;
    let mut rows = Vec::with_capacity(targets.len());
    const RAIL_HIPS: [usize; 2] = [3, 6];
    let mut pose_steps = Vec::new();
    for t in &targets {
        let mut tau = [0.0; 8];
        let mut engaged = [0.0; 8];
        for _ in 0..repeat {
            for (e, on) in engaged.iter_mut().zip(robot.rail_engaged_hips()) {
                *e += f64::from(u8::from(on)) / repeat as f64;
            }
            let before: Vec<Vec<([f32; 3], [f32; 7])>> = if rail_poses.is_some() {
                RAIL_HIPS.iter().map(|&h| robot.rail_boxes(h)).collect()
            } else {
                Vec::new()
            };
            let s = robot.step(t, None, [0.0; 3]);
            if rail_poses.is_some() {
                let after = robot.rail_engaged_hips();
                let mut poses = serde_json::Map::new();
                let mut pairs = serde_json::Map::new();
                for (&h, boxes) in RAIL_HIPS.iter().zip(&before) {
                    poses.insert(format!("upper{h}"), json!([boxes.first().map(|b| b.1)]));
                    poses.insert(format!("rails{h}"), json!(boxes.iter().skip(1).map(|b| b.1).collect::<Vec<_>>()));
                    pairs.insert(
                        h.to_string(),
                        json!({"force": f64::from(u8::from(after[h])), "points": 0, "min_distance": null, "detail": []}),
                    );
                }
                pose_steps.push(json!({"poses": poses, "pairs": pairs}));
            }
            for (a, b) in tau.iter_mut().zip(s) {
                *a += b / repeat as f64;
            }
        }
        let vel: Vec<f64> = (0..8).map(|i| robot.motor_velocity(i)).collect();
        rows.push(json!({"motor_angles": robot.motor_angles(), "motor_velocities": vel, "torques": tau,
            "imu": robot.imu(), "base": robot.base_position(), "ground_forces": robot.ground_normal_forces(),
            "self_contact_force": robot.self_contact_force(), "self_contacts": robot.self_contacts(),
            "rail_engaged": engaged}));
    }
    if let Some(path) = rail_poses {
        let mut sizes = serde_json::Map::new();
        let mut pairs = serde_json::Map::new();
        for h in RAIL_HIPS {
            let boxes = robot.rail_boxes(h);
            let full = |b: &([f32; 3], [f32; 7])| [2.0 * b.0[0], 2.0 * b.0[1], 2.0 * b.0[2]];
            sizes.insert(format!("upper{h}"), json!([full(&boxes[0])]));
            sizes.insert(format!("rails{h}"), json!(boxes.iter().skip(1).map(full).collect::<Vec<_>>()));
            pairs.insert(h.to_string(), json!([format!("upper{h}"), format!("rails{h}")]));
        }
        let doc = json!({"tg": "this model", "pairs": pairs, "sizes": sizes, "steps": pose_steps});
        std::fs::write(path, doc.to_string()).map_err(|e| format!("--rail-poses {}: {e}", path.display()))?;
    }
    Ok(json!({"dt": dt, "action_repeat": repeat, "held": held, "rows": rows}))
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::MotorStep { config, motors, delta, held, before, seconds } => {
            resolve(config, &[]).and_then(|c| motor_step(&c, motors, *delta, *held, *before, *seconds))
        }
        Command::Stand { config, extension, seconds } => {
            resolve(config, &[]).and_then(|c| stand(&c, *extension, *seconds))
        }
        Command::Bench { config, steps } => resolve(config, &[]).and_then(|c| bench(&c, *steps)),
        Command::Trace { config, seed, random_actions, action_scale } => {
            resolve(config, &[]).and_then(|c| trace(&c, *seed, *random_actions, *action_scale))
        }
        Command::Replay { config, held, settle, rail_poses } => {
            resolve(config, &[]).and_then(|c| replay(&c, *held, *settle, rail_poses.as_ref()))
        }
        Command::RailReplay { poses, depth, prediction_distance, found_within, source, dt } => {
            rail_replay(poses, *depth, *prediction_distance, *found_within, source, *dt)
        }
    };
    match result {
        Ok(j) => {
            #[allow(clippy::print_stdout)]
            {
                println!("{j}");
            }
        }
        Err(e) => {
            eprintln!("pmtg-fidelity: {e}");
            std::process::exit(2);
        }
    }
}
