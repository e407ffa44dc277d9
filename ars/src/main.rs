//! `pmtg-ars`: train a linear PMTG policy with ARS, and evaluate it.
//!
//! `pmtg-ars train` runs in-process by default (no server to start); with
//! `--target HOST:PORT` (repeatable) the rollouts run on pmtg-servers.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Parser, Subcommand};
use pmtg_ars::backend::{Backend, InProcess, Remote};
use pmtg_ars::policy::{Output, PolicyFile, write_atomic};
use pmtg_ars::trainer::{Eval, Hyper, TrainState};
use pmtg_core::config::parse_overrides;
use pmtg_core::{Overrides, Value};

#[derive(Debug, Parser)]
#[command(version, about = "Augmented Random Search for linear PMTG policies")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Train a policy (in-process unless --target is given).
    Train(TrainArgs),
    /// Run a saved policy for one episode and write its summary and trace.
    Eval(EvalArgs),
    /// Draw learning curves (median and min-max band per series) as PNG.
    Plot(PlotArgs),
    /// Optimise the Minitaur TG open loop (no policy) for forward progress
    /// without falling; writes a TOML [env] table for `train --config-file`.
    OptimizeTg(OptimizeTgArgs),
}

#[derive(Debug, clap::Args)]
struct OptimizeTgArgs {
    /// Base env config KEY=VALUE (repeatable), e.g. --config gait=bound.
    #[arg(long = "config", value_name = "KEY=VALUE")]
    config: Vec<String>,
    /// A TOML file whose [env] table is the base config (flags override it).
    #[arg(long)]
    config_file: Option<PathBuf>,
    /// Keep this key at its base value instead of searching it (repeatable):
    /// one of tg_swing_center, tg_extension_amplitude, tg_extension_difference,
    /// tg_swing_fraction, tg_nominal_frequency, tg_nominal_amplitude, tg_nominal_height.
    #[arg(long = "fix", value_name = "KEY")]
    fix: Vec<String>,
    /// Generations.
    #[arg(long, default_value_t = 20)]
    generations: usize,
    /// Candidates per generation.
    #[arg(long, default_value_t = 16)]
    population: usize,
    /// Best candidates the next generation is drawn around.
    #[arg(long, default_value_t = 4)]
    elite: usize,
    /// Initial spread, as a fraction of each key's search range.
    #[arg(long, default_value_t = 0.2)]
    sigma: f64,
    /// Search seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Episodes per candidate (seeds 0, 1, ...).
    #[arg(long, default_value_t = 2)]
    episodes: u64,
    /// Episode length (s) unless the config sets episode_seconds.
    #[arg(long, default_value_t = 10.0)]
    episode_seconds: f64,
    /// Forward speed (m/s) the nominal gait should walk at; distance beyond
    /// it counts against a candidate. Default: as far as possible.
    #[arg(long)]
    target_speed: Option<f64>,
    /// Output folder: tg.toml (the best so far, after every generation) and generations.csv.
    #[arg(long, default_value = "runs/tg")]
    out: PathBuf,
}

#[derive(Debug, clap::Args)]
struct PlotArgs {
    /// NAME=RUN[,RUN...]: a series of run folders (or curve.csv files); repeatable.
    #[arg(long = "series", required = true, value_parser = pmtg_ars::plot::parse_series)]
    series: Vec<pmtg_ars::plot::Series>,
    /// The curve.csv column to draw against rollouts.
    #[arg(long, default_value = "eval_return")]
    column: String,
    /// Chart title.
    #[arg(long, default_value = "ARS learning curves")]
    title: String,
    /// Output PNG.
    #[arg(long, default_value = "curves.png")]
    out: PathBuf,
}

#[derive(Debug, clap::Args)]
struct TrainArgs {
    /// Environment id.
    #[arg(long, default_value = "minitaur")]
    env: String,
    /// Env config override KEY=VALUE (repeatable), e.g. --config v_max=0.8.
    #[arg(long = "config", value_name = "KEY=VALUE")]
    config: Vec<String>,
    /// Minitaur domain randomisation, per episode from its seed:
    /// KEY=LOW:HIGH,... for friction, mass_scale, motor_strength, latency,
    /// imu_noise, ground_contact_frequency, self_contact_frequency (e.g. friction=0.6:1.2,latency=0:0.02).
    #[arg(long, value_name = "SPEC")]
    randomize: Option<String>,
    /// A TOML file with optional [hyper] (ARS settings) and [env] (config) tables;
    /// command-line flags override it.
    #[arg(long)]
    config_file: Option<PathBuf>,
    /// Directions per iteration (default 8).
    #[arg(long)]
    directions: Option<usize>,
    /// Directions used in each update (default 4).
    #[arg(long)]
    top: Option<usize>,
    /// Step size (default 0.02).
    #[arg(long)]
    step_size: Option<f64>,
    /// Exploration noise std (default 0.03).
    #[arg(long)]
    noise: Option<f64>,
    /// Run seed (default 0).
    #[arg(long)]
    seed: Option<u64>,
    /// Training rollout budget (default 1000).
    #[arg(long)]
    max_rollouts: Option<usize>,
    /// Policy output mapping: clip or tanh (default clip).
    #[arg(long, value_parser = parse_output)]
    output: Option<Output>,
    /// Run folder: policy.json (the latest), best-policy.json (the best evaluation's), state.json
    /// and curve.csv, rewritten after every iteration.
    #[arg(long, default_value = "runs/ars")]
    out: PathBuf,
    /// Continue the run in --out from its state.json.
    #[arg(long)]
    resume: bool,
    /// A pmtg-server to run rollouts on (repeatable); none: in-process.
    #[arg(long)]
    target: Vec<String>,
    /// Stop after this many iterations in this invocation (to test resuming).
    #[arg(long, hide = true)]
    stop_after: Option<usize>,
}

#[derive(Debug, clap::Args)]
struct EvalArgs {
    /// The policy JSON.
    #[arg(long)]
    policy: PathBuf,
    /// Episode seed.
    #[arg(long, default_value_t = Hyper::default().eval_seed)]
    seed: u64,
    /// Pushes on or off (default: as the policy's config).
    #[arg(long)]
    pushes: Option<bool>,
    /// Folder for summary.json and trace.csv.
    #[arg(long, default_value = "runs/eval")]
    out: PathBuf,
    /// A pmtg-server to run on; none: in-process.
    #[arg(long)]
    target: Option<String>,
    /// Minitaur animation: one GIF frame every this many control steps.
    #[arg(long, default_value_t = 5)]
    gif_every: usize,
    /// Write summary.json and trace.csv only (no figures, no animation).
    #[arg(long)]
    summary_only: bool,
    /// Extra config override `KEY=VALUE` for the episode (repeatable), e.g.
    /// a model option; the policy's own config otherwise.
    #[arg(long = "config", value_name = "KEY=VALUE")]
    config: Vec<String>,
}

fn parse_output(s: &str) -> Result<Output, String> {
    match s {
        "clip" => Ok(Output::Clip),
        "tanh" => Ok(Output::Tanh),
        _ => Err(format!("{s:?} is not clip or tanh")),
    }
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FileConfig {
    #[serde(default)]
    hyper: Option<Hyper>,
    #[serde(default)]
    env: Option<std::collections::BTreeMap<String, Value>>,
}

/// A `--config-file`: TOML with optional `[hyper]` and `[env]` tables.
fn read_file_config(p: &Path) -> Result<FileConfig, String> {
    let text = std::fs::read_to_string(p).map_err(|e| format!("--config-file {}: {e}", p.display()))?;
    toml::from_str(&text).map_err(|e| format!("--config-file {}: {e}", p.display()))
}

fn backend(targets: &[String], env: &str, overrides: &Overrides) -> Result<Box<dyn Backend>, String> {
    Ok(if targets.is_empty() {
        Box::new(InProcess::new(env, overrides)?)
    } else {
        Box::new(Remote::new(targets, env, overrides)?)
    })
}

fn overrides_of(config: &pmtg_core::Config) -> Overrides {
    config.values().clone()
}

fn say(line: &str) {
    #[allow(clippy::print_stderr)]
    {
        eprintln!("{line}");
    }
}

fn fmt_eval(e: &Eval) -> String {
    let err = e.mean_abs_speed_error.map(|v| format!(", speed error {v:.3} m/s")).unwrap_or_default();
    format!("eval return {:.2} over {} steps{}{err}", e.ret, e.steps, if e.fell { " (fell)" } else { "" })
}

fn train(a: TrainArgs) -> Result<(), String> {
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let state_path = a.out.join("state.json");
    let (mut state, mut backend) = if a.resume {
        let text =
            std::fs::read_to_string(&state_path).map_err(|e| format!("--resume: {}: {e}", state_path.display()))?;
        let state: TrainState = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", state_path.display()))?;
        let b = backend(&a.target, &state.env, &overrides_of(&state.config))?;
        say(&format!("resuming {} at iteration {} ({} rollouts)", a.out.display(), state.iteration, state.rollouts));
        (state, b)
    } else {
        if state_path.exists() {
            return Err(format!("{} already holds a run: pass --resume, or choose another --out", a.out.display()));
        }
        let file = match &a.config_file {
            Some(p) => read_file_config(p)?,
            None => FileConfig::default(),
        };
        let mut hyper = file.hyper.unwrap_or_default();
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = a.$f { hyper.$f = v; } )* };
        }
        set!(directions, top, step_size, noise, seed, max_rollouts, output);
        hyper.validate()?;
        let mut overrides: Overrides = file.env.unwrap_or_default();
        parse_overrides(&a.config, "--config", &mut overrides)?;
        if let Some(spec) = &a.randomize {
            overrides.extend(pmtg_envs::minitaur::env::randomize_overrides(spec)?);
        }
        let b = backend(&a.target, &a.env, &overrides)?;
        (TrainState::new(hyper, &a.env, b.as_ref()), b)
    };
    let where_ = if a.target.is_empty() { "in-process".to_owned() } else { format!("on {}", a.target.join(", ")) };
    say(&format!(
        "training {} ({} inputs x {} outputs = {} weights) {where_}: {} directions, top {}, step {}, noise {}, seed {}, budget {} rollouts",
        state.env,
        state.inputs,
        state.outputs,
        state.weights.len(),
        state.hyper.directions,
        state.hyper.top,
        state.hyper.step_size,
        state.hyper.noise,
        state.hyper.seed,
        state.hyper.max_rollouts
    ));
    let bar = indicatif::ProgressBar::new(state.hyper.max_rollouts as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} rollouts {msg}")
            .map_err(|e| e.to_string())?
            .progress_chars("=> "),
    );
    bar.set_position(state.rollouts as u64);
    let tty = std::io::stderr().is_terminal();
    let done_here_start = (state.rollouts, state.curve.last().map_or(0, |r| r.control_steps));
    let start = Instant::now();
    let wall0 = state.curve.last().map_or(0.0, |r| r.wall_seconds);
    let mut done_here = 0;
    while !state.finished() && a.stop_after.is_none_or(|n| done_here < n) {
        let mut row = state.iterate(backend.as_mut(), wall0 + start.elapsed().as_secs_f64())?;
        // The wall time at the end of the iteration (iterate got its start).
        row.wall_seconds = wall0 + start.elapsed().as_secs_f64();
        if let Some(last) = state.curve.last_mut() {
            last.wall_seconds = row.wall_seconds;
        }
        state.save(&a.out)?;
        done_here += 1;
        let best = state.curve.iter().map(|r| r.eval.ret).fold(f64::NEG_INFINITY, f64::max);
        let msg =
            format!("iter {} mean {:.2} {} best eval {best:.2}", row.iteration, row.mean_return, fmt_eval(&row.eval));
        bar.set_position(state.rollouts as u64);
        if tty {
            bar.set_message(msg);
        } else {
            say(&format!("{} rollouts: {msg}", state.rollouts));
        }
    }
    bar.finish_and_clear();
    let last = state.curve.last();
    let secs = start.elapsed().as_secs_f64();
    let (r0, s0) = (done_here_start.0, done_here_start.1);
    let steps = last.map_or(0, |r| r.control_steps) - s0;
    say(&format!(
        "done: {} iterations, {} rollouts in {secs:.1} s this run ({:.2} rollouts/s, {:.0} control steps/s of training rollouts); {}; wrote {}",
        state.iteration,
        state.rollouts,
        (state.rollouts - r0) as f64 / secs,
        steps as f64 / secs,
        last.map_or("no evaluation".into(), |r| fmt_eval(&r.eval)),
        a.out.join("policy.json").display()
    ));
    Ok(())
}

fn eval(a: EvalArgs) -> Result<(), String> {
    let p = PolicyFile::load(&a.policy)?;
    let mut overrides = overrides_of(&p.config);
    if let Some(on) = a.pushes {
        overrides.insert("pushes".into(), Value::Flag(on));
    }
    // Body poses for the animation (info only: the policy's specs do not change).
    parse_overrides(&a.config, "--config", &mut overrides)?;
    let animate = p.env == "minitaur" && !a.summary_only;
    if animate {
        overrides.insert("info_body_poses".into(), Value::Flag(true));
    }
    let targets: Vec<String> = a.target.into_iter().collect();
    let mut b = backend(&targets, &p.env, &overrides)?;
    let inputs = b.spec().observation.dim();
    if p.weights.len() != b.spec().action.dim() || p.weights.iter().any(|r| r.len() != inputs) {
        return Err(format!("{}: weights are not {} x {inputs}", a.policy.display(), b.spec().action.dim()));
    }
    let job = pmtg_ars::backend::Job { weights: p.weights.concat(), seed: a.seed, record: true };
    let r = b.run(&[job], &p.obs_mean, &p.obs_std, p.output)?.remove(0);
    let e = Eval::of(&r, &b.spec().info_keys);
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let mut trace = format!("step,{}\n", b.spec().info_keys.join(","));
    for (k, row) in r.infos.iter().flatten().enumerate() {
        trace += &format!("{},{}\n", k + 1, row.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","));
    }
    write_atomic(&a.out.join("trace.csv"), trace.as_bytes())?;
    let keys = &b.spec().info_keys;
    let rows = r.infos.as_deref().unwrap_or(&[]);
    let col = |k: &str| {
        keys.iter().position(|x| x == k).map(|i| rows.iter().map(|row| f64::from(row[i])).collect::<Vec<f64>>())
    };
    if a.summary_only {
        let summary = serde_json::to_string_pretty(&e).map_err(|e| e.to_string())?;
        write_atomic(&a.out.join("summary.json"), summary.as_bytes())?;
        return Ok(());
    }
    let dt = b.spec().control_dt;
    let t: Vec<f64> = (1..=rows.len()).map(|k| k as f64 * dt).collect();
    let mut figures = Vec::new();
    let mut figure = |name: &str, title: &str, y: &str, wanted: &[(&str, &str)]| -> Result<(), String> {
        let series: Vec<(&str, Vec<f64>)> =
            wanted.iter().filter_map(|(k, label)| col(k).map(|v| (*label, v))).collect();
        if series.len() == wanted.len() && !t.is_empty() {
            pmtg_ars::plot::lines(&a.out.join(name), title, "time (s)", y, &t, &series)?;
            figures.push(name.to_owned());
        }
        Ok(())
    };
    figure(
        "speed.png",
        "Speed profile",
        "forward speed (m/s)",
        &[("target_speed", "desired"), ("forward_speed", "actual")],
    )?;
    figure(
        "tg_params.png",
        "TG parameters chosen by the policy",
        "value",
        &[
            ("tg_frequency", "frequency (Hz)"),
            ("tg_amplitude", "amplitude (rad)"),
            ("tg_height", "walking height (rad)"),
        ],
    )?;
    figure("swing.png", "Swing angle of the front-left leg", "swing (rad)", &[("swing_0", "swing_0")])?;
    if animate && !rows.is_empty() {
        pmtg_ars::animate::animate(&a.out.join("episode.gif"), keys, rows, dt, a.gif_every)?;
        figures.push("episode.gif".into());
    }
    let summary = serde_json::to_string_pretty(&e).map_err(|e| e.to_string())?;
    write_atomic(&a.out.join("summary.json"), summary.as_bytes())?;
    say(&format!("{}; wrote {}, trace.csv {}", fmt_eval(&e), a.out.join("summary.json").display(), figures.join(" ")));
    Ok(())
}

fn optimize_tg(a: OptimizeTgArgs) -> Result<(), String> {
    use pmtg_ars::tgopt::{DIMS, Search};
    let mut base: Overrides = match &a.config_file {
        Some(p) => read_file_config(p)?.env.unwrap_or_default(),
        None => Overrides::new(),
    };
    parse_overrides(&a.config, "--config", &mut base)?;
    base.entry("episode_seconds".into()).or_insert(Value::Number(a.episode_seconds));
    for k in &a.fix {
        if !DIMS.iter().any(|d| d.key == k) {
            let known: Vec<&str> = DIMS.iter().map(|d| d.key).collect();
            return Err(format!("--fix {k:?}: not a searched key; one of {}", known.join(", ")));
        }
    }
    let search = Search {
        generations: a.generations,
        population: a.population,
        elite: a.elite,
        sigma: a.sigma,
        seed: a.seed,
        episode_seeds: (0..a.episodes).collect(),
        base,
        dims: DIMS.iter().copied().filter(|d| !a.fix.iter().any(|k| k == d.key)).collect(),
        target_speed: a.target_speed,
    };
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get("minitaur").map_err(|e| e.to_string())?.clone();
    let resolved = search.validate(kind.as_ref())?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let keys: Vec<&str> = search.dims.iter().map(|d| d.key).collect();
    say(&format!(
        "optimize-tg: {} generations x {} candidates x {} episodes of {} s{}, searching {}",
        a.generations,
        a.population,
        a.episodes,
        resolved.number("episode_seconds"),
        a.target_speed.map(|v| format!(" at target speed {v} m/s")).unwrap_or_default(),
        keys.join(", ")
    ));
    let start = Instant::now();
    let mut csv =
        format!("generation,wall_seconds,mean_score,best_score,best_distance,best_falls,{}\n", keys.join(","));
    let cmdline = std::env::args().collect::<Vec<_>>().join(" ");
    let result = search.run(&kind, |g| {
        let b = &g.best;
        csv += &format!(
            "{},{:.2},{:.4},{:.4},{:.4},{},{}\n",
            g.index,
            start.elapsed().as_secs_f64(),
            g.mean_score,
            b.score,
            b.distance,
            b.falls,
            b.values.iter().map(|v| format!("{v:.6}")).collect::<Vec<_>>().join(",")
        );
        let e = &g.best_ever;
        let header = format!(
            "pmtg-ars optimize-tg, generation {}/{}: best score {:.4} (mean forward distance {:.3} m over {} episodes, {} falls)\ncommand: {cmdline}",
            g.index, a.generations, e.score, e.distance, a.episodes, e.falls
        );
        let _ = write_atomic(&a.out.join("tg.toml"), search.result_toml(e, &header).as_bytes());
        let _ = write_atomic(&a.out.join("generations.csv"), csv.as_bytes());
        say(&format!(
            "generation {}: mean score {:.3}, best {:.3} ({:.3} m, {} falls), best so far {:.3} [{:.0} s]",
            g.index,
            g.mean_score,
            b.score,
            b.distance,
            b.falls,
            e.score,
            start.elapsed().as_secs_f64()
        ));
    })?;
    let pairs: Vec<String> = keys.iter().zip(&result.values).map(|(k, v)| format!("{k} = {v:.4}")).collect();
    say(&format!(
        "best: score {:.4}, forward {:.3} m, {} falls: {}; wrote {}",
        result.score,
        result.distance,
        result.falls,
        pairs.join(", "),
        a.out.join("tg.toml").display()
    ));
    Ok(())
}

fn main() -> std::process::ExitCode {
    let result = match Cli::parse().cmd {
        Cmd::Train(a) => train(a),
        Cmd::Eval(a) => eval(a),
        Cmd::OptimizeTg(a) => optimize_tg(a),
        Cmd::Plot(a) => pmtg_ars::plot::plot(&a.series, &a.column, &a.title, &a.out)
            .map(|()| say(&format!("wrote {}", a.out.display()))),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            say(&format!("error: {e}"));
            std::process::ExitCode::FAILURE
        }
    }
}
