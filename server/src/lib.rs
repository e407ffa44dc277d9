//! `pmtg-server`: hosts the pmtg environments behind the `pmtg.v1` gRPC API.
//!
//! The service is thin: it decodes a request, calls the tonic-free domain
//! ([`pmtg_core`]) off the async runtime, and encodes the answer. Start it
//! with [`run`]. The API's messages, codecs and typed client are the
//! `pmtg-proto` crate, which clients link instead of this one.

mod error;
mod registry;
pub mod security;
mod service;

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use pmtg_core::Catalog;
use pmtg_proto::proto;
use tokio::net::TcpListener;
use tokio_stream::StreamExt;
use tokio_stream::wrappers::TcpListenerStream;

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
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self { limits: Limits::default(), catalog: pmtg_envs::catalog(), auth_token: None, tls: None }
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

/// Serves `pmtg.v1` (plus health and reflection) on `listener` until
/// `shutdown` resolves; then stops taking new sessions and lets in-flight
/// calls finish.
pub async fn run(
    listener: TcpListener,
    shutdown: impl Future<Output = ()> + Send + 'static,
    config: ServerConfig,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    if let Some(t) = &config.auth_token {
        security::validate_token(t)?;
    }
    let registry = Arc::new(Registry::new(config.catalog, config.limits));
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

    let addr = listener.local_addr()?;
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
    // Server::tcp_nodelay only applies to sockets tonic binds itself; without
    // it here, responses of a few KB wait ~40 ms on Nagle + delayed ACK.
    let incoming = TcpListenerStream::new(listener).map(|conn| {
        conn.and_then(|stream| {
            stream.set_nodelay(true)?;
            Ok(stream)
        })
    });
    let mut builder = tonic::transport::Server::builder();
    if let Some(tls) = &config.tls {
        let identity = tonic::transport::Identity::from_pem(&tls.cert_pem, &tls.key_pem);
        builder = builder.tls_config(tonic::transport::ServerTlsConfig::new().identity(identity))?;
    }
    let result = builder
        .layer(tower::util::MapResponseLayer::new(oversized_is_resource_exhausted))
        .http2_keepalive_interval(Some(Duration::from_secs(30)))
        .add_service(health_service)
        .add_service(reflection)
        .add_service(env_service)
        .serve_with_incoming_shutdown(incoming, shutdown)
        .await;
    reaper.abort();
    registry.close_all();
    tracing::info!("pmtg-server stopped");
    Ok(result?)
}
