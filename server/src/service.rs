//! The `pmtg.v1.EnvService` implementation: decode, call the domain, encode.

use std::sync::Arc;

use pmtg_core::env::describe;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status, Streaming};

use crate::PROTOCOL_VERSION;
use crate::error::ServerError;
use crate::registry::{CallKind, Registry};
use pmtg_core::EnvError;
use pmtg_proto::codec::{
    autoreset_to_proto, config_to_proto, decode_actions, decode_create, decode_reset, encode_f32, key_to_proto,
    overrides_from_proto, spec_to_proto,
};
use pmtg_proto::proto::{self, env_service_server::EnvService};

#[derive(Debug, Clone)]
pub(crate) struct EnvServiceImpl {
    registry: Arc<Registry>,
    /// The ListEnvs answer: the catalog and its default specs never change,
    /// so it is built once (`EnvKind::spec`: no physics world is built).
    envs: Result<proto::ListEnvsResponse, Status>,
    /// Whether the server was started with a bearer token.
    auth_required: bool,
}

fn major(v: &str) -> &str {
    v.split('.').next().unwrap_or(v)
}

impl EnvServiceImpl {
    pub(crate) fn new(registry: Arc<Registry>, auth_required: bool) -> Self {
        let envs = Self::describe_all(&registry).map_err(Status::from);
        Self { registry, envs, auth_required }
    }

    fn describe_all(registry: &Registry) -> Result<proto::ListEnvsResponse, ServerError> {
        let envs = registry
            .catalog()
            .kinds()
            .iter()
            .map(|kind| {
                let (_, spec) = describe(kind.as_ref(), &Default::default())?;
                Ok(proto::EnvDescription {
                    id: kind.id().to_owned(),
                    description: kind.description().to_owned(),
                    config_keys: kind.schema().keys.iter().map(key_to_proto).collect(),
                    default_spec: Some(spec_to_proto(&spec)),
                })
            })
            .collect::<Result<Vec<_>, EnvError>>()?;
        Ok(proto::ListEnvsResponse { envs })
    }

    async fn do_describe(&self, req: proto::DescribeEnvRequest) -> Result<proto::DescribeEnvResponse, ServerError> {
        let kind = self.registry.catalog().get(&req.env_id)?.clone();
        let overrides = overrides_from_proto(req.config)?;
        let (config, spec) = tokio::task::spawn_blocking(move || describe(kind.as_ref(), &overrides))
            .await
            .map_err(|e| EnvError::Internal { session: "-".into(), message: e.to_string() })??;
        Ok(proto::DescribeEnvResponse { spec: Some(spec_to_proto(&spec)), config: config_to_proto(config.values()) })
    }

    async fn do_create(
        &self,
        req: proto::CreateSessionRequest,
    ) -> Result<(String, proto::CreateSessionResponse), ServerError> {
        if !req.client_protocol_version.is_empty() && major(&req.client_protocol_version) != major(PROTOCOL_VERSION) {
            return Err(ServerError::ProtocolMismatch {
                client: req.client_protocol_version,
                server: PROTOCOL_VERSION.to_owned(),
            });
        }
        let (id, session) = self.registry.create(decode_create(req)?).await?;
        let s = session.lock().await;
        let resp = proto::CreateSessionResponse {
            session_id: id.clone(),
            protocol_version: PROTOCOL_VERSION.to_owned(),
            spec: Some(spec_to_proto(s.spec())),
            num_envs: s.num_envs() as u32,
            autoreset_mode: autoreset_to_proto(s.autoreset_mode()) as i32,
            config: config_to_proto(s.config().values()),
            seeds: s.initial_seeds().to_vec(),
        };
        Ok((id, resp))
    }

    async fn do_reset(&self, req: proto::ResetRequest) -> Result<proto::ResetResponse, ServerError> {
        let r = decode_reset(req)?;
        let kind = if r.mask.is_none() { CallKind::FullReset } else { CallKind::Other };
        let (seeds, mask) = (r.seeds, r.mask);
        let out = self.registry.with_session(&r.session_id, kind, move |s| s.reset(&seeds, mask.as_deref())).await?;
        Ok(proto::ResetResponse { observations: encode_f32(&out.observations), infos: encode_f32(&out.infos) })
    }

    async fn do_step(&self, req: proto::StepRequest) -> Result<proto::StepResponse, ServerError> {
        let bytes = req.actions;
        let out = self
            .registry
            .with_session(&req.session_id, CallKind::Other, move |s| {
                let actions = decode_actions(&bytes, s)?;
                s.step(&actions)
            })
            .await?;
        Ok(proto::StepResponse {
            observations: encode_f32(&out.observations),
            rewards: encode_f32(&out.rewards),
            terminated: out.terminated,
            truncated: out.truncated,
            infos: encode_f32(&out.infos),
            final_observations: out.final_observations.as_deref().map(encode_f32).unwrap_or_default(),
            final_infos: out.final_infos.as_deref().map(encode_f32).unwrap_or_default(),
        })
    }

    fn do_close(&self, req: proto::CloseSessionRequest) -> Result<proto::CloseSessionResponse, ServerError> {
        self.registry.close(&req.session_id)?;
        Ok(proto::CloseSessionResponse {})
    }

    /// One request of a Session stream; sessions it creates are recorded in `owned`.
    async fn stream_request(&self, req: proto::SessionRequest, owned: &mut Vec<String>) -> proto::SessionResponse {
        use proto::session_request::Request as Rq;
        use proto::session_response::Response as Rs;
        let result = match req.request {
            Some(Rq::Create(r)) => self.do_create(r).await.map(|(id, resp)| {
                owned.push(id);
                Rs::Create(resp)
            }),
            Some(Rq::Reset(r)) => self.do_reset(r).await.map(Rs::Reset),
            Some(Rq::Step(r)) => self.do_step(r).await.map(Rs::Step),
            Some(Rq::Close(r)) => {
                owned.retain(|id| *id != r.session_id);
                self.do_close(r).map(Rs::Close)
            }
            None => Err(ServerError::from(EnvError::InvalidArgument {
                field: "request".into(),
                reason: "no request set (create, reset, step or close)".into(),
            })),
        };
        let response = result.unwrap_or_else(|e| {
            let status = Status::from(e);
            Rs::Error(proto::Error { code: status.code() as i32, message: status.message().to_owned() })
        });
        proto::SessionResponse { response: Some(response) }
    }
}

#[tonic::async_trait]
impl EnvService for EnvServiceImpl {
    async fn get_server_info(
        &self,
        _: Request<proto::GetServerInfoRequest>,
    ) -> Result<Response<proto::GetServerInfoResponse>, Status> {
        let l = self.registry.limits();
        Ok(Response::new(proto::GetServerInfoResponse {
            protocol_version: PROTOCOL_VERSION.to_owned(),
            server_version: env!("CARGO_PKG_VERSION").to_owned(),
            max_sessions: l.max_sessions as u32,
            max_envs_per_session: l.max_envs_per_session as u32,
            idle_timeout_seconds: l.idle_timeout.as_secs_f64(),
            open_sessions: self.registry.len() as u32,
            max_message_bytes: l.max_message_bytes as u64,
            auth_required: self.auth_required,
        }))
    }

    async fn list_envs(&self, _: Request<proto::ListEnvsRequest>) -> Result<Response<proto::ListEnvsResponse>, Status> {
        Ok(Response::new(self.envs.clone()?))
    }

    async fn describe_env(
        &self,
        request: Request<proto::DescribeEnvRequest>,
    ) -> Result<Response<proto::DescribeEnvResponse>, Status> {
        Ok(Response::new(self.do_describe(request.into_inner()).await?))
    }

    async fn create_session(
        &self,
        request: Request<proto::CreateSessionRequest>,
    ) -> Result<Response<proto::CreateSessionResponse>, Status> {
        Ok(Response::new(self.do_create(request.into_inner()).await?.1))
    }

    async fn reset(&self, request: Request<proto::ResetRequest>) -> Result<Response<proto::ResetResponse>, Status> {
        Ok(Response::new(self.do_reset(request.into_inner()).await?))
    }

    async fn step(&self, request: Request<proto::StepRequest>) -> Result<Response<proto::StepResponse>, Status> {
        Ok(Response::new(self.do_step(request.into_inner()).await?))
    }

    async fn close_session(
        &self,
        request: Request<proto::CloseSessionRequest>,
    ) -> Result<Response<proto::CloseSessionResponse>, Status> {
        Ok(Response::new(self.do_close(request.into_inner())?))
    }

    type SessionStream = ReceiverStream<Result<proto::SessionResponse, Status>>;

    async fn session(
        &self,
        request: Request<Streaming<proto::SessionRequest>>,
    ) -> Result<Response<Self::SessionStream>, Status> {
        let mut inbound = request.into_inner();
        let (tx, rx) = mpsc::channel(32);
        let this = self.clone();
        tokio::spawn(async move {
            let mut owned = Vec::new();
            loop {
                // Between requests only: an in-flight request always completes.
                let next = tokio::select! {
                    m = inbound.message() => m,
                    _ = tx.closed() => break,
                    _ = this.registry.shutdown_begun() => {
                        let _ = tx.send(Err(Status::unavailable("server is shutting down"))).await;
                        break;
                    }
                };
                match next {
                    Ok(Some(req)) => {
                        let resp = this.stream_request(req, &mut owned).await;
                        if tx.send(Ok(resp)).await.is_err() {
                            break;
                        }
                    }
                    Ok(None) => break,
                    Err(status) => {
                        tracing::debug!(%status, "session stream ended by an error");
                        break;
                    }
                }
            }
            for id in owned {
                // Already closed (or reaped) sessions are fine here.
                let _ = this.registry.close(&id);
            }
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }
}
