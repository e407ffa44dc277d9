//! `pmtg-server`: parses the command line, binds, and calls [`pmtg_server::run`].

use std::time::Duration;

use std::path::PathBuf;

use clap::Parser;
use pmtg_server::security::{TlsIdentity, read_token_file, validate_token};
use pmtg_server::{Limits, ServerConfig};

/// Hosts the pmtg reinforcement-learning environments over gRPC (pmtg.v1).
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Address to listen on: HOST:PORT (port 0 picks a free port), or
    /// unix:/path/to.sock for a Unix domain socket (same host only, made
    /// owner-only; a stale socket file is replaced, a live one refused). The
    /// bound address is printed as the first line on stdout.
    #[arg(long, default_value = "127.0.0.1:50051")]
    listen: String,
    /// Most sessions open at once across all clients.
    #[arg(long, default_value_t = Limits::default().max_sessions)]
    max_sessions: usize,
    /// Most env copies in one session.
    #[arg(long, default_value_t = Limits::default().max_envs_per_session)]
    max_envs_per_session: usize,
    /// Seconds without calls after which a session is closed.
    #[arg(long, default_value_t = Limits::default().idle_timeout.as_secs_f64())]
    idle_timeout: f64,
    /// Seconds to let in-flight calls finish after SIGINT/SIGTERM.
    #[arg(long, default_value_t = 5.0)]
    shutdown_grace: f64,
    /// Largest request or response message in bytes.
    #[arg(long, default_value_t = Limits::default().max_message_bytes)]
    max_message_bytes: usize,
    /// Seconds a reset or step may run before DEADLINE_EXCEEDED; the session
    /// then accepts only a full reset (0: no limit).
    #[arg(long, default_value_t = Limits::default().call_timeout.map_or(0.0, |d| d.as_secs_f64()))]
    call_timeout: f64,
    /// After answering on a session stream, poll this many microseconds for
    /// its next request before the worker may sleep (saves a single-env
    /// client the server's wake-up on an idle machine, at up to that much CPU
    /// per answer; 0: never).
    #[arg(long, default_value_t = Limits::default().stream_spin.as_micros() as u64)]
    stream_spin_us: u64,
    /// Threads that run moderate session calls (a one-copy physics step, at
    /// most 2 ms) instead of the blocking pool when one of them is idle
    /// (default: one per core, at most 8; 0: none).
    #[arg(long, default_value_t = Limits::default().steppers)]
    steppers: usize,
    /// After a call, a stepper thread polls this many microseconds for the
    /// next before it sleeps (up to that much CPU per call; 0, the default:
    /// sleep at once, which was faster on 2 cores; docs/benchmarks.md).
    #[arg(long, default_value_t = Limits::default().stepper_spin.as_micros() as u64)]
    stepper_spin_us: u64,
    /// Most episodes (seeds) one RunEpisodes call may ask for; more is RESOURCE_EXHAUSTED.
    #[arg(long, default_value_t = Limits::default().max_rollouts_per_call)]
    max_rollouts_per_call: usize,
    /// Require `authorization: Bearer <token>` on every pmtg.v1 call, with the
    /// token read from this file's first line (or set PMTG_AUTH_TOKEN; never
    /// pass the token itself on the command line). Health checks stay open.
    #[arg(long, value_name = "PATH")]
    auth_token_file: Option<PathBuf>,
    /// Sign evaluation reports with HMAC-SHA-256 under the key in this file
    /// (its bytes, at least 16); without it reports carry a plain SHA-256.
    #[arg(long, value_name = "PATH")]
    report_key_file: Option<PathBuf>,
    /// Also serve grpc.health.v1 alone on this HOST:PORT, plaintext and
    /// without a token (for Kubernetes' native gRPC probes, which speak
    /// neither TLS nor tokens). The main --listen serves health too.
    #[arg(long, value_name = "HOST:PORT")]
    health_listen: Option<String>,
    /// Serve TLS with this PEM certificate chain (needs --tls-key).
    #[arg(long, value_name = "PATH", requires = "tls_key")]
    tls_cert: Option<PathBuf>,
    /// The PEM private key of --tls-cert.
    #[arg(long, value_name = "PATH", requires = "tls_cert")]
    tls_key: Option<PathBuf>,
}

/// The token from --auth-token-file or PMTG_AUTH_TOKEN.
fn auth_token(args: &Args) -> Result<Option<String>, String> {
    match (&args.auth_token_file, std::env::var("PMTG_AUTH_TOKEN")) {
        (Some(_), Ok(_)) => Err("give the token by --auth-token-file or by PMTG_AUTH_TOKEN, not both".into()),
        (Some(p), Err(_)) => read_token_file(p).map(Some),
        (None, Ok(t)) => validate_token(&t).map(|()| Some(t)).map_err(|e| format!("PMTG_AUTH_TOKEN: {e}")),
        (None, Err(_)) => Ok(None),
    }
}

fn read(path: &std::path::Path, what: &str) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("{what} {}: {e}", path.display()))
}

async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term =
            tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).expect("install SIGTERM handler");
        tokio::select! {
            _ = ctrl_c => {},
            _ = term.recv() => {},
        }
    }
    #[cfg(not(unix))]
    let _ = ctrl_c.await;
}

#[tokio::main]
async fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    // Colours only on a terminal: logs sent to a file or a collector stay plain text.
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()))
        .init();
    let args = Args::parse();
    if args.idle_timeout.is_nan() || args.idle_timeout <= 0.0 {
        return Err(format!("--idle-timeout: {} must be a positive number of seconds", args.idle_timeout).into());
    }
    if args.call_timeout.is_nan() || args.call_timeout < 0.0 {
        return Err(format!(
            "--call-timeout: {} must be 0 (no limit) or a positive number of seconds",
            args.call_timeout
        )
        .into());
    }
    if args.max_message_bytes < 1024 {
        return Err(format!("--max-message-bytes: {} is below the minimum of 1024", args.max_message_bytes).into());
    }
    let token = auth_token(&args)?;
    let report_key = match &args.report_key_file {
        Some(p) => {
            let key = std::fs::read(p).map_err(|e| format!("--report-key-file {}: {e}", p.display()))?;
            if key.len() < 16 {
                let n = key.len();
                return Err(
                    format!("--report-key-file {}: {n} bytes; a report key needs at least 16", p.display()).into()
                );
            }
            Some(key)
        }
        None => None,
    };
    let tls = match (&args.tls_cert, &args.tls_key) {
        (Some(c), Some(k)) => Some(TlsIdentity { cert_pem: read(c, "--tls-cert")?, key_pem: read(k, "--tls-key")? }),
        _ => None,
    };
    if tls.is_some() && pmtg_server::unix_path(&args.listen).is_some() {
        return Err(format!(
            "--listen {}: --tls-cert is for network listeners; a unix: socket is guarded by its file permissions",
            args.listen
        )
        .into());
    }
    let listener = pmtg_server::Listener::bind(&args.listen).await?;
    let addr = listener.address()?;
    let network = match &listener {
        pmtg_server::Listener::Tcp(l) => !l.local_addr()?.ip().is_loopback(),
        pmtg_server::Listener::Unix(..) => false,
    };
    if network {
        if token.is_none() {
            tracing::warn!(%addr, "listening on a non-loopback address without authentication: anyone who can reach it can run sessions (see --auth-token-file)");
        } else if tls.is_none() {
            tracing::warn!(%addr, "authentication is on but TLS is off: the token crosses the network in plaintext (see --tls-cert)");
        }
    }
    // The first stdout line is the bound address, for scripts using port 0.
    #[allow(clippy::print_stdout)]
    {
        println!("{addr}");
    }
    let config = ServerConfig {
        limits: Limits {
            max_sessions: args.max_sessions,
            max_envs_per_session: args.max_envs_per_session,
            idle_timeout: Duration::from_secs_f64(args.idle_timeout),
            max_message_bytes: args.max_message_bytes,
            call_timeout: (args.call_timeout > 0.0).then(|| Duration::from_secs_f64(args.call_timeout)),
            max_rollouts_per_call: args.max_rollouts_per_call,
            stream_spin: Duration::from_micros(args.stream_spin_us),
            steppers: args.steppers,
            stepper_spin: Duration::from_micros(args.stepper_spin_us),
        },
        auth_token: token,
        tls,
        report_key,
        ..ServerConfig::default()
    };
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let health = match &args.health_listen {
        Some(a) => Some(pmtg_server::Listener::bind(a).await.map_err(|e| format!("--health-listen {a}: {e}"))?),
        None => None,
    };
    let server = tokio::spawn(pmtg_server::run_with_health(
        listener,
        health,
        async {
            let _ = stop_rx.await;
        },
        config,
    ));
    shutdown_signal().await;
    let _ = stop_tx.send(());
    let grace = Duration::from_secs_f64(args.shutdown_grace.max(0.0));
    match tokio::time::timeout(grace, server).await {
        Ok(joined) => joined??,
        Err(_) => tracing::warn!(?grace, "in-flight calls did not finish within the grace period; exiting"),
    }
    Ok(())
}
