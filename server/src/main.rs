//! `pmtg-server`: parses the command line, binds, and calls [`pmtg_server::run`].

use std::net::SocketAddr;
use std::time::Duration;

use clap::Parser;
use pmtg_server::{Limits, ServerConfig};

/// Hosts the pmtg reinforcement-learning environments over gRPC (pmtg.v1).
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Address to listen on. Port 0 picks a free port; the bound address is
    /// printed as the first line on stdout.
    #[arg(long, default_value = "127.0.0.1:50051")]
    listen: SocketAddr,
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
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()))
        .init();
    let args = Args::parse();
    if args.idle_timeout.is_nan() || args.idle_timeout <= 0.0 {
        return Err(format!("--idle-timeout: {} must be a positive number of seconds", args.idle_timeout).into());
    }
    let listener = tokio::net::TcpListener::bind(args.listen).await?;
    let addr = listener.local_addr()?;
    if !addr.ip().is_loopback() {
        tracing::warn!(%addr, "listening on a non-loopback address without authentication");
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
        },
        ..ServerConfig::default()
    };
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(pmtg_server::run(
        listener,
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
