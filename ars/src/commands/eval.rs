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
    /// The policy JSON; with --suite also `zero` (the middle of the action
    /// bounds) or `random:SEED` (uniform in the bounds).
    #[arg(long)]
    pub policy: PathBuf,
    /// Run this evaluation suite (e.g. `minitaur-walk-v1`; `pmtg-ars suites`
    /// lists them) instead of one episode, and write its report.
    #[arg(long)]
    pub suite: Option<String>,
    /// With --suite: the report file (default `OUT/SUITE.report.json`).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Episode seed.
    #[arg(long, default_value_t = Hyper::default().eval_seed)]
    pub seed: u64,
    /// Pushes on or off (default: as the policy's config).
    #[arg(long)]
    pub pushes: Option<bool>,
    /// Folder for summary.json and trace.csv.
    #[arg(long, default_value = "runs/eval")]
    pub out: PathBuf,
    /// A pmtg-server to run on (HOST:PORT, unix:PATH or dns:///NAME:PORT); none: in-process.
    #[arg(long)]
    pub target: Option<String>,
    #[command(flatten)]
    pub remote: super::RemoteArgs,
    /// Minitaur animation: one GIF frame every this many control steps.
    #[arg(long, default_value_t = 5)]
    pub gif_every: usize,
    /// Write summary.json and trace.csv only (no figures, no animation).
    #[arg(long)]
    pub summary_only: bool,
    /// Minitaur: also write the episode as one self-contained HTML replay
    /// (3D, play/pause, scrubbing, plots; opens offline in a browser).
    #[arg(long, value_name = "FILE")]
    pub html: Option<PathBuf>,
    /// Extra config override `KEY=VALUE` for the episode (repeatable), e.g.
    /// a model option; the policy's own config otherwise.
    #[arg(long = "config", value_name = "KEY=VALUE")]
    pub config: Vec<String>,
}

/// Runs the episode and writes its files into `a.out`.
pub fn run(a: EvalArgs) -> Result<(), String> {
    if let Some(suite) = &a.suite {
        let policy = super::suite::SuitePolicy::parse(&a.policy.to_string_lossy())?;
        let report = a.report.clone().unwrap_or_else(|| a.out.join(format!("{suite}.report.json")));
        return super::suite::run(suite, &policy, a.target.as_deref(), &report);
    }
    let p = PolicyFile::load(&a.policy)?;
    let mut overrides = overrides_of(&p.config);
    if let Some(on) = a.pushes {
        overrides.insert("pushes".into(), Value::Flag(on));
    }
    parse_overrides(&a.config, "--config", &mut overrides)?;
    if a.html.is_some() && p.env != "minitaur" {
        return Err(format!("--html: the replay draws the Minitaur; {} is a {} policy", a.policy.display(), p.env));
    }
    // Body poses for the GIF and the HTML replay (info only: the policy's specs do not change).
    let poses = p.env == "minitaur" && (!a.summary_only || a.html.is_some());
    if poses {
        overrides.insert("info_body_poses".into(), Value::Flag(true));
    }
    let targets: Vec<String> = a.target.into_iter().collect();
    let mut b = backend(&targets, &a.remote, &p.env, &overrides)?;
    let (inputs, outputs) = (b.spec().observation.dim(), b.spec().action.dim());
    let params = p.params(inputs, outputs).map_err(|e| format!("{}: {e}", a.policy.display()))?;
    let job = crate::backend::Job { params, seed: a.seed, record: true };
    let r = b.run(&[job], &p.frozen()).map_err(|e| format!("{}: {e}", a.policy.display()))?.remove(0);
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
    if let Some(out) = &a.html {
        let title = format!("{} (seed {})", a.policy.display(), a.seed);
        crate::replay::write(out, keys, rows, b.spec().control_dt, &title)?;
        say(&format!("wrote the replay {}", out.display()));
    }
    if a.summary_only {
        let summary = serde_json::to_string_pretty(&e).map_err(|e| e.to_string())?;
        write_atomic(&a.out.join("summary.json"), summary.as_bytes())?;
        return Ok(());
    }
    let dt = b.spec().control_dt;
    let t: Vec<f64> = (1..=rows.len()).map(|k| k as f64 * dt).collect();
    let mut figures = Vec::new();
    // One figure: the wanted columns that exist, over the steps in `range`.
    let mut figure = |name: &str,
                      title: &str,
                      y: &str,
                      range: std::ops::Range<usize>,
                      series: Vec<(&str, Vec<f64>)>|
     -> Result<(), String> {
        let range = range.start.min(t.len())..range.end.min(t.len());
        if !series.is_empty() && !range.is_empty() {
            let cut: Vec<(&str, Vec<f64>)> = series.into_iter().map(|(l, v)| (l, v[range.clone()].to_vec())).collect();
            crate::plot::lines(&a.out.join(name), title, "time (s)", y, &t[range], &cut)?;
            figures.push(name.to_owned());
        }
        Ok(())
    };
    let all = 0..t.len();
    if let (Some(target), Some(speed)) = (col("target_speed"), col("forward_speed")) {
        // The 10 ms speed is noisy by nature (each step's displacement); its
        // 0.5 s moving average is the line to read.
        let window = ((0.5 / dt).round() as usize).max(1);
        let smooth = moving_average(&speed, window);
        let series = vec![("desired", target), ("actual (each control step)", speed), ("actual (0.5 s mean)", smooth)];
        figure("speed.png", "Speed profile", "forward speed (m/s)", all.clone(), series)?;
    }
    if let Some(f) = col("tg_frequency") {
        figure(
            "tg_frequency.png",
            "TG frequency chosen by the policy",
            "frequency (Hz)",
            all.clone(),
            vec![("frequency", f)],
        )?;
    }
    if let (Some(amp), Some(h)) = (col("tg_amplitude"), col("tg_height")) {
        let series = vec![("amplitude", amp), ("walking height", h)];
        figure("tg_params.png", "TG amplitude and walking height chosen by the policy", "rad", all.clone(), series)?;
    }
    if let Some(sw) = col("swing_0") {
        // A few gait cycles in the middle of the episode, as the paper's figure shows.
        let n = ((2.0 / dt).round() as usize).max(1);
        let mid = t.len() / 2;
        let window = mid.saturating_sub(n / 2)..mid + n / 2;
        figure(
            "swing.png",
            "Swing angle of the front-left leg (2 s mid-episode)",
            "swing (rad)",
            window,
            vec![("swing_0", sw)],
        )?;
    }
    if poses && !rows.is_empty() {
        crate::animate::animate(&a.out.join("episode.gif"), keys, rows, dt, a.gif_every)?;
        figures.push("episode.gif".into());
    }
    let summary = serde_json::to_string_pretty(&e).map_err(|e| e.to_string())?;
    write_atomic(&a.out.join("summary.json"), summary.as_bytes())?;
    say(&format!("{}; wrote {}, trace.csv {}", fmt_eval(&e), a.out.join("summary.json").display(), figures.join(" ")));
    Ok(())
}

/// The centred moving average of `v` over `window` samples (shorter at the ends).
fn moving_average(v: &[f64], window: usize) -> Vec<f64> {
    let half = window / 2;
    let mut prefix = vec![0.0; v.len() + 1];
    for (i, x) in v.iter().enumerate() {
        prefix[i + 1] = prefix[i] + x;
    }
    (0..v.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(v.len()));
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_moving_average_is_centred_and_keeps_a_constant() {
        assert_eq!(super::moving_average(&[2.0; 5], 3), vec![2.0; 5]);
        assert_eq!(super::moving_average(&[0.0, 3.0, 0.0], 3), vec![1.5, 1.0, 1.5]);
    }
}
