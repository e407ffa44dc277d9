//! `pmtg-server`: hosts the pmtg environments behind the `pmtg.v1` gRPC API.
//!
//! The service is thin: it decodes a request, calls the tonic-free domain
//! ([`pmtg_core`]) off the async runtime, and encodes the answer. Start it
//! with [`run`]. The API's messages, codecs and typed client are the
//! `pmtg-proto` crate, which clients link instead of this one.

mod error;
mod evaluations;
mod registry;
pub mod security;
mod service;
mod steppers;

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use pmtg_core::Catalog;
use pmtg_proto::proto;
use tokio::net::{TcpListener, UnixListener};
use tokio_stream::StreamExt;
use tokio_stream::wrappers::{TcpListenerStream, UnixListenerStream};

pub use error::ServerError;
pub use pmtg_proto::PROTOCOL_VERSION;
pub use registry::{INLINE_STEP_BUDGET, Limits, Registry};

/// Server settings.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// Session and batch limits, idle timeout, message size, call deadline.
    pub limits: Limits,
    /// The environments to host.
    pub catalog: Catalog,
    /// Bearer token every `pmtg.v1` and reflection call must carry; `None`:
    /// no authentication. Health checks never need it.
    pub auth_token: Option<String>,
    /// Serve TLS with this certificate and key; `None`: plaintext HTTP/2.
    pub tls: Option<security::TlsIdentity>,
    /// The evaluation suites to run (default: `envs/suites.toml`'s).
    pub suites: pmtg_core::eval::Suites,
    /// Key of the evaluation reports' HMAC-SHA-256 digest; `None`: plain
    /// SHA-256 (detects edits, but anyone can recompute it).
    pub report_key: Option<Vec<u8>>,
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self {
            limits: Limits::default(),
            catalog: pmtg_envs::catalog(),
            auth_token: None,
            tls: None,
            suites: pmtg_envs::suites::suites(),
            report_key: None,
        }
    }
}

/// `target`, or else a server with `config` on 127.0.0.1:0 in `rt` (for
/// benchmarks and load tests that measure the server in their own process).
/// Returns the address to connect to and, for the local server, the sender
/// that stops it (it also stops when the sender is dropped).
pub fn target_or_local(
    rt: &tokio::runtime::Runtime,
    target: Option<&str>,
    config: ServerConfig,
) -> std::io::Result<(String, Option<tokio::sync::oneshot::Sender<()>>)> {
    if let Some(t) = target {
        return Ok((t.to_owned(), None));
    }
    let listener = rt.block_on(TcpListener::bind("127.0.0.1:0"))?;
    let addr = listener.local_addr()?;
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    rt.spawn(run(
        listener,
        async {
            let _ = rx.await;
        },
        config,
    ));
    Ok((addr.to_string(), Some(tx)))
}

/// tonic reports a request over the decoding limit as OUT_OF_RANGE; gRPC's
/// convention (and this API's contract) is RESOURCE_EXHAUSTED. Rewrites the
/// status of those trailers-only responses and leaves every other one alone.
fn oversized_is_resource_exhausted(mut resp: http::Response<tonic::body::Body>) -> http::Response<tonic::body::Body> {
    let h = resp.headers_mut();
    let out_of_range = h.get("grpc-status").is_some_and(|v| v.as_bytes() == b"11");
    let too_large = h.get("grpc-message").is_some_and(|m| {
        let m = m.as_bytes();
        m.windows(9).any(|w| w == b"too large") || m.windows(11).any(|w| w == b"too%20large")
    });
    if out_of_range && too_large {
        h.insert("grpc-status", http::HeaderValue::from_static("8"));
    }
    resp
}

/// Where the server listens: a TCP socket, or a Unix domain socket (the
/// same-host fast path; `pmtg-server --listen unix:/path/to.sock`).
#[derive(Debug)]
pub enum Listener {
    /// A bound TCP listener.
    Tcp(TcpListener),
    /// A bound Unix socket listener and its path (removed when the server stops).
    Unix(UnixListener, std::path::PathBuf),
}

impl From<TcpListener> for Listener {
    fn from(l: TcpListener) -> Self {
        Listener::Tcp(l)
    }
}

impl Listener {
    /// The address as clients name it: `127.0.0.1:PORT` or `unix:/path`.
    pub fn address(&self) -> std::io::Result<String> {
        Ok(match self {
            Listener::Tcp(l) => l.local_addr()?.to_string(),
            Listener::Unix(_, p) => format!("unix:{}", p.display()),
        })
    }

    /// Binds `unix:PATH` (or `unix://PATH`) or a TCP `HOST:PORT`. A Unix
    /// socket file left by a server that is gone is replaced; one that a live
    /// server answers on is refused. The socket is made owner-only (0600):
    /// on a shared host the file permissions decide who may connect.
    pub async fn bind(address: &str) -> std::io::Result<Self> {
        let Some(path) = unix_path(address) else {
            let addr: std::net::SocketAddr = address.parse().map_err(|e| {
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    format!("--listen {address:?}: not HOST:PORT or unix:/path ({e})"),
                )
            })?;
            return Ok(Listener::Tcp(TcpListener::bind(addr).await?));
        };
        let path = std::path::PathBuf::from(path);
        if path.exists() {
            use std::os::unix::fs::FileTypeExt;
            let is_socket = std::fs::symlink_metadata(&path)?.file_type().is_socket();
            if !is_socket || std::os::unix::net::UnixStream::connect(&path).is_ok() {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::AddrInUse,
                    format!(
                        "--listen unix:{}: {}",
                        path.display(),
                        if is_socket { "a server is listening there" } else { "the path exists and is not a socket" }
                    ),
                ));
            }
            std::fs::remove_file(&path)?;
        }
        let listener = UnixListener::bind(&path)?;
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600))?;
        Ok(Listener::Unix(listener, path))
    }
}

pub use pmtg_proto::client::unix_path;

/// Serves `pmtg.v1` (plus health and reflection) on `listener` until
/// `shutdown` resolves; then stops taking new sessions and lets in-flight
/// calls finish.
pub async fn run(
    listener: impl Into<Listener>,
    shutdown: impl Future<Output = ()> + Send + 'static,
    config: ServerConfig,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    run_with_health(listener, None, shutdown, config).await
}

/// [`run`], and `grpc.health.v1` alone on `health` too, plaintext and
/// without a token whatever the main listener does (Kubernetes' native gRPC
/// probes speak neither TLS nor tokens). From `shutdown` on it reports
/// NOT_SERVING until the main listener has drained.
pub async fn run_with_health(
    listener: impl Into<Listener>,
    health: Option<Listener>,
    shutdown: impl Future<Output = ()> + Send + 'static,
    config: ServerConfig,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let listener = listener.into();
    if config.tls.is_some() && matches!(listener, Listener::Unix(..)) {
        return Err("TLS is for network listeners; a unix: socket is guarded by its file permissions".into());
    }
    if let Some(t) = &config.auth_token {
        security::validate_token(t)?;
    }
    let registry = Arc::new(Registry::new(config.catalog, config.limits).with_suites(config.suites, config.report_key));
    let limits = registry.limits();
    let reaper = registry.clone().spawn_reaper();

    let (health_reporter, health_service) = tonic_health::server::health_reporter();
    health_reporter.set_serving::<proto::env_service_server::EnvServiceServer<service::EnvServiceImpl>>().await;
    let reflection = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(proto::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()?;
    let env_service = proto::env_service_server::EnvServiceServer::new(service::EnvServiceImpl::new(
        registry.clone(),
        config.auth_token.is_some(),
    ))
    .max_decoding_message_size(limits.max_message_bytes)
    .max_encoding_message_size(limits.max_message_bytes);
    let auth = security::BearerAuth::new(config.auth_token.as_deref());
    let (a1, a2) = (auth.clone(), auth);
    let env_service = tonic::service::interceptor::InterceptedService::new(env_service, move |r| a1.check(r));
    let reflection = tonic::service::interceptor::InterceptedService::new(reflection, move |r| a2.check(r));

    let addr = listener.address()?;
    tracing::info!(
        %addr,
        auth = config.auth_token.is_some(),
        tls = config.tls.is_some(),
        max_message_bytes = limits.max_message_bytes,
        call_timeout = ?limits.call_timeout,
        "pmtg-server listening"
    );
    let reg = registry.clone();
    let shutdown = async move {
        shutdown.await;
        tracing::info!("shutdown requested: refusing new sessions, finishing in-flight calls");
        reg.begin_shutdown();
        health_reporter.set_not_serving::<proto::env_service_server::EnvServiceServer<service::EnvServiceImpl>>().await;
    };
    let (health_stop, health_stopped) = tokio::sync::oneshot::channel::<()>();
    let health_task = match health {
        Some(h) => {
            let h_addr = h.address()?;
            tracing::info!(addr = %h_addr, "grpc.health.v1 also on a plaintext health listener");
            let router = tonic::transport::Server::builder().add_service(health_service.clone());
            let stop = async {
                let _ = health_stopped.await;
            };
            Some(tokio::spawn(async move {
                match h {
                    Listener::Tcp(l) => router.serve_with_incoming_shutdown(TcpListenerStream::new(l), stop).await,
                    Listener::Unix(l, path) => {
                        let r = router.serve_with_incoming_shutdown(UnixListenerStream::new(l), stop).await;
                        let _ = std::fs::remove_file(&path);
                        r
                    }
                }
            }))
        }
        None => None,
    };
    let mut builder = tonic::transport::Server::builder();
    if let Some(tls) = &config.tls {
        let identity = tonic::transport::Identity::from_pem(&tls.cert_pem, &tls.key_pem);
        builder = builder.tls_config(tonic::transport::ServerTlsConfig::new().identity(identity))?;
    }
    let router = builder
        .layer(tower::util::MapResponseLayer::new(oversized_is_resource_exhausted))
        .http2_keepalive_interval(Some(Duration::from_secs(30)))
        .add_service(health_service)
        .add_service(reflection)
        .add_service(env_service);
    let result = match listener {
        Listener::Tcp(listener) => {
            // Server::tcp_nodelay only applies to sockets tonic binds itself; without
            // it here, responses of a few KB wait ~40 ms on Nagle + delayed ACK.
            let incoming = TcpListenerStream::new(listener).map(|conn| {
                conn.and_then(|stream| {
                    stream.set_nodelay(true)?;
                    Ok(stream)
                })
            });
            router.serve_with_incoming_shutdown(incoming, shutdown).await
        }
        Listener::Unix(listener, path) => {
            let r = router.serve_with_incoming_shutdown(UnixListenerStream::new(listener), shutdown).await;
            let _ = std::fs::remove_file(&path);
            r
        }
    };
    let _ = health_stop.send(());
    if let Some(t) = health_task {
        let _ = t.await;
    }
    reaper.abort();
    registry.close_all();
    tracing::info!("pmtg-server stopped");
    Ok(result?)
}
