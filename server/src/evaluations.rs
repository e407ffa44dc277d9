//! The running evaluations of a server (issue 16): suite runs that clients
//! step with actions only. Like sessions, each sits behind its own FIFO
//! async mutex, runs heavy steps on the blocking pool, counts against
//! `max_sessions`, and is dropped after `idle_timeout` without calls. An
//! evaluation started on a Session stream is dropped when the stream ends.
//!
//! A finished evaluation frees its env at once and leaves a marker, so that
//! a late action gets a precise FAILED_PRECONDITION rather than NOT_FOUND.

use std::collections::HashMap;
use std::panic::AssertUnwindSafe;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pmtg_core::eval::{EvalStep, Evaluation, ReportContext, SuiteDef, Suites};
use pmtg_core::{Catalog, EnvError, EnvSpec};

use crate::error::ServerError;
use crate::registry::INLINE_STEP_BUDGET;

/// Longest `client` text recorded in a report.
pub(crate) const MAX_CLIENT_BYTES: usize = 200;

enum Slot {
    Running(Box<Evaluation>),
    Finished { suite: String, episodes: usize },
}

struct Entry {
    slot: Arc<tokio::sync::Mutex<Slot>>,
    last_used: Mutex<Instant>,
    client: String,
    heavy: bool,
}

/// What a started evaluation gives the client.
pub(crate) struct Started {
    pub id: String,
    pub suite: Arc<SuiteDef>,
    pub spec: EnvSpec,
    pub observation: Vec<f32>,
}

/// The evaluations table.
pub(crate) struct Evaluations {
    table: Mutex<HashMap<String, Arc<Entry>>>,
    suites: Suites,
    catalog: Catalog,
    key: Option<Arc<[u8]>>,
    idle_timeout: Duration,
}

impl std::fmt::Debug for Evaluations {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluations").field("running", &self.running()).field("keyed", &self.key.is_some()).finish()
    }
}

impl Evaluations {
    pub(crate) fn new(suites: Suites, catalog: Catalog, key: Option<Vec<u8>>, idle_timeout: Duration) -> Self {
        Self { table: Mutex::new(HashMap::new()), suites, catalog, key: key.map(Arc::from), idle_timeout }
    }

    fn table(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Entry>>> {
        self.table.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub(crate) fn suites(&self) -> &Suites {
        &self.suites
    }

    /// Evaluations still running (finished markers are not counted).
    pub(crate) fn running(&self) -> usize {
        self.table().values().filter(|e| e.slot.try_lock().map_or(true, |s| matches!(*s, Slot::Running(_)))).count()
    }

    /// Starts suite `suite_id` as a new evaluation (its env is built on the
    /// blocking pool). `capacity` checks the server's session limit.
    pub(crate) async fn start(
        &self,
        suite_id: &str,
        client: &str,
        capacity: impl FnOnce(usize) -> Result<(), ServerError>,
    ) -> Result<Started, ServerError> {
        if client.len() > MAX_CLIENT_BYTES {
            return Err(EnvError::InvalidArgument {
                field: "client".into(),
                reason: format!("{} bytes exceed the limit of {MAX_CLIENT_BYTES}", client.len()),
            }
            .into());
        }
        let suite = self.suites.get(suite_id)?;
        capacity(self.running())?;
        let kind = self.catalog.get(&suite.env_id)?.clone();
        let id = crate::registry::new_session_id(&format!("eval-{}", suite.id()));
        let (sid, s) = (id.clone(), suite.clone());
        let (eval, observation) =
            tokio::task::spawn_blocking(move || Evaluation::start(sid, s, kind.as_ref())).await.map_err(|e| {
                EnvError::Internal { session: id.clone(), message: format!("evaluation start failed: {e}") }
            })??;
        let spec = eval.spec().clone();
        // Physics steps (the Minitaur's) go to the blocking pool; cheap ones run inline.
        let heavy = eval.step_cost_hint() > INLINE_STEP_BUDGET;
        let entry = Arc::new(Entry {
            slot: Arc::new(tokio::sync::Mutex::new(Slot::Running(Box::new(eval)))),
            last_used: Mutex::new(Instant::now()),
            client: client.to_owned(),
            heavy,
        });
        self.table().insert(id.clone(), entry);
        tracing::info!(evaluation = %id, suite = %suite.id(), client, "evaluation started");
        Ok(Started { id, suite, spec, observation })
    }

    /// One step of evaluation `id`; with the suite's last step, the report.
    pub(crate) async fn step(
        &self,
        id: &str,
        action: Vec<u8>,
        server: &str,
        protocol: &str,
    ) -> Result<(EvalStep, Option<String>), ServerError> {
        let entry =
            self.table().get(id).cloned().ok_or_else(|| ServerError::EvaluationNotFound { id: id.to_owned() })?;
        *entry.last_used.lock().unwrap_or_else(|p| p.into_inner()) = Instant::now();
        let mut guard = entry.slot.clone().lock_owned().await;
        let (key, client) = (self.key.clone(), entry.client.clone());
        let (server, protocol) = (server.to_owned(), protocol.to_owned());
        let work = move |slot: &mut Slot| -> Result<(EvalStep, Option<String>), EnvError> {
            let eval = match slot {
                Slot::Running(e) => e,
                Slot::Finished { suite, episodes } => {
                    return Err(EnvError::EvaluationFinished {
                        evaluation: String::new(),
                        suite: suite.clone(),
                        episodes: *episodes,
                    });
                }
            };
            let action = pmtg_proto::codec::decode_action(&action, eval.spec().action.dim())?;
            let step = eval.step(&action)?;
            if !step.finished {
                return Ok((step, None));
            }
            let ctx = ReportContext { server: &server, protocol: &protocol, client: &client, key: key.as_deref() };
            let report = eval.report(&ctx)?;
            *slot = Slot::Finished { suite: eval.suite().id(), episodes: eval.suite().seeds.len() };
            Ok((step, Some(report)))
        };
        let result = if !entry.heavy {
            std::panic::catch_unwind(AssertUnwindSafe(|| work(&mut guard)))
        } else {
            tokio::task::spawn_blocking(move || {
                let mut guard = guard;
                std::panic::catch_unwind(AssertUnwindSafe(|| work(&mut guard)))
            })
            .await
            .unwrap_or_else(|join| Err(Box::new(join.to_string())))
        };
        *entry.last_used.lock().unwrap_or_else(|p| p.into_inner()) = Instant::now();
        match result {
            Ok(Ok((step, report))) => {
                if let Some(r) = &report {
                    tracing::info!(evaluation = %id, bytes = r.len(), "evaluation finished");
                }
                Ok((step, report))
            }
            Ok(Err(EnvError::EvaluationFinished { suite, episodes, .. })) => {
                Err(EnvError::EvaluationFinished { evaluation: id.to_owned(), suite, episodes }.into())
            }
            Ok(Err(e)) => Err(e.into()),
            Err(panic) => {
                let msg = panic
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                tracing::error!(evaluation = %id, %msg, "evaluation step failed; evaluation dropped");
                self.table().remove(id);
                Err(EnvError::Internal { session: id.to_owned(), message: format!("env step panicked: {msg}") }.into())
            }
        }
    }

    /// The running episode of `id` and the suite, if it is running.
    pub(crate) fn describe_running(&self, id: &str) -> Option<(String, usize, usize)> {
        let entry = self.table().get(id).cloned()?;
        let slot = entry.slot.try_lock().ok()?;
        match &*slot {
            Slot::Running(e) => Some((e.suite().id(), e.episode(), e.suite().seeds.len())),
            Slot::Finished { .. } => None,
        }
    }

    /// Drops evaluation `id` (its stream ended); logs one that had not finished.
    pub(crate) fn drop_evaluation(&self, id: &str) {
        if let Some(e) = self.table().remove(id) {
            let unfinished = e.slot.try_lock().map_or(true, |s| matches!(*s, Slot::Running(_)));
            if unfinished {
                tracing::info!(evaluation = %id, "evaluation abandoned: its stream ended before the last episode");
            }
        }
    }

    /// Drops every evaluation.
    pub(crate) fn clear(&self) {
        self.table().clear();
    }

    /// Drops evaluations idle for longer than the timeout; returns how many.
    pub(crate) fn reap_idle(&self) -> usize {
        let timeout = self.idle_timeout;
        let mut table = self.table();
        let before = table.len();
        table.retain(|id, e| {
            let idle_for = e.last_used.lock().unwrap_or_else(|p| p.into_inner()).elapsed();
            let idle = idle_for > timeout && e.slot.try_lock().is_ok();
            if idle {
                tracing::info!(evaluation = %id, "evaluation reaped after idling");
            }
            !idle
        });
        before - table.len()
    }
}
