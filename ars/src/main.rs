//! `pmtg-ars`: train a linear PMTG policy with ARS, and evaluate it.
//!
//! `pmtg-ars train` runs in-process by default (no server to start); with
//! `--target HOST:PORT` (repeatable) the rollouts run on pmtg-servers.

use clap::{Parser, Subcommand};
use pmtg_ars::commands::{self, PlotArgs, eval::EvalArgs, optimize_tg::OptimizeTgArgs, train::TrainArgs};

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
    /// Run a saved policy for one episode and write its summary and trace;
    /// with --suite, run an evaluation suite and write its report.
    Eval(EvalArgs),
    /// List the evaluation suites (a server's with --target, else this build's).
    Suites {
        /// A pmtg-server to ask.
        #[arg(long)]
        target: Option<String>,
    },
    /// Check an evaluation report's digest.
    VerifyReport {
        /// The report JSON, as the server wrote it.
        report: std::path::PathBuf,
        /// The server's --report-key-file, for an HMAC digest.
        #[arg(long)]
        key_file: Option<std::path::PathBuf>,
    },
    /// Draw learning curves (median and min-max band per series) as PNG.
    Plot(PlotArgs),
    /// Optimise the Minitaur TG open loop (no policy) for forward progress
    /// without falling; writes a TOML [env] table for `train --config-file`.
    OptimizeTg(OptimizeTgArgs),
}

fn main() -> std::process::ExitCode {
    let result = match Cli::parse().cmd {
        Cmd::Train(a) => commands::train::run(a),
        Cmd::Eval(a) => commands::eval::run(a),
        Cmd::Suites { target } => commands::suite::list(target.as_deref()),
        Cmd::VerifyReport { report, key_file } => commands::suite::verify(&report, key_file.as_deref()),
        Cmd::OptimizeTg(a) => commands::optimize_tg::run(a),
        Cmd::Plot(a) => commands::plot(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            commands::say(&format!("error: {e}"));
            std::process::ExitCode::FAILURE
        }
    }
}
