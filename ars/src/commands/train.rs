//! `pmtg-ars train`: ARS iterations until the rollout budget, saving the run
//! folder after each one, with a progress bar on a terminal and a line per
//! iteration otherwise.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use super::{FileConfig, backend, fmt_eval, overrides_of, parse_architecture, parse_output, read_file_config, say};
use crate::trainer::TrainState;
use pmtg_core::Overrides;
use pmtg_core::config::parse_overrides;
use pmtg_core::policy::{Architecture, Output};

#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Environment id.
    #[arg(long, default_value = "minitaur")]
    pub env: String,
    /// Env config override KEY=VALUE (repeatable), e.g. --config v_max=0.8.
    #[arg(long = "config", value_name = "KEY=VALUE")]
    pub config: Vec<String>,
    /// Minitaur domain randomisation, per episode from its seed:
    /// KEY=LOW:HIGH,... (the help lists the env's randomisable keys).
    #[arg(long, value_name = "SPEC", help = randomize_help())]
    pub randomize: Option<String>,
    /// A TOML file with optional [hyper] (ARS settings) and [env] (config) tables;
    /// command-line flags override it.
    #[arg(long)]
    pub config_file: Option<PathBuf>,
    /// Directions per iteration (default 8).
    #[arg(long)]
    pub directions: Option<usize>,
    /// Directions used in each update (default 4).
    #[arg(long)]
    pub top: Option<usize>,
    /// Step size (default 0.02).
    #[arg(long)]
    pub step_size: Option<f64>,
    /// Exploration noise std (default 0.03).
    #[arg(long)]
    pub noise: Option<f64>,
    /// Run seed (default 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Training rollout budget (default 1000); with --resume, a larger budget to train on to.
    #[arg(long)]
    pub max_rollouts: Option<usize>,
    /// Policy output mapping: clip or tanh (default clip).
    #[arg(long, value_parser = parse_output)]
    pub output: Option<Output>,
    /// Policy: linear (default, the paper's ARS) or an MLP, mlp:W1,W2[:tanh|:relu]
    /// (e.g. mlp:64,64; widths 1-200, 1-4 hidden layers; tanh by default).
    #[arg(long, value_parser = parse_architecture)]
    pub policy: Option<Architecture>,
    /// Also write average-policy.json: the mean of the parameters after each of the run's last N
    /// iterations (Polyak averaging), with the final normaliser, and evaluate it at the end
    /// (default 0: off; at most the budget's iterations).
    #[arg(long, value_name = "N")]
    pub average_last: Option<usize>,
    /// Run folder: policy.json (the latest), best-policy.json (the best evaluation's), state.json
    /// and curve.csv, rewritten after every iteration.
    #[arg(long, default_value = "runs/ars")]
    pub out: PathBuf,
    /// Continue the run in --out from its state.json.
    #[arg(long)]
    pub resume: bool,
    /// Where rollouts run (repeatable): a pmtg-server's HOST:PORT or
    /// unix:PATH, or dns:///NAME:PORT for every replica the name resolves to
    /// (re-resolved every iteration; a replica that dies, hangs or drains has
    /// its rollouts run again on the others). None: in-process.
    #[arg(long)]
    pub target: Vec<String>,
    #[command(flatten)]
    pub remote: super::RemoteArgs,
    /// Stop after this many iterations in this invocation (to test resuming).
    #[arg(long, hide = true)]
    pub stop_after: Option<usize>,
}

/// The help of `--randomize`, listing the env's randomisable keys.
fn randomize_help() -> String {
    format!(
        "Minitaur domain randomisation, per episode from its seed: KEY=LOW:HIGH,... for {} (e.g. friction=0.6:1.2,latency=0:0.02)",
        pmtg_envs::minitaur::env::RANDOMIZABLE.join(", ")
    )
}

/// `--resume` continues the run as its state.json fixes it: a flag that would
/// change the run is refused by name (only `--max-rollouts` may raise the budget).
fn refuse_run_settings_on_resume(a: &TrainArgs) -> Result<(), String> {
    let given = [
        ("--directions", a.directions.is_some()),
        ("--top", a.top.is_some()),
        ("--step-size", a.step_size.is_some()),
        ("--noise", a.noise.is_some()),
        ("--seed", a.seed.is_some()),
        ("--output", a.output.is_some()),
        ("--policy", a.policy.is_some()),
        ("--average-last", a.average_last.is_some()),
        ("--config", !a.config.is_empty()),
        ("--randomize", a.randomize.is_some()),
        ("--config-file", a.config_file.is_some()),
    ];
    match given.iter().find(|(_, set)| *set) {
        Some((flag, _)) => Err(format!(
            "--resume continues the run in {} as its state.json fixes it: {flag} cannot change it (only --max-rollouts can, to raise the budget)",
            a.out.display()
        )),
        None => Ok(()),
    }
}

/// Trains (or resumes) the run in `a.out`.
pub fn run(a: TrainArgs) -> Result<(), String> {
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let state_path = a.out.join("state.json");
    let (mut state, mut backend) = if a.resume {
        let text =
            std::fs::read_to_string(&state_path).map_err(|e| format!("--resume: {}: {e}", state_path.display()))?;
        let mut state: TrainState =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", state_path.display()))?;
        refuse_run_settings_on_resume(&a)?;
        if let Some(m) = a.max_rollouts {
            state.extend_budget(m).map_err(|e| format!("--resume: {e}"))?;
        }
        let b = backend(&a.target, &a.remote, &state.env, &overrides_of(&state.config))?;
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
        set!(directions, top, step_size, noise, seed, max_rollouts, output, policy, average_last);
        hyper.validate()?;
        let mut overrides: Overrides = file.env.unwrap_or_default();
        parse_overrides(&a.config, "--config", &mut overrides)?;
        if let Some(spec) = &a.randomize {
            overrides.extend(pmtg_envs::minitaur::env::randomize_overrides(spec)?);
        }
        let b = backend(&a.target, &a.remote, &a.env, &overrides)?;
        (TrainState::new(hyper, &a.env, b.as_ref()), b)
    };
    let where_ = if a.target.is_empty() { "in-process".to_owned() } else { format!("on {}", a.target.join(", ")) };
    say(&format!(
        "training {} ({} policy, {} inputs x {} outputs, {} parameters) {where_}: {} directions, top {}, step {}, noise {}, seed {}, budget {} rollouts",
        state.env,
        state.architecture,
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
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} rollouts, ETA {eta} {msg}")
            .map_err(|e| e.to_string())?
            .progress_chars("=> "),
    );
    bar.set_position(state.rollouts as u64);
    let tty = std::io::stderr().is_terminal();
    let done_here_start = (state.rollouts, state.curve.last().map_or(0, |r| r.control_steps));
    let start = Instant::now();
    let wall0 = state.curve.last().map_or(0.0, |r| r.wall_seconds);
    let mut done_here = 0;
    let bar_speed = success_bar(&state);
    let mut first_met = state.curve.iter().find(|r| meets(&r.eval, bar_speed)).map(|r| r.rollouts);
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
        let verdict = match bar_speed {
            Some(b) if meets(&row.eval, Some(b)) => format!(" [meets the bar: no fall, speed error <= {b:.3}]"),
            Some(b) => format!(" [bar not met: needs no fall and speed error <= {b:.3}]"),
            None => String::new(),
        };
        if first_met.is_none() && meets(&row.eval, bar_speed) {
            first_met = Some(state.rollouts);
        }
        let msg = format!(
            "iter {} mean {:.2} {}{verdict} best eval {best:.2}",
            row.iteration,
            row.mean_return,
            fmt_eval(&row.eval)
        );
        bar.set_position(state.rollouts as u64);
        let done_rollouts = (state.rollouts - done_here_start.0) as f64;
        let left = state.hyper.max_rollouts.saturating_sub(state.rollouts) as f64;
        let eta = start.elapsed().as_secs_f64() / done_rollouts.max(1.0) * left;
        let line = format!("{} rollouts: {msg}; ETA {eta:.0} s", state.rollouts);
        if tty {
            // Above the bar, so the history stays on the terminal.
            bar.println(line);
        } else {
            say(&line);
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
    if state.finished()
        && let Some(avg) = state.averaged_params()
    {
        let e = state.evaluate_params(backend.as_mut(), avg, state.hyper.eval_seed)?;
        let verdict = match bar_speed {
            Some(b) if meets(&e, Some(b)) => " [meets the bar]",
            Some(_) => " [bar not met]",
            None => "",
        };
        say(&format!(
            "average of the last {} iterations: {}{verdict}; wrote {}",
            state.tail_count,
            fmt_eval(&e),
            a.out.join("average-policy.json").display()
        ));
    }
    if let Some(b) = bar_speed {
        say(&match first_met {
            Some(n) => format!("success bar (no fall, speed error <= {b:.3} m/s) first met at {n} rollouts"),
            None => {
                format!("success bar (no fall, speed error <= {b:.3} m/s) not met within {} rollouts", state.rollouts)
            }
        });
    }
    Ok(())
}

/// The paper's success bar for speed tracking: an evaluation episode with no
/// fall and a mean speed error of at most `0.2 v_max` (0.08 m/s at the slow
/// walk's 0.4), for envs that have a `v_max`.
fn success_bar(state: &TrainState) -> Option<f64> {
    match state.config.values().get("v_max") {
        Some(pmtg_core::Value::Number(v)) => Some(0.2 * v),
        _ => None,
    }
}

fn meets(e: &crate::trainer::Eval, bar: Option<f64>) -> bool {
    matches!((bar, e.mean_abs_speed_error), (Some(b), Some(err)) if !e.fell && err <= b)
}
