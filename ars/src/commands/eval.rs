//! `pmtg-ars eval`: one episode of a saved policy, written as summary.json,
//! trace.csv (every info key per control step), figures and, for the
//! Minitaur, an animation.

use std::path::PathBuf;

use super::{backend, fmt_eval, overrides_of, say};
use crate::policy::{PolicyFile, write_atomic};
use crate::trainer::{Eval, Hyper};
use pmtg_core::Value;
use pmtg_core::config::parse_overrides;

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The policy JSON.
    #[arg(long)]
    pub policy: PathBuf,
    /// Episode seed.
    #[arg(long, default_value_t = Hyper::default().eval_seed)]
    pub seed: u64,
    /// Pushes on or off (default: as the policy's config).
    #[arg(long)]
    pub pushes: Option<bool>,
    /// Folder for summary.json and trace.csv.
    #[arg(long, default_value = "runs/eval")]
    pub out: PathBuf,
    /// A pmtg-server to run on; none: in-process.
    #[arg(long)]
    pub target: Option<String>,
    /// Minitaur animation: one GIF frame every this many control steps.
    #[arg(long, default_value_t = 5)]
    pub gif_every: usize,
    /// Write summary.json and trace.csv only (no figures, no animation).
    #[arg(long)]
    pub summary_only: bool,
    /// Extra config override `KEY=VALUE` for the episode (repeatable), e.g.
    /// a model option; the policy's own config otherwise.
    #[arg(long = "config", value_name = "KEY=VALUE")]
    pub config: Vec<String>,
}

/// Runs the episode and writes its files into `a.out`.
pub fn run(a: EvalArgs) -> Result<(), String> {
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
    let job = crate::backend::Job { weights: p.weights.concat(), seed: a.seed, record: true };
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
            crate::plot::lines(&a.out.join(name), title, "time (s)", y, &t, &series)?;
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
        crate::animate::animate(&a.out.join("episode.gif"), keys, rows, dt, a.gif_every)?;
        figures.push("episode.gif".into());
    }
    let summary = serde_json::to_string_pretty(&e).map_err(|e| e.to_string())?;
    write_atomic(&a.out.join("summary.json"), summary.as_bytes())?;
    say(&format!("{}; wrote {}, trace.csv {}", fmt_eval(&e), a.out.join("summary.json").display(), figures.join(" ")));
    Ok(())
}
