//! The subcommands of `pmtg-ars`: their arguments and what each does.
//! `main.rs` only parses the command line and dispatches here.
//!
//! * [`train`]: ARS training with progress output, resumable.
//! * [`eval`]: one episode of a saved policy: summary, trace and figures.
//! * [`suite`]: a policy on one of the server's evaluation suites; report checks.
//! * [`optimize_tg`]: the open-loop TG search, writing a `tg.toml`.
//! * [`plot`]: learning curves of several runs.

use std::path::{Path, PathBuf};

use crate::backend::{Backend, InProcess, Remote};
use crate::trainer::{Eval, Hyper};
use pmtg_core::policy::{Architecture, Output};
use pmtg_core::{Overrides, Value};

pub mod eval;
pub mod optimize_tg;
pub mod suite;
pub mod train;

#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// NAME=RUN[,RUN...]: a series of run folders (or curve.csv files); repeatable.
    #[arg(long = "series", required = true, value_parser = crate::plot::parse_series)]
    pub series: Vec<crate::plot::Series>,
    /// The curve.csv column to draw against rollouts.
    #[arg(long, default_value = "eval_return")]
    pub column: String,
    /// Chart title.
    #[arg(long, default_value = "ARS learning curves")]
    pub title: String,
    /// Output PNG.
    #[arg(long, default_value = "curves.png")]
    pub out: PathBuf,
}

/// Draws the curves of `a.series` into `a.out`.
pub fn plot(a: PlotArgs) -> Result<(), String> {
    crate::plot::plot(&a.series, &a.column, &a.title, &a.out).map(|()| say(&format!("wrote {}", a.out.display())))
}

pub(crate) fn parse_output(s: &str) -> Result<Output, String> {
    match s {
        "clip" => Ok(Output::Clip),
        "tanh" => Ok(Output::Tanh),
        _ => Err(format!("{s:?} is not clip or tanh")),
    }
}

pub(crate) fn parse_architecture(s: &str) -> Result<Architecture, String> {
    s.parse()
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileConfig {
    #[serde(default)]
    pub(crate) hyper: Option<Hyper>,
    #[serde(default)]
    pub(crate) env: Option<std::collections::BTreeMap<String, Value>>,
}

/// A `--config-file`: TOML with optional `[hyper]` and `[env]` tables.
pub(crate) fn read_file_config(p: &Path) -> Result<FileConfig, String> {
    let text = std::fs::read_to_string(p).map_err(|e| format!("--config-file {}: {e}", p.display()))?;
    toml::from_str(&text).map_err(|e| format!("--config-file {}: {e}", p.display()))
}

pub(crate) fn backend(targets: &[String], env: &str, overrides: &Overrides) -> Result<Box<dyn Backend>, String> {
    Ok(if targets.is_empty() {
        Box::new(InProcess::new(env, overrides)?)
    } else {
        Box::new(Remote::new(targets, env, overrides)?)
    })
}

pub(crate) fn overrides_of(config: &pmtg_core::Config) -> Overrides {
    config.values().clone()
}

/// One line to stderr (progress and results; stdout stays free).
pub fn say(line: &str) {
    #[allow(clippy::print_stderr)]
    {
        eprintln!("{line}");
    }
}

pub(crate) fn fmt_eval(e: &Eval) -> String {
    let err = e.mean_abs_speed_error.map(|v| format!(", speed error {v:.3} m/s")).unwrap_or_default();
    format!("eval return {:.2} over {} steps{}{err}", e.ret, e.steps, if e.fell { " (fell)" } else { "" })
}
