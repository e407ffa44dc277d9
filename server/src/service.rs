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
use pmtg_core::policy::Policy;
use pmtg_core::rollout::{RolloutStop, run_policy_episode};
use pmtg_proto::codec::{
    autoreset_to_proto, config_to_proto, decode_actions, decode_create, decode_reset, encode_f32,
    episode_metrics_to_proto, episode_to_proto, key_to_proto, overrides_from_proto, policy_from_proto, spec_to_proto,
    suite_to_proto,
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

/// `describe` (resolve the config, build the spec) on the blocking pool.
async fn describe_off_runtime(
    kind: Arc<dyn pmtg_core::EnvKind>,
    overrides: pmtg_core::Overrides,
) -> Result<(pmtg_core::Config, pmtg_core::EnvSpec), EnvError> {
    tokio::task::spawn_blocking(move || describe(kind.as_ref(), &overrides))
        .await
        .map_err(|e| EnvError::Internal { session: "-".into(), message: e.to_string() })?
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
        let (config, spec) = describe_off_runtime(kind, overrides).await?;
        Ok(proto::DescribeEnvResponse { spec: Some(spec_to_proto(&spec)), config: config_to_proto(config.values()) })
    }

    async fn do_create(
        &self,
        req: proto::CreateSessionRequest,
    ) -> Result<(String, proto::CreateSessionResponse), ServerError> {
        check_protocol(&req.client_protocol_version)?;
        let (id, session) = self.registry.create(decode_create(req)?).await?;
        let resp = session_response(&id, &*session.lock().await);
        Ok((id, resp))
    }

    async fn do_save_snapshot(
        &self,
        req: proto::SaveSnapshotRequest,
    ) -> Result<proto::SaveSnapshotResponse, ServerError> {
        let index = req.env_index as usize;
        let (snap, env_id) = self
            .registry
            .with_session(&req.session_id, CallKind::Other, move |s| Ok((s.snapshot(index)?, s.env_id().to_owned())))
            .await?;
        Ok(proto::SaveSnapshotResponse { snapshot: snap.bytes, state_hash: snap.hash, env_id })
    }

    async fn do_render(&self, req: proto::RenderRequest) -> Result<proto::RenderResponse, ServerError> {
        let indices: Vec<usize> = req.env_indices.iter().map(|&i| i as usize).collect();
        let (w, h) = (req.width, req.height);
        // The scenes under the session's lock (cheap), the pixels off the
        // async runtime and off the lock.
        let scenes =
            self.registry.with_session(&req.session_id, CallKind::Other, move |s| s.scenes(&indices, w, h)).await?;
        let frames = tokio::task::spawn_blocking(move || {
            scenes.iter().map(|s| pmtg_core::render::rasterize(s, w, h)).collect::<Vec<_>>()
        })
        .await
        .map_err(|e| ServerError::Internal { what: format!("render: {e}") })?;
        Ok(proto::RenderResponse {
            frames: frames
                .into_iter()
                .map(|f| proto::RenderedFrame { width: f.width, height: f.height, rgb: f.rgb })
                .collect(),
        })
    }

    async fn do_restore_snapshot(
        &self,
        req: proto::RestoreSnapshotRequest,
    ) -> Result<proto::RestoreSnapshotResponse, ServerError> {
        check_protocol(&req.client_protocol_version)?;
        let (id, state_hash, session) = self.registry.restore(req.snapshot).await?;
        let s = session.lock().await;
        let current = s.current();
        Ok(proto::RestoreSnapshotResponse {
            session: Some(session_response(&id, &s)),
            observations: encode_f32(&current.observations),
            infos: encode_f32(&current.infos),
            state_hash,
        })
    }

    async fn do_reset(&self, req: proto::ResetRequest) -> Result<proto::ResetResponse, ServerError> {
        let r = decode_reset(req)?;
        let kind = if r.mask.is_none() { CallKind::FullReset } else { CallKind::Other };
        let (seeds, mask, configs) = (r.seeds, r.mask, r.episode_configs);
        let out = self
            .registry
            .with_session(&r.session_id, kind, move |s| s.reset_with_configs(&seeds, mask.as_deref(), &configs))
            .await?;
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

    /// Checks a RunEpisodes request and starts its episodes on the blocking
    /// pool (spread over rayon's threads); results arrive on the returned
    /// stream as episodes finish. Once the stream is dropped (the client
    /// cancelled or went away) the running episodes stop at their next step
    /// and the others never start.
    async fn do_run_episodes(
        &self,
        req: proto::RunEpisodesRequest,
    ) -> Result<ReceiverStream<Result<proto::EpisodeResult, Status>>, ServerError> {
        if self.registry.is_shutting_down() {
            return Err(ServerError::ShuttingDown);
        }
        let kind = self.registry.catalog().get(&req.env_id)?.clone();
        let overrides = overrides_from_proto(req.config)?;
        let limit = self.registry.limits().max_rollouts_per_call;
        if req.seeds.is_empty() {
            return Err(EnvError::InvalidArgument {
                field: "seeds".into(),
                reason: "no episode seeds; give at least 1".into(),
            }
            .into());
        }
        if req.seeds.len() > limit {
            return Err(ServerError::TooManyRollouts { requested: req.seeds.len(), limit });
        }
        let Some(policy) = req.policy else {
            return Err(EnvError::InvalidArgument { field: "policy".into(), reason: "missing".into() }.into());
        };
        let (config, spec) = describe_off_runtime(kind.clone(), overrides).await?;
        let (inputs, outputs) = (spec.observation.dim(), spec.action.dim());
        let (frozen, params) = policy_from_proto(policy, inputs, outputs)?;
        let policy = Policy::new("policy", frozen, params, inputs, &spec.action)?;
        let (seeds, send_infos) = (req.seeds, req.record_infos);
        let (tx, rx) = mpsc::channel(seeds.len().min(64));
        let env_id = req.env_id;
        let registry = self.registry.clone();
        tokio::task::spawn_blocking(move || {
            let started = std::time::Instant::now();
            // On rayon's pool (one thread per core, shared by every call), not
            // on this blocking thread: many calls at once queue for the cores
            // instead of each taking a thread of its own.
            rayon::scope(|scope| {
                for (i, &seed) in seeds.iter().enumerate() {
                    let (tx, policy, kind, config, spec, registry) = (&tx, &policy, &kind, &config, &spec, &registry);
                    scope.spawn(move |_| {
                        if tx.is_closed() {
                            return;
                        }
                        let _running = registry.episode_running();
                        let mut p = policy.clone();
                        let stop = || tx.is_closed();
                        // Speed errors need the info rows; they are sent only when asked for.
                        let msg = match run_policy_episode(kind.as_ref(), config, spec, seed, &mut p, true, &stop) {
                            Ok(r) => Ok(episode_to_proto(i, seed, &r, spec, send_infos)),
                            Err(RolloutStop::Cancelled) => return,
                            Err(RolloutStop::Failed(message)) => {
                                Err(Status::from(ServerError::from(EnvError::Internal {
                                    session: "RunEpisodes".into(),
                                    message,
                                })))
                            }
                        };
                        let _ = tx.blocking_send(msg);
                    });
                }
            });
            let cancelled = tx.is_closed();
            tracing::debug!(env = %env_id, episodes = seeds.len(), cancelled, seconds = started.elapsed().as_secs_f64(), "RunEpisodes");
        });
        Ok(ReceiverStream::new(rx))
    }

    fn do_list_suites(&self) -> proto::ListSuitesResponse {
        let suites = self.registry.evaluations().suites().all().iter().map(|s| suite_to_proto(s)).collect();
        proto::ListSuitesResponse { suites }
    }

    async fn do_start_evaluation(
        &self,
        req: proto::StartEvaluationRequest,
    ) -> Result<proto::StartEvaluationResponse, ServerError> {
        check_protocol(&req.client_protocol_version)?;
        if self.registry.is_shutting_down() {
            return Err(ServerError::ShuttingDown);
        }
        let registry = &self.registry;
        let started = registry.evaluations().start(&req.suite, &req.client, |_| registry.check_capacity()).await?;
        Ok(proto::StartEvaluationResponse {
            evaluation_id: started.id,
            suite: Some(suite_to_proto(&started.suite)),
            spec: Some(spec_to_proto(&started.spec)),
            observation: encode_f32(&started.observation),
            protocol_version: PROTOCOL_VERSION.to_owned(),
        })
    }

    async fn do_evaluation_step(
        &self,
        req: proto::EvaluationStepRequest,
    ) -> Result<proto::EvaluationStepResponse, ServerError> {
        let server = concat!("pmtg-server ", env!("CARGO_PKG_VERSION"));
        let (step, report) =
            self.registry.evaluations().step(&req.evaluation_id, req.action, server, PROTOCOL_VERSION).await?;
        Ok(proto::EvaluationStepResponse {
            observation: encode_f32(&step.observation),
            reward: step.reward,
            episode_index: step.episode_index as u32,
            ended: step.ended.as_ref().map(episode_metrics_to_proto),
            finished: step.finished,
            report_json: report.unwrap_or_default(),
        })
    }

    fn do_close(&self, req: proto::CloseSessionRequest) -> Result<proto::CloseSessionResponse, ServerError> {
        self.registry.close(&req.session_id)?;
        Ok(proto::CloseSessionResponse {})
    }

    /// One request of a Session stream; sessions it creates are recorded in `owned`.
    async fn stream_request(
        &self,
        req: proto::SessionRequest,
        owned: &mut Vec<String>,
        evaluation: &mut Option<String>,
    ) -> proto::SessionResponse {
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
            Some(Rq::StartEvaluation(r)) => {
                let running = evaluation
                    .as_deref()
                    .and_then(|id| self.registry.evaluations().describe_running(id).map(|d| (id.to_owned(), d)));
                match running {
                    Some((id, (suite, episode, episodes))) => Err(ServerError::from(EnvError::EvaluationRunning {
                        evaluation: format!(
                            "{id} (this Session stream runs one evaluation at a time; open another stream for a second)"
                        ),
                        suite,
                        episode,
                        episodes,
                    })),
                    None => self.do_start_evaluation(r).await.map(|resp| {
                        if let Some(old) = evaluation.replace(resp.evaluation_id.clone()) {
                            self.registry.evaluations().drop_evaluation(&old);
                        }
                        Rs::StartEvaluation(resp)
                    }),
                }
            }
            Some(Rq::EvaluationStep(r)) => self.do_evaluation_step(r).await.map(Rs::EvaluationStep),
            None => Err(ServerError::from(EnvError::InvalidArgument {
                field: "request".into(),
                reason: "no request set (create, reset, step, close, start_evaluation or evaluation_step)".into(),
            })),
        };
        let response = result.unwrap_or_else(|e| {
            let status = Status::from(e);
            Rs::Error(proto::Error { code: status.code() as i32, message: status.message().to_owned() })
        });
        proto::SessionResponse { response: Some(response) }
    }
}

/// Refuses a client whose protocol major version differs (empty: no check).
fn check_protocol(client: &str) -> Result<(), ServerError> {
    if !client.is_empty() && major(client) != major(PROTOCOL_VERSION) {
        return Err(ServerError::ProtocolMismatch { client: client.to_owned(), server: PROTOCOL_VERSION.to_owned() });
    }
    Ok(())
}

/// How CreateSession (and RestoreSnapshot) describe a session.
fn session_response(id: &str, s: &pmtg_core::Session) -> proto::CreateSessionResponse {
    proto::CreateSessionResponse {
        session_id: id.to_owned(),
        protocol_version: PROTOCOL_VERSION.to_owned(),
        spec: Some(spec_to_proto(s.spec())),
        num_envs: s.num_envs() as u32,
        autoreset_mode: autoreset_to_proto(s.autoreset_mode()) as i32,
        config: config_to_proto(s.config().values()),
        seeds: s.initial_seeds().to_vec(),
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
            max_rollouts_per_call: l.max_rollouts_per_call as u32,
            running_episodes: self.registry.running_episodes() as u32,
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

    async fn save_snapshot(
        &self,
        request: Request<proto::SaveSnapshotRequest>,
    ) -> Result<Response<proto::SaveSnapshotResponse>, Status> {
        Ok(Response::new(self.do_save_snapshot(request.into_inner()).await?))
    }

    async fn restore_snapshot(
        &self,
        request: Request<proto::RestoreSnapshotRequest>,
    ) -> Result<Response<proto::RestoreSnapshotResponse>, Status> {
        Ok(Response::new(self.do_restore_snapshot(request.into_inner()).await?))
    }

    async fn render(&self, request: Request<proto::RenderRequest>) -> Result<Response<proto::RenderResponse>, Status> {
        Ok(Response::new(self.do_render(request.into_inner()).await?))
    }

    async fn list_suites(
        &self,
        _: Request<proto::ListSuitesRequest>,
    ) -> Result<Response<proto::ListSuitesResponse>, Status> {
        Ok(Response::new(self.do_list_suites()))
    }

    async fn start_evaluation(
        &self,
        request: Request<proto::StartEvaluationRequest>,
    ) -> Result<Response<proto::StartEvaluationResponse>, Status> {
        Ok(Response::new(self.do_start_evaluation(request.into_inner()).await?))
    }

    async fn evaluation_step(
        &self,
        request: Request<proto::EvaluationStepRequest>,
    ) -> Result<Response<proto::EvaluationStepResponse>, Status> {
        Ok(Response::new(self.do_evaluation_step(request.into_inner()).await?))
    }

    type RunEpisodesStream = ReceiverStream<Result<proto::EpisodeResult, Status>>;

    async fn run_episodes(
        &self,
        request: Request<proto::RunEpisodesRequest>,
    ) -> Result<Response<Self::RunEpisodesStream>, Status> {
        Ok(Response::new(self.do_run_episodes(request.into_inner()).await?))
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
            let mut evaluation = None;
            let spin = this.registry.limits().stream_spin;
            // Spin for the next request only after a request that took less
            // than the spin itself (a cheap env's step: the client's next one
            // comes within microseconds). After a physics step it would only
            // compete with the client's and the next step's threads.
            let mut spin_next = std::time::Duration::ZERO;
            loop {
                // Between requests only: an in-flight request always completes.
                let next = tokio::select! {
                    m = pmtg_proto::spin::spin_then_park(inbound.message(), spin_next) => m,
                    _ = tx.closed() => break,
                    _ = this.registry.shutdown_begun() => {
                        let _ = tx.send(Err(Status::unavailable("server is shutting down"))).await;
                        break;
                    }
                };
                match next {
                    Ok(Some(req)) => {
                        let began = std::time::Instant::now();
                        let resp = this.stream_request(req, &mut owned, &mut evaluation).await;
                        spin_next = if began.elapsed() < spin { spin } else { std::time::Duration::ZERO };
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
            if let Some(id) = evaluation {
                this.registry.evaluations().drop_evaluation(&id);
            }
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }
}
