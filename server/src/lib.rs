//! `pmtg-server`: hosts the pmtg environments behind the `pmtg.v1` gRPC API.
//!
//! The service is thin: it decodes a request, calls the tonic-free domain
//! ([`pmtg_core`]) off the async runtime, and encodes the answer. Start it
//! with [`run`]; [`client`] is a typed Rust client.

pub mod client;
mod conversions;
mod registry;
mod service;

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use pmtg_core::Catalog;
use tokio::net::TcpListener;
use tokio_stream::StreamExt;
use tokio_stream::wrappers::TcpListenerStream;

pub use conversions::{decode_f32, encode_f32};
pub use registry::{INLINE_STEP_BUDGET, Limits, Registry};

/// The generated `pmtg.v1` messages, server and client.
#[allow(missing_docs, missing_debug_implementations, clippy::all)]
pub mod proto {
    tonic::include_proto!("pmtg.v1");
    /// The encoded file descriptor set of `proto/pmtg/v1` (for reflection).
    pub const FILE_DESCRIPTOR_SET: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/pmtg_v1_descriptor.bin"));
}

/// Server settings.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// Session and batch limits, idle timeout.
    pub limits: Limits,
    /// The environments to host.
    pub catalog: Catalog,
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self { limits: Limits::default(), catalog: Catalog::standard() }
    }
}

/// Serves `pmtg.v1` (plus health and reflection) on `listener` until
/// `shutdown` resolves; then stops taking new sessions and lets in-flight
/// calls finish.
pub async fn run(
    listener: TcpListener,
    shutdown: impl Future<Output = ()> + Send + 'static,
    config: ServerConfig,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let registry = Arc::new(Registry::new(config.catalog, config.limits));
    let reaper = registry.clone().spawn_reaper();

    let (health_reporter, health_service) = tonic_health::server::health_reporter();
    health_reporter.set_serving::<proto::env_service_server::EnvServiceServer<service::EnvServiceImpl>>().await;
    let reflection = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(proto::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()?;
    let env_service = proto::env_service_server::EnvServiceServer::new(service::EnvServiceImpl::new(registry.clone()));

    let addr = listener.local_addr()?;
    tracing::info!(%addr, "pmtg-server listening");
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
    let result = tonic::transport::Server::builder()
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
