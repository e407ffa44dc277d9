//! A typed Rust client for `pmtg.v1`, returning domain types.

use std::time::Duration;

use pmtg_core::rollout::BatchEnv;
use pmtg_core::{AutoresetMode, Config, EnvSpec, Overrides, ResetOutput, SeedSpec, StepOutput};

use crate::PROTOCOL_VERSION;
use tokio::net::UnixStream;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::metadata::MetadataValue;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::{Certificate, Channel, ClientTlsConfig, Endpoint};
use tonic::{Status, Streaming};

/// The metadata key the token travels in (`authorization: Bearer <token>`).
pub const AUTH_HEADER: &str = "authorization";

/// A client-side interceptor that adds `authorization: Bearer <token>`.
#[derive(Clone, Default)]
pub struct AddToken {
    value: Option<MetadataValue<tonic::metadata::Ascii>>,
}

impl std::fmt::Debug for AddToken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AddToken").field("set", &self.value.is_some()).finish()
    }
}

impl AddToken {
    /// `None` adds nothing. Errors when the token is not visible ASCII.
    pub fn new(token: Option<&str>) -> Result<Self, String> {
        let value = token
            .map(|t| {
                MetadataValue::try_from(format!("Bearer {t}"))
                    .map_err(|_| "the token must be visible ASCII (no spaces or control characters)".to_owned())
            })
            .transpose()?;
        Ok(Self { value })
    }
}

impl tonic::service::Interceptor for AddToken {
    fn call(&mut self, mut req: tonic::Request<()>) -> Result<tonic::Request<()>, Status> {
        if let Some(v) = &self.value {
            req.metadata_mut().insert(AUTH_HEADER, v.clone());
        }
        Ok(req)
    }
}

/// The generated client with the token interceptor.
pub type RawClient = EnvServiceClient<InterceptedService<Channel, AddToken>>;

/// How to connect: token, TLS, timeouts.
#[derive(Debug, Clone)]
pub struct ClientOptions {
    /// Bearer token sent with every call.
    pub token: Option<String>,
    /// Use TLS, trusting this PEM CA certificate (or the server's self-signed one).
    pub tls_ca_pem: Option<Vec<u8>>,
    /// The name the server certificate must carry (default: the target's host).
    pub tls_domain: Option<String>,
    /// Connect timeout.
    pub connect_timeout: Duration,
    /// Largest response message accepted (bytes).
    pub max_message_bytes: usize,
}

impl Default for ClientOptions {
    fn default() -> Self {
        Self {
            token: None,
            tls_ca_pem: None,
            tls_domain: None,
            connect_timeout: Duration::from_secs(5),
            max_message_bytes: 64 * 1024 * 1024,
        }
    }
}

/// Connects a channel to `target` ("host:port" or a URI) under `opts`.
pub async fn connect_channel(target: &str, opts: &ClientOptions) -> Result<Channel, String> {
    if let Some(path) = unix_path(target) {
        // A Unix domain socket: the same HTTP/2 channel over a local stream;
        // the URI is a placeholder.
        if opts.tls_ca_pem.is_some() {
            return Err(format!("{target}: TLS is for network targets, not unix: sockets"));
        }
        let path = path.to_owned();
        let endpoint = Endpoint::from_static("http://localhost").connect_timeout(opts.connect_timeout);
        return endpoint
            .connect_with_connector(tower::service_fn(move |_: tonic::transport::Uri| {
                let path = path.clone();
                async move { Ok::<_, std::io::Error>(hyper_util::rt::TokioIo::new(UnixStream::connect(path).await?)) }
            }))
            .await
            .map_err(|e| error_chain(target, &e));
    }
    let scheme = if opts.tls_ca_pem.is_some() { "https" } else { "http" };
    let uri = if target.contains("://") { target.to_owned() } else { format!("{scheme}://{target}") };
    let mut endpoint = Endpoint::from_shared(uri.clone())
        .map_err(|e| format!("{target}: {e}"))?
        .connect_timeout(opts.connect_timeout)
        .tcp_nodelay(true);
    if let Some(ca) = &opts.tls_ca_pem {
        let mut tls = ClientTlsConfig::new().ca_certificate(Certificate::from_pem(ca));
        if let Some(d) = &opts.tls_domain {
            tls = tls.domain_name(d.clone());
        }
        endpoint = endpoint.tls_config(tls).map_err(|e| format!("{target}: TLS: {e}"))?;
    }
    endpoint.connect().await.map_err(|e| error_chain(target, &e))
}

/// The path of a `unix:PATH` or `unix://PATH` address, or None for a TCP
/// one: the one parser for the server's `--listen` and every client target.
pub fn unix_path(address: &str) -> Option<&str> {
    let rest = address.strip_prefix("unix:")?;
    Some(rest.strip_prefix("//").unwrap_or(rest))
}

/// `target: error: its source: ...`, the whole chain (tonic's top-level
/// "transport error" alone says nothing).
fn error_chain(target: &str, e: &tonic::transport::Error) -> String {
    use std::error::Error as _;
    let mut msg = format!("{target}: {e}");
    let mut src = e.source();
    while let Some(s) = src {
        msg += &format!(": {s}");
        src = s.source();
    }
    msg
}

/// The generated client on `channel` with the token of `opts`.
pub fn raw_client(channel: Channel, opts: &ClientOptions) -> Result<RawClient, String> {
    Ok(EnvServiceClient::with_interceptor(channel, AddToken::new(opts.token.as_deref())?)
        .max_decoding_message_size(opts.max_message_bytes)
        .max_encoding_message_size(opts.max_message_bytes))
}

use crate::codec::{
    autoreset_to_proto, config_to_proto, decode_f32, encode_f32, episode_configs_to_proto, overrides_from_proto,
    seed_fields, spec_from_proto,
};
use crate::proto::{self, env_service_client::EnvServiceClient};

fn floats(bytes: &[u8], field: &str) -> Result<Vec<f32>, Status> {
    decode_f32(bytes).ok_or_else(|| Status::data_loss(format!("{field}: {} bytes is not a float32 array", bytes.len())))
}

/// Builds the create request shared by the unary and streaming paths.
pub fn create_request(
    env_id: &str,
    overrides: &Overrides,
    num_envs: usize,
    seeds: &SeedSpec,
    mode: AutoresetMode,
) -> proto::CreateSessionRequest {
    let (seed, seeds) = seed_fields(seeds);
    proto::CreateSessionRequest {
        env_id: env_id.to_owned(),
        config: config_to_proto(overrides),
        num_envs: num_envs as u32,
        seed,
        seeds,
        autoreset_mode: autoreset_to_proto(mode) as i32,
        client_protocol_version: PROTOCOL_VERSION.to_owned(),
    }
}

/// Builds the reset request shared by the unary and streaming paths.
pub fn reset_request(
    session_id: &str,
    seeds: &SeedSpec,
    mask: Option<&[bool]>,
    configs: &[Overrides],
) -> proto::ResetRequest {
    let (seed, seeds) = seed_fields(seeds);
    proto::ResetRequest {
        session_id: session_id.to_owned(),
        seed,
        seeds,
        reset_mask: mask.map(|m| m.iter().map(|&b| u8::from(b)).collect()).unwrap_or_default(),
        episode_configs: episode_configs_to_proto(configs),
    }
}

/// Decodes a step response.
pub fn step_output(r: proto::StepResponse) -> Result<StepOutput, Status> {
    let opt = |b: &[u8], f: &str| if b.is_empty() { Ok(None) } else { floats(b, f).map(Some) };
    Ok(StepOutput {
        observations: floats(&r.observations, "observations")?,
        rewards: floats(&r.rewards, "rewards")?,
        terminated: r.terminated,
        truncated: r.truncated,
        infos: floats(&r.infos, "infos")?,
        final_observations: opt(&r.final_observations, "final_observations")?,
        final_infos: opt(&r.final_infos, "final_infos")?,
    })
}

/// Decodes a reset response.
pub fn reset_output(r: proto::ResetResponse) -> Result<ResetOutput, Status> {
    Ok(ResetOutput { observations: floats(&r.observations, "observations")?, infos: floats(&r.infos, "infos")? })
}

/// A connection to a pmtg server.
#[derive(Debug, Clone)]
pub struct Client {
    inner: RawClient,
}

impl Client {
    /// Connects to `target` ("127.0.0.1:50051" or "http://127.0.0.1:50051"),
    /// plaintext and without a token.
    pub async fn connect(target: &str) -> Result<Self, String> {
        Self::connect_with(target, &ClientOptions::default()).await
    }

    /// Connects under `opts` (token, TLS).
    pub async fn connect_with(target: &str, opts: &ClientOptions) -> Result<Self, String> {
        Ok(Self { inner: raw_client(connect_channel(target, opts).await?, opts)? })
    }

    /// The generated client, for calls this wrapper does not cover.
    pub fn raw(&self) -> RawClient {
        self.inner.clone()
    }

    /// Creates a session.
    pub async fn create(
        &self,
        env_id: &str,
        overrides: &Overrides,
        num_envs: usize,
        seeds: &SeedSpec,
        mode: AutoresetMode,
    ) -> Result<RemoteSession, Status> {
        let mut inner = self.inner.clone();
        let r = inner.create_session(create_request(env_id, overrides, num_envs, seeds, mode)).await?.into_inner();
        let spec = r.spec.as_ref().and_then(spec_from_proto).ok_or_else(|| Status::data_loss("create: no spec"))?;
        Ok(RemoteSession { inner, id: r.session_id, spec, num_envs: r.num_envs as usize, seeds: r.seeds })
    }

    /// The resolved config (defaults filled in) and specs of `env_id` under
    /// `overrides`, as the server resolves them (`DescribeEnv`).
    pub async fn describe(&self, env_id: &str, overrides: &Overrides) -> Result<(Config, EnvSpec), Status> {
        let req = proto::DescribeEnvRequest { env_id: env_id.to_owned(), config: config_to_proto(overrides) };
        let r = self.inner.clone().describe_env(req).await?.into_inner();
        let spec = r.spec.as_ref().and_then(spec_from_proto).ok_or_else(|| Status::data_loss("describe: no spec"))?;
        let values = overrides_from_proto(r.config).map_err(|e| Status::data_loss(format!("describe: {e}")))?;
        Ok((Config::from_resolved(values), spec))
    }

    /// Runs one episode of `policy` per seed on the server (`RunEpisodes`)
    /// and returns the results in seed order. `record_infos` brings every
    /// step's info row along (for evaluations).
    pub async fn run_episodes(
        &self,
        env_id: &str,
        overrides: &Overrides,
        policy: proto::Policy,
        seeds: &[u64],
        record_infos: bool,
    ) -> Result<Vec<proto::EpisodeResult>, Status> {
        let req = proto::RunEpisodesRequest {
            env_id: env_id.to_owned(),
            config: config_to_proto(overrides),
            policy: Some(policy),
            seeds: seeds.to_vec(),
            record_infos,
        };
        let mut stream = self.inner.clone().run_episodes(req).await?.into_inner();
        let mut out: Vec<Option<proto::EpisodeResult>> = vec![None; seeds.len()];
        while let Some(r) = stream.message().await? {
            let i = r.index as usize;
            let slot = out
                .get_mut(i)
                .ok_or_else(|| Status::data_loss(format!("RunEpisodes: result index {i} out of range")))?;
            *slot = Some(r);
        }
        out.into_iter()
            .enumerate()
            .map(|(i, r)| r.ok_or_else(|| Status::data_loss(format!("RunEpisodes: no result for seed index {i}"))))
            .collect()
    }

    /// Creates a one-copy session from a snapshot ([`RemoteSession::snapshot`]);
    /// returns it with its current observation and info and the state hash.
    pub async fn restore(&self, snapshot: Vec<u8>) -> Result<(RemoteSession, ResetOutput, String), Status> {
        let mut inner = self.inner.clone();
        let req = proto::RestoreSnapshotRequest { snapshot, client_protocol_version: PROTOCOL_VERSION.to_owned() };
        let r = inner.restore_snapshot(req).await?.into_inner();
        let c = r.session.ok_or_else(|| Status::data_loss("restore: no session"))?;
        let spec = c.spec.as_ref().and_then(spec_from_proto).ok_or_else(|| Status::data_loss("restore: no spec"))?;
        let current = reset_output(proto::ResetResponse { observations: r.observations, infos: r.infos })?;
        let session = RemoteSession { inner, id: c.session_id, spec, num_envs: c.num_envs as usize, seeds: c.seeds };
        Ok((session, current, r.state_hash))
    }

    /// The evaluation suites the server runs (`ListSuites`).
    pub async fn list_suites(&self) -> Result<Vec<proto::SuiteInfo>, Status> {
        Ok(self.inner.clone().list_suites(proto::ListSuitesRequest {}).await?.into_inner().suites)
    }

    /// Starts a run of suite `suite` (`StartEvaluation`); `client` names this
    /// client in the report.
    pub async fn start_evaluation(&self, suite: &str, client: &str) -> Result<RemoteEvaluation, Status> {
        let mut inner = self.inner.clone();
        let req = proto::StartEvaluationRequest {
            suite: suite.to_owned(),
            client: client.to_owned(),
            client_protocol_version: PROTOCOL_VERSION.to_owned(),
        };
        let r = inner.start_evaluation(req).await?.into_inner();
        let spec = r.spec.as_ref().and_then(spec_from_proto).ok_or_else(|| Status::data_loss("evaluation: no spec"))?;
        let observation = floats(&r.observation, "observation")?;
        let suite = r.suite.ok_or_else(|| Status::data_loss("evaluation: no suite"))?;
        Ok(RemoteEvaluation { inner, id: r.evaluation_id, suite, spec, observation })
    }

    /// Runs suite `suite` to its end with `policy(observation, action)` and
    /// returns the report's JSON text (exactly as the server wrote it, so its
    /// digest verifies). `progress(ended episode)` is called after each episode.
    pub async fn evaluate(
        &self,
        suite: &str,
        client: &str,
        mut policy: impl FnMut(&[f32], &mut [f32]),
        mut progress: impl FnMut(&proto::EpisodeMetrics),
    ) -> Result<String, Status> {
        let mut e = self.start_evaluation(suite, client).await?;
        let mut action = vec![0.0f32; e.spec.action.dim()];
        let mut obs = e.observation.clone();
        loop {
            policy(&obs, &mut action);
            let r = e.step(&action).await?;
            if let Some(m) = &r.ended {
                progress(m);
            }
            if r.finished {
                return Ok(r.report_json);
            }
            obs = floats(&r.observation, "observation")?;
        }
    }

    /// Opens a Session stream.
    pub async fn stream(&self) -> Result<StreamSession, Status> {
        let (tx, rx) = mpsc::channel(16);
        let responses = self.inner.clone().session(ReceiverStream::new(rx)).await?.into_inner();
        Ok(StreamSession { tx, responses })
    }
}

/// A running evaluation driven by unary calls.
#[derive(Debug)]
pub struct RemoteEvaluation {
    inner: RawClient,
    /// The evaluation id.
    pub id: String,
    /// The suite.
    pub suite: proto::SuiteInfo,
    /// The env's spec under the suite's config.
    pub spec: EnvSpec,
    /// The first observation.
    pub observation: Vec<f32>,
}

impl RemoteEvaluation {
    /// One step (`EvaluationStep`).
    pub async fn step(&mut self, action: &[f32]) -> Result<proto::EvaluationStepResponse, Status> {
        let req = proto::EvaluationStepRequest { evaluation_id: self.id.clone(), action: encode_f32(action) };
        Ok(self.inner.evaluation_step(req).await?.into_inner())
    }
}

/// A session driven by unary calls.
#[derive(Debug)]
pub struct RemoteSession {
    inner: RawClient,
    id: String,
    spec: EnvSpec,
    num_envs: usize,
    seeds: Vec<u64>,
}

impl RemoteSession {
    /// The session id.
    pub fn id(&self) -> &str {
        &self.id
    }
    /// Specs of one copy.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    /// Number of copies.
    pub fn num_envs(&self) -> usize {
        self.num_envs
    }
    /// The seeds the copies started from.
    pub fn seeds(&self) -> &[u64] {
        &self.seeds
    }

    /// Resets (all copies, or those in `mask`).
    pub async fn reset(&mut self, seeds: &SeedSpec, mask: Option<&[bool]>) -> Result<ResetOutput, Status> {
        self.reset_with(seeds, mask, &[]).await
    }

    /// Resets with per-copy episode configs (empty: every copy keeps its
    /// own; else one per copy, see `ResetRequest.episode_configs`).
    pub async fn reset_with(
        &mut self,
        seeds: &SeedSpec,
        mask: Option<&[bool]>,
        configs: &[Overrides],
    ) -> Result<ResetOutput, Status> {
        let r = self.inner.reset(reset_request(&self.id, seeds, mask, configs)).await?.into_inner();
        reset_output(r)
    }

    /// A snapshot of copy `env_index` and its state hash (`SaveSnapshot`).
    pub async fn snapshot(&mut self, env_index: usize) -> Result<(Vec<u8>, String), Status> {
        let req = proto::SaveSnapshotRequest { session_id: self.id.clone(), env_index: env_index as u32 };
        let r = self.inner.save_snapshot(req).await?.into_inner();
        Ok((r.snapshot, r.state_hash))
    }

    /// Frames of the copies `env_indices` (every copy if empty), drawn by
    /// the server (`Render`): per copy, `width * height * 3` bytes of RGB,
    /// row-major from the top-left.
    pub async fn render(&mut self, env_indices: &[u32], width: u32, height: u32) -> Result<Vec<Vec<u8>>, Status> {
        let req =
            proto::RenderRequest { session_id: self.id.clone(), env_indices: env_indices.to_vec(), width, height };
        let r = self.inner.render(req).await?.into_inner();
        Ok(r.frames.into_iter().map(|f| f.rgb).collect())
    }

    /// Steps with `[num_envs, action_dim]` actions.
    pub async fn step(&mut self, actions: &[f32]) -> Result<StepOutput, Status> {
        let r = self
            .inner
            .step(proto::StepRequest { session_id: self.id.clone(), actions: encode_f32(actions) })
            .await?
            .into_inner();
        step_output(r)
    }

    /// Closes the session.
    pub async fn close(mut self) -> Result<(), Status> {
        self.inner.close_session(proto::CloseSessionRequest { session_id: self.id }).await?;
        Ok(())
    }
}

/// A bidirectional Session stream: one response per request, in order.
#[derive(Debug)]
pub struct StreamSession {
    tx: mpsc::Sender<proto::SessionRequest>,
    responses: Streaming<proto::SessionResponse>,
}

impl StreamSession {
    /// Sends one request and waits for its response; an `error` response
    /// becomes an `Err(Status)`.
    pub async fn call(
        &mut self,
        request: proto::session_request::Request,
    ) -> Result<proto::session_response::Response, Status> {
        self.tx
            .send(proto::SessionRequest { request: Some(request) })
            .await
            .map_err(|_| Status::unavailable("session stream closed"))?;
        let resp = self.responses.message().await?.ok_or_else(|| Status::unavailable("session stream ended"))?;
        match resp.response {
            Some(proto::session_response::Response::Error(e)) => Err(Status::new(e.code.into(), e.message)),
            Some(r) => Ok(r),
            None => Err(Status::data_loss("empty session response")),
        }
    }
}

/// A session created on a Session stream, stepped through it: the same calls
/// as [`RemoteSession`], one stream message each way per call.
#[derive(Debug)]
pub struct StreamedSession {
    stream: StreamSession,
    id: String,
}

impl StreamedSession {
    /// Opens a stream on `client` and creates a session on it.
    pub async fn create(
        client: &Client,
        env_id: &str,
        overrides: &Overrides,
        num_envs: usize,
        seeds: &SeedSpec,
        mode: AutoresetMode,
    ) -> Result<Self, Status> {
        use proto::{session_request::Request as Rq, session_response::Response as Rs};
        let mut stream = client.stream().await?;
        let req = create_request(env_id, overrides, num_envs, seeds, mode);
        let Rs::Create(c) = stream.call(Rq::Create(req)).await? else {
            return Err(Status::data_loss("create: unexpected response"));
        };
        Ok(Self { stream, id: c.session_id })
    }

    /// The session id.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// Resets (all copies, or those in `mask`).
    pub async fn reset(&mut self, seeds: &SeedSpec, mask: Option<&[bool]>) -> Result<ResetOutput, Status> {
        self.reset_with(seeds, mask, &[]).await
    }

    /// Resets with per-copy episode configs, as [`RemoteSession::reset_with`].
    pub async fn reset_with(
        &mut self,
        seeds: &SeedSpec,
        mask: Option<&[bool]>,
        configs: &[Overrides],
    ) -> Result<ResetOutput, Status> {
        use proto::{session_request::Request as Rq, session_response::Response as Rs};
        let req = reset_request(&self.id, seeds, mask, configs);
        let Rs::Reset(r) = self.stream.call(Rq::Reset(req)).await? else {
            return Err(Status::data_loss("reset: unexpected response"));
        };
        reset_output(r)
    }

    /// Steps with `[num_envs, action_dim]` actions.
    pub async fn step(&mut self, actions: &[f32]) -> Result<StepOutput, Status> {
        use proto::{session_request::Request as Rq, session_response::Response as Rs};
        let req = proto::StepRequest { session_id: self.id.clone(), actions: encode_f32(actions) };
        let Rs::Step(r) = self.stream.call(Rq::Step(req)).await? else {
            return Err(Status::data_loss("step: unexpected response"));
        };
        step_output(r)
    }

    /// Closes the session (the stream ends when this is dropped).
    pub async fn close(mut self) -> Result<(), Status> {
        use proto::session_request::Request as Rq;
        self.stream.call(Rq::Close(proto::CloseSessionRequest { session_id: self.id.clone() })).await?;
        Ok(())
    }
}

/// A remote session driven from a plain thread through a runtime handle, as
/// a [`BatchEnv`] for `pmtg_core::rollout::run_episodes`: the one rollout
/// loop runs on remote envs exactly as on in-process ones.
#[derive(Debug)]
pub struct Blocking<S> {
    /// The runtime the calls run on (not the calling thread's).
    pub handle: tokio::runtime::Handle,
    /// The session.
    pub session: S,
}

/// The same two calls for every session kind the client has.
macro_rules! blocking_batch_env {
    ($($session:ty),*) => {$(
        impl BatchEnv for Blocking<$session> {
            fn reset_each(&mut self, seeds: &[u64]) -> Result<ResetOutput, String> {
                self.handle
                    .block_on(self.session.reset(&SeedSpec::Each(seeds.to_vec()), None))
                    .map_err(|e| e.message().to_owned())
            }
            fn step_all(&mut self, actions: &[f32]) -> Result<StepOutput, String> {
                self.handle.block_on(self.session.step(actions)).map_err(|e| e.message().to_owned())
            }
        }
    )*};
}

blocking_batch_env!(RemoteSession, StreamedSession);
