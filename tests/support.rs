//! Shared helpers for the integration tests: an in-process server on an
//! ephemeral loopback port, and the contract [`Target`] over gRPC.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::time::Duration;

use pmtg_core::contract::{KeyInfo, Target};
use pmtg_core::{AutoresetMode, EnvSpec, Overrides, ResetOutput, SeedSpec, StepOutput};
use pmtg_proto::client::{Client, RemoteSession};
use pmtg_server::{Limits, ServerConfig};
use tokio::sync::oneshot;

/// A running server; stopped when dropped.
#[derive(Debug)]
pub struct TestServer {
    /// The bound address.
    pub addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    handle: Option<tokio::task::JoinHandle<()>>,
}

impl TestServer {
    /// Starts a server with `limits` on 127.0.0.1:0 in the current runtime.
    pub async fn start(limits: Limits) -> Self {
        Self::start_with(ServerConfig { limits, ..ServerConfig::default() }).await
    }

    /// Starts a server with a full config (e.g. a test catalog).
    pub async fn start_with(config: ServerConfig) -> Self {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.expect("bind 127.0.0.1:0");
        let addr = listener.local_addr().expect("local addr");
        let (tx, rx) = oneshot::channel();
        let handle = tokio::spawn(async move {
            pmtg_server::run(
                listener,
                async {
                    let _ = rx.await;
                },
                config,
            )
            .await
            .expect("server run");
        });
        Self { addr, stop: Some(tx), handle: Some(handle) }
    }

    /// A connected client.
    pub async fn client(&self) -> Client {
        Client::connect(&self.addr.to_string()).await.expect("connect")
    }

    /// Signals shutdown without waiting (then [`TestServer::stop`] waits).
    pub fn begin_stop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }

    /// Stops the server and waits for it.
    pub async fn stop(mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(h) = self.handle.take() {
            tokio::time::timeout(Duration::from_secs(10), h).await.expect("server stops").expect("server task");
        }
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
    }
}

/// The contract target over gRPC: a private runtime, a server and a client.
#[derive(Debug)]
pub struct GrpcTarget {
    rt: tokio::runtime::Runtime,
    server: Option<TestServer>,
    client: Client,
}

impl GrpcTarget {
    /// Starts a server with default limits.
    pub fn start() -> Self {
        let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("runtime");
        let (server, client) = rt.block_on(async {
            let s = TestServer::start(Limits::default()).await;
            let c = s.client().await;
            (s, c)
        });
        Self { rt, server: Some(server), client }
    }
}

impl Drop for GrpcTarget {
    fn drop(&mut self) {
        if let Some(s) = self.server.take() {
            self.rt.block_on(s.stop());
        }
    }
}

impl Target for GrpcTarget {
    type Handle = RemoteSession;
    type Error = tonic::Status;
    fn create(
        &mut self,
        env_id: &str,
        overrides: &Overrides,
        seeds: &[u64],
        mode: AutoresetMode,
    ) -> Result<(RemoteSession, EnvSpec), tonic::Status> {
        let s = self.rt.block_on(self.client.create(
            env_id,
            overrides,
            seeds.len(),
            &SeedSpec::Each(seeds.to_vec()),
            mode,
        ))?;
        let spec = s.spec().clone();
        Ok((s, spec))
    }
    fn reset(
        &mut self,
        h: &mut RemoteSession,
        seeds: &SeedSpec,
        mask: Option<&[bool]>,
        configs: &[Overrides],
    ) -> Result<ResetOutput, tonic::Status> {
        self.rt.block_on(h.reset_with(seeds, mask, configs))
    }
    fn config_keys(&mut self, env_id: &str) -> Result<Vec<KeyInfo>, tonic::Status> {
        // The keys as ListEnvs describes them: what a client can know.
        let envs = self.rt.block_on(self.client.raw().list_envs(pmtg_proto::proto::ListEnvsRequest {}))?.into_inner();
        let env = envs
            .envs
            .into_iter()
            .find(|e| e.id == env_id)
            .ok_or_else(|| tonic::Status::not_found(format!("ListEnvs has no {env_id:?}")))?;
        env.config_keys
            .into_iter()
            .map(|k| {
                let default = k.default_value.map(|v| HashMap::from([(k.name.clone(), v)])).unwrap_or_default();
                let default = pmtg_proto::codec::overrides_from_proto(default)
                    .map_err(|e| tonic::Status::data_loss(e.to_string()))?
                    .remove(&k.name)
                    .ok_or_else(|| tonic::Status::data_loss(format!("{}: no default", k.name)))?;
                let range = k.min.zip(k.max);
                Ok(KeyInfo { name: k.name, default, range, per_episode: k.per_episode })
            })
            .collect()
    }
    fn step(&mut self, h: &mut RemoteSession, actions: &[f32]) -> Result<StepOutput, tonic::Status> {
        self.rt.block_on(h.step(actions))
    }
    fn render(&mut self, h: &mut RemoteSession, width: u32, height: u32) -> Result<Vec<Vec<u8>>, tonic::Status> {
        self.rt.block_on(h.render(&[], width, height))
    }
}
