//! The subcommands of `pmtg-ars`: their arguments and what each does.
//! `main.rs` only parses the command line and dispatches here.
//!
//! * [`train`]: ARS training with progress output, resumable.
//! * [`eval`]: one episode of a saved policy: summary, trace and figures.
//! * [`suite`]: a policy on one of the server's evaluation suites; report checks.
//! * [`optimize_tg`]: the open-loop TG search, writing a `tg.toml`.
//! * [`plot`]: learning curves of several runs.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::backend::{Backend, InProcess, Remote};
use crate::replicas::PoolOptions;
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

/// How to reach the servers of `--target`: token, TLS, and the fan-out's timeouts.
#[derive(Debug, Clone, clap::Args)]
pub struct RemoteArgs {
    /// The bearer token of servers started with --auth-token-file, read from
    /// this file's first line (or set PMTG_AUTH_TOKEN).
    #[arg(long, value_name = "PATH")]
    pub token_file: Option<PathBuf>,
    /// Connect with TLS, trusting this PEM CA certificate (or the servers' self-signed one).
    #[arg(long, value_name = "PATH")]
    pub tls_ca: Option<PathBuf>,
    /// With --tls-ca: the name the server certificates must carry (default:
    /// the target's host; for dns:/// targets, the DNS name).
    #[arg(long)]
    pub tls_domain: Option<String>,
    /// Seconds one rollout call may run before its replica is taken as hung;
    /// the rollout then runs again on another replica.
    #[arg(long, default_value_t = PoolOptions::default().call_timeout.as_secs_f64())]
    pub call_timeout: f64,
    /// Seconds to wait for some replica to answer when none does, before failing.
    #[arg(long, default_value_t = PoolOptions::default().wait_for_replicas.as_secs_f64())]
    pub replica_wait: f64,
}

impl RemoteArgs {
    /// The pool options these flags give.
    pub fn options(&self) -> Result<PoolOptions, String> {
        let secs = |v: f64, flag: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(Duration::from_secs_f64(v))
            } else {
                Err(format!("{flag}: {v} must be a positive number of seconds"))
            }
        };
        let mut opts = PoolOptions {
            call_timeout: secs(self.call_timeout, "--call-timeout")?,
            wait_for_replicas: secs(self.replica_wait, "--replica-wait")?,
            ..PoolOptions::default()
        };
        opts.client.token = match (&self.token_file, std::env::var("PMTG_AUTH_TOKEN")) {
            (Some(_), Ok(_)) => return Err("give the token by --token-file or by PMTG_AUTH_TOKEN, not both".into()),
            (Some(p), Err(_)) => {
                let text = std::fs::read_to_string(p).map_err(|e| format!("--token-file {}: {e}", p.display()))?;
                let token = text.lines().next().unwrap_or("").trim().to_owned();
                if token.is_empty() {
                    return Err(format!("--token-file {}: the first line is empty", p.display()));
                }
                Some(token)
            }
            (None, Ok(t)) if !t.is_empty() => Some(t),
            _ => None,
        };
        if let Some(p) = &self.tls_ca {
            opts.client.tls_ca_pem = Some(std::fs::read(p).map_err(|e| format!("--tls-ca {}: {e}", p.display()))?);
        }
        opts.client.tls_domain.clone_from(&self.tls_domain);
        Ok(opts)
    }
}

pub(crate) fn backend(
    targets: &[String],
    remote: &RemoteArgs,
    env: &str,
    overrides: &Overrides,
) -> Result<Box<dyn Backend>, String> {
    Ok(if targets.is_empty() {
        Box::new(InProcess::new(env, overrides)?)
    } else {
        Box::new(Remote::with_options(targets, env, overrides, remote.options()?)?)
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
