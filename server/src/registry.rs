//! The open sessions of a server: limits, ids, idle reaping, and running
//! session calls off the async runtime.
//!
//! Each session sits behind its own FIFO async mutex, so the requests of one
//! session apply in arrival order while different sessions run in parallel.
//! The domain call itself runs on a stepper thread (moderate calls, when one
//! is idle: `steppers`) or on tokio's blocking pool, so a heavy step never
//! stalls the runtime's workers. A panic inside a call is caught, the
//! session is dropped (its state may be broken), and the caller gets INTERNAL.

use std::collections::HashMap;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pmtg_core::{Catalog, EnvError, Session};
use pmtg_proto::codec::CreateRequest;

use crate::error::ServerError;
use tokio::task::JoinHandle;

/// Sessions whose batched step is estimated below this run on the async
/// worker; heavier ones (physics) run off it: on a stepper thread up to
/// [`STEPPER_STEP_BUDGET`], on the blocking pool above it.
pub const INLINE_STEP_BUDGET: Duration = Duration::from_micros(20);

/// Session calls estimated at most this run on an idle stepper thread
/// (`steppers`), when one is idle: a one-copy Minitaur step, not a batch.
pub const STEPPER_STEP_BUDGET: Duration = Duration::from_millis(2);

/// Limits a server enforces.
#[derive(Debug, Clone)]
pub struct Limits {
    /// Most sessions open at once across all clients.
    pub max_sessions: usize,
    /// Most env copies in one session.
    pub max_envs_per_session: usize,
    /// A session with no calls for this long is closed.
    pub idle_timeout: Duration,
    /// Largest request or response message (bytes); larger requests get RESOURCE_EXHAUSTED.
    pub max_message_bytes: usize,
    /// Longest a session call (reset, step) may run on the blocking pool before
    /// DEADLINE_EXCEEDED; the session then needs a full reset (`None`: no limit).
    pub call_timeout: Option<Duration>,
    /// Most episodes (seeds) in one RunEpisodes call.
    pub max_rollouts_per_call: usize,
    /// After answering on a session stream, poll for that stream's next
    /// request this long before the worker may sleep (`pmtg_proto::spin`):
    /// a single-env client's next step usually comes within it, and the
    /// worker's wake-up is saved. Zero: never spin. The default, 50 us,
    /// doubles a single-env Python client's steps/s on an idle machine
    /// (`docs/benchmarks.md`) for at most 50 us of CPU per answer.
    pub stream_spin: Duration,
    /// Stepper threads (0: none): they run session calls estimated at most
    /// [`STEPPER_STEP_BUDGET`] when one of them is idle, instead of the
    /// blocking pool, whose threads sleep between calls.
    pub steppers: usize,
    /// How long a stepper thread spins for its next call before it sleeps
    /// (each spin costs at most this much CPU per call). Default 0: on this
    /// project's 2-core machine a spinning stepper takes a core from the
    /// async worker that must answer and from the client, and a one-env
    /// Minitaur client ran 3-6% faster without it (`docs/benchmarks.md`,
    /// session 13); machines with cores to spare may gain from a spin.
    pub stepper_spin: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_sessions: 256,
            max_envs_per_session: 4096,
            idle_timeout: Duration::from_secs(600),
            max_message_bytes: 16 * 1024 * 1024,
            call_timeout: Some(Duration::from_secs(60)),
            max_rollouts_per_call: 1024,
            stream_spin: Duration::from_micros(50),
            steppers: std::thread::available_parallelism().map_or(1, |n| n.get()).min(8),
            stepper_spin: Duration::ZERO,
        }
    }
}

/// A running RunEpisodes episode, counted in the registry while it lives.
pub(crate) struct EpisodeGuard<'a>(&'a std::sync::atomic::AtomicUsize);

impl Drop for EpisodeGuard<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// `N` bytes from the operating system's CSPRNG.
fn os_random<const N: usize>() -> [u8; N] {
    let mut b = [0u8; N];
    getrandom::fill(&mut b).expect("the OS random source is available");
    b
}

/// A session id: the env id and 128 bits from the OS CSPRNG (unguessable,
/// so one client cannot step another's session by guessing its id).
pub(crate) fn new_session_id(env_id: &str) -> String {
    format!("{env_id}-{:032x}", u128::from_le_bytes(os_random()))
}

#[derive(Debug)]
pub(crate) struct Entry {
    pub(crate) session: Arc<tokio::sync::Mutex<Session>>,
    last_used: Mutex<Instant>,
    /// An earlier call was cut off while running: a full reset is needed.
    state_unknown: AtomicBool,
}

/// What a session call is, for the state-unknown rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CallKind {
    /// A reset of every env: clears an unknown state.
    FullReset,
    /// Anything else: refused while the state is unknown.
    Other,
}

/// Marks the session's state unknown if the awaiting call is dropped
/// (client deadline, cancellation) while its work runs off the runtime.
struct CutOffGuard<'a> {
    entry: &'a Entry,
    armed: bool,
}

impl Drop for CutOffGuard<'_> {
    fn drop(&mut self) {
        if self.armed {
            self.entry.state_unknown.store(true, Ordering::SeqCst);
        }
    }
}

impl Entry {
    fn touch(&self) {
        *self.last_used.lock().unwrap_or_else(|p| p.into_inner()) = Instant::now();
    }
    fn idle_for(&self) -> Duration {
        self.last_used.lock().unwrap_or_else(|p| p.into_inner()).elapsed()
    }
}

/// The session table.
#[derive(Debug)]
pub struct Registry {
    catalog: Catalog,
    limits: Limits,
    sessions: Mutex<HashMap<String, Arc<Entry>>>,
    shutting_down: AtomicBool,
    /// RunEpisodes episodes running now.
    running_episodes: std::sync::atomic::AtomicUsize,
    shutdown: tokio::sync::watch::Sender<bool>,
    /// The evaluation suites and their running evaluations.
    evals: crate::evaluations::Evaluations,
    /// Threads for moderate session calls (one-copy physics steps).
    steppers: crate::steppers::Steppers,
}

impl Registry {
    /// An empty table.
    pub fn new(catalog: Catalog, limits: Limits) -> Self {
        let evals = crate::evaluations::Evaluations::new(
            pmtg_core::eval::Suites::default(),
            catalog.clone(),
            None,
            limits.idle_timeout,
        );
        Self {
            steppers: crate::steppers::Steppers::new(limits.steppers, limits.stepper_spin),
            catalog,
            limits,
            sessions: Mutex::new(HashMap::new()),
            shutting_down: AtomicBool::new(false),
            running_episodes: std::sync::atomic::AtomicUsize::new(0),
            shutdown: tokio::sync::watch::channel(false).0,
            evals,
        }
    }

    /// The same table running `suites`, whose reports are signed with `key`
    /// (HMAC-SHA-256; none: plain SHA-256 digests).
    pub fn with_suites(mut self, suites: pmtg_core::eval::Suites, key: Option<Vec<u8>>) -> Self {
        self.evals = crate::evaluations::Evaluations::new(suites, self.catalog.clone(), key, self.limits.idle_timeout);
        self
    }

    /// The evaluations.
    pub(crate) fn evaluations(&self) -> &crate::evaluations::Evaluations {
        &self.evals
    }

    fn table(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Entry>>> {
        self.sessions.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The hosted environments.
    pub fn catalog(&self) -> &Catalog {
        &self.catalog
    }
    /// The limits.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
    /// Number of open sessions.
    pub fn len(&self) -> usize {
        self.table().len()
    }
    /// Whether no session is open.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Refuse new sessions from now on.
    pub fn begin_shutdown(&self) {
        self.shutting_down.store(true, Ordering::SeqCst);
        self.shutdown.send_replace(true);
    }

    /// RunEpisodes episodes running now.
    pub fn running_episodes(&self) -> usize {
        self.running_episodes.load(Ordering::SeqCst)
    }

    /// Counts one running episode until the guard is dropped.
    pub(crate) fn episode_running(&self) -> EpisodeGuard<'_> {
        self.running_episodes.fetch_add(1, Ordering::SeqCst);
        EpisodeGuard(&self.running_episodes)
    }

    /// Whether shutdown has begun.
    pub(crate) fn is_shutting_down(&self) -> bool {
        self.shutting_down.load(Ordering::SeqCst)
    }

    /// Resolves once shutdown has begun (session streams end when idle).
    pub(crate) async fn shutdown_begun(&self) {
        let mut rx = self.shutdown.subscribe();
        // The sender lives as long as the registry, so this only ends on `true`.
        let _ = rx.wait_for(|&down| down).await;
    }

    /// Drops every session and evaluation.
    pub fn close_all(&self) {
        self.table().clear();
        self.evals.clear();
    }

    /// Builds and registers a session (the env construction runs on the blocking pool).
    pub(crate) async fn create(
        &self,
        args: CreateRequest,
    ) -> Result<(String, Arc<tokio::sync::Mutex<Session>>), ServerError> {
        if self.shutting_down.load(Ordering::SeqCst) {
            return Err(ServerError::ShuttingDown);
        }
        if args.num_envs == 0 {
            return Err(
                EnvError::InvalidArgument { field: "num_envs".into(), reason: "must be at least 1".into() }.into()
            );
        }
        if args.num_envs > self.limits.max_envs_per_session {
            return Err(ServerError::TooManyEnvs { requested: args.num_envs, limit: self.limits.max_envs_per_session });
        }
        self.check_capacity()?;
        let kind = self.catalog.get(&args.env_id)?.clone();
        let seeds = match args.seeds.per_env("seeds", args.num_envs)? {
            Some(s) => s,
            None => {
                let base = u64::from_le_bytes(os_random());
                (0..args.num_envs as u64).map(|i| base.wrapping_add(i)).collect()
            }
        };
        let id = new_session_id(&args.env_id);
        let sid = id.clone();
        let session =
            tokio::task::spawn_blocking(move || Session::new(sid, kind.as_ref(), &args.overrides, seeds, args.mode))
                .await
                .map_err(|e| EnvError::Internal {
                    session: id.clone(),
                    message: format!("session construction failed: {e}"),
                })??;
        self.register(id, session)
    }

    /// Builds a one-copy session from a snapshot (on the blocking pool) and
    /// registers it; returns its id, the state hash and the session.
    pub(crate) async fn restore(
        &self,
        bytes: Vec<u8>,
    ) -> Result<(String, String, Arc<tokio::sync::Mutex<Session>>), ServerError> {
        if self.shutting_down.load(Ordering::SeqCst) {
            return Err(ServerError::ShuttingDown);
        }
        self.check_capacity()?;
        let catalog = self.catalog.clone();
        let (session, hash) = tokio::task::spawn_blocking(move || Session::restore(new_session_id, &catalog, &bytes))
            .await
            .map_err(|e| EnvError::Internal { session: "restore".into(), message: format!("restore failed: {e}") })??;
        let id = session.id().to_owned();
        let (id, session) = self.register(id, session)?;
        Ok((id, hash, session))
    }

    fn register(
        &self,
        id: String,
        session: Session,
    ) -> Result<(String, Arc<tokio::sync::Mutex<Session>>), ServerError> {
        let session = Arc::new(tokio::sync::Mutex::new(session));
        let mut table = self.table();
        // Re-check under the lock: other creates may have raced us.
        if table.len() >= self.limits.max_sessions {
            return Err(ServerError::TooManySessions { open: table.len(), limit: self.limits.max_sessions });
        }
        table.insert(
            id.clone(),
            Arc::new(Entry {
                session: session.clone(),
                last_used: Mutex::new(Instant::now()),
                state_unknown: AtomicBool::new(false),
            }),
        );
        tracing::info!(session = %id, open = table.len(), "session created");
        Ok((id, session))
    }

    /// Refuses a new session or evaluation at the session limit (running
    /// evaluations count as sessions).
    pub(crate) fn check_capacity(&self) -> Result<(), ServerError> {
        let open = self.len() + self.evals.running();
        if open >= self.limits.max_sessions {
            return Err(ServerError::TooManySessions { open, limit: self.limits.max_sessions });
        }
        Ok(())
    }

    fn entry(&self, id: &str) -> Result<Arc<Entry>, ServerError> {
        let e = self.table().get(id).cloned().ok_or_else(|| ServerError::SessionNotFound { id: id.to_owned() })?;
        e.touch();
        Ok(e)
    }

    /// Closes a session.
    pub(crate) fn close(&self, id: &str) -> Result<(), ServerError> {
        let removed = self.table().remove(id);
        match removed {
            Some(_) => {
                tracing::info!(session = %id, "session closed");
                Ok(())
            }
            None => Err(ServerError::SessionNotFound { id: id.to_owned() }),
        }
    }

    /// Runs `f` on session `id`: in order with the session's other calls, on a
    /// stepper thread or the blocking pool, with panics turned into INTERNAL
    /// (and the session dropped).
    ///
    /// Heavy calls get at most `call_timeout`: past it the caller gets
    /// DEADLINE_EXCEEDED, and since the work still finishes in the
    /// background, the session is marked state-unknown (so is it when the
    /// caller goes away mid-call); then only a full reset is accepted.
    pub(crate) async fn with_session<T, F>(&self, id: &str, kind: CallKind, f: F) -> Result<T, ServerError>
    where
        T: Send + 'static,
        F: FnOnce(&mut Session) -> Result<T, EnvError> + Send + 'static,
    {
        let entry = self.entry(id)?;
        let mut guard = entry.session.clone().lock_owned().await;
        if kind != CallKind::FullReset && entry.state_unknown.load(Ordering::SeqCst) {
            return Err(ServerError::StateUnknown { session: id.to_owned() });
        }
        let result = if guard.step_cost_hint() <= INLINE_STEP_BUDGET {
            // Cheaper than the hand-off to the blocking pool (~50 us of thread
            // wake-ups here): run on this worker, well inside tokio's budget.
            Ok(std::panic::catch_unwind(AssertUnwindSafe(|| f(&mut guard))))
        } else {
            let mut cut_off = CutOffGuard { entry: &entry, armed: true };
            let cost = guard.step_cost_hint();
            let (tx, rx) = tokio::sync::oneshot::channel();
            let job: crate::steppers::Job = Box::new(move || {
                let mut guard = guard;
                // The receiver may be gone (the caller's deadline): the result
                // is dropped, and the cut-off guard marked the state unknown.
                let _ = tx.send(std::panic::catch_unwind(AssertUnwindSafe(|| f(&mut guard))));
            });
            // A stepper if the call is moderate and one is idle, else the
            // blocking pool; either way off the async workers.
            let job = if cost <= STEPPER_STEP_BUDGET { self.steppers.try_run(job).err() } else { Some(job) };
            if let Some(job) = job {
                drop(tokio::task::spawn_blocking(job));
            }
            let work = async move { rx.await.map_err(|_| "the call's thread ended without an answer") };
            let joined = match self.limits.call_timeout {
                Some(limit) => match tokio::time::timeout(limit, work).await {
                    Ok(j) => j,
                    Err(_) => {
                        entry.touch();
                        tracing::warn!(session = %id, ?limit, "session call timed out; its state is now unknown");
                        // The guard stays armed: the state is unknown.
                        return Err(ServerError::CallTimeout {
                            session: id.to_owned(),
                            limit_seconds: limit.as_secs_f64(),
                        });
                    }
                },
                None => work.await,
            };
            cut_off.armed = false;
            joined
        };
        entry.touch();
        if kind == CallKind::FullReset && matches!(result, Ok(Ok(Ok(_)))) {
            entry.state_unknown.store(false, Ordering::SeqCst);
        }
        let internal = |message: String| {
            tracing::error!(session = %id, %message, "session call failed; session dropped");
            self.table().remove(id);
            EnvError::Internal { session: id.to_owned(), message }
        };
        match result {
            Ok(Ok(r)) => r.map_err(ServerError::from),
            Ok(Err(panic)) => {
                let msg = panic
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                Err(internal(format!("env step panicked: {msg}")).into())
            }
            Err(join) => Err(internal(format!("blocking task failed: {join}")).into()),
        }
    }

    /// Closes sessions idle for longer than the timeout; returns how many.
    pub fn reap_idle(&self) -> usize {
        self.evals.reap_idle() + self.reap_idle_sessions()
    }

    fn reap_idle_sessions(&self) -> usize {
        let timeout = self.limits.idle_timeout;
        let mut table = self.table();
        let before = table.len();
        table.retain(|id, e| {
            // A session busy in a call holds its lock: it is not idle.
            let idle = e.idle_for() > timeout && e.session.try_lock().is_ok();
            if idle {
                tracing::info!(session = %id, "session reaped after idling");
            }
            !idle
        });
        before - table.len()
    }

    /// Starts the background reaper.
    pub fn spawn_reaper(self: Arc<Self>) -> JoinHandle<()> {
        let period = (self.limits.idle_timeout / 4).clamp(Duration::from_millis(50), Duration::from_secs(5));
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(period);
            loop {
                tick.tick().await;
                self.reap_idle();
            }
        })
    }
}
