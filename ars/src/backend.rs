//! Where rollouts run: in this process (rayon over all cores) or on one or
//! more pmtg-servers (one batched session per server, stepped in lockstep).
//! Both give bit-identical returns for the same jobs.

use std::sync::Arc;

use pmtg_core::rollout::{Episode, run_episodes};
use pmtg_core::{AutoresetMode, Config, EnvKind, EnvSpec, Overrides, SeedSpec, Session};
use pmtg_proto::client::{Blocking, Client, RemoteSession};
use rayon::prelude::*;

pub use pmtg_core::policy::Frozen;
use pmtg_core::policy::Policy;
use pmtg_core::stats::RunningStats;

/// One rollout to run: a policy's parameters and the episode seed.
#[derive(Debug, Clone)]
pub struct Job {
    /// The flat parameters (`pmtg_core::policy`'s layout for the architecture).
    pub params: Vec<f64>,
    /// Episode seed.
    pub seed: u64,
    /// Keep the per-step info rows.
    pub record: bool,
}

/// What a rollout gave.
#[derive(Debug, Clone)]
pub struct RolloutResult {
    /// Undiscounted return.
    pub ret: f64,
    /// Control steps.
    pub steps: usize,
    /// Ended by termination (a fall) rather than the time limit.
    pub terminated: bool,
    /// Statistics of the observations the policy acted on.
    pub stats: RunningStats,
    /// With `record`: the info row of every step.
    pub infos: Option<Vec<Vec<f32>>>,
}

/// The policy of `params` for `spec`.
fn policy(frozen: &Frozen, params: &[f64], spec: &EnvSpec) -> Result<Policy, String> {
    Policy::new("policy", frozen.clone(), params.to_vec(), spec.observation.dim(), &spec.action)
        .map_err(|e| e.to_string())
}

/// Runs rollouts.
pub trait Backend {
    /// Specs of the env.
    fn spec(&self) -> &EnvSpec;
    /// The resolved env config.
    fn config(&self) -> &Config;
    /// Runs every job (results in job order) with the frozen normaliser.
    fn run(&mut self, jobs: &[Job], frozen: &Frozen) -> Result<Vec<RolloutResult>, String>;
}

/// Rollouts in this process, in parallel over rayon's pool: each job a
/// one-env session through [`run_episodes`], the loop the remote backend runs.
#[derive(Debug)]
pub struct InProcess {
    kind: Arc<dyn EnvKind>,
    config: Config,
    spec: EnvSpec,
}

impl InProcess {
    /// For `env_id` under `overrides` from the standard catalog.
    pub fn new(env_id: &str, overrides: &Overrides) -> Result<Self, String> {
        let catalog = pmtg_envs::catalog();
        let kind = catalog.get(env_id).map_err(|e| e.to_string())?.clone();
        let (config, spec) = pmtg_core::env::describe(kind.as_ref(), overrides).map_err(|e| e.to_string())?;
        Ok(Self { kind, config, spec })
    }

    fn rollout(&self, job: &Job, mut policy: Policy) -> Result<RolloutResult, String> {
        let mut session =
            Session::new("ars", self.kind.as_ref(), self.config.values(), vec![job.seed], AutoresetMode::NextStep)
                .map_err(|e| e.to_string())?;
        let mut stats = RunningStats::new(self.spec.observation.dim());
        let mut episodes = run_episodes(&mut session, &self.spec, &[job.seed], &[job.record], |_, obs, action| {
            stats.push(obs);
            policy.act(obs, action);
        })?;
        Ok(RolloutResult::of(episodes.remove(0), stats))
    }
}

impl RolloutResult {
    fn of(e: Episode, stats: RunningStats) -> Self {
        Self { ret: e.ret, steps: e.steps, terminated: e.terminated, stats, infos: e.infos }
    }
}

impl Backend for InProcess {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn config(&self) -> &Config {
        &self.config
    }
    fn run(&mut self, jobs: &[Job], frozen: &Frozen) -> Result<Vec<RolloutResult>, String> {
        jobs.par_iter().map(|job| self.rollout(job, policy(frozen, &job.params, &self.spec)?)).collect()
    }
}

/// Rollouts on pmtg-servers: job `j` goes to target `j mod T`; each target
/// runs its share as one batched session stepped in lockstep by
/// [`run_episodes`] (one thread per target).
#[derive(Debug)]
pub struct Remote {
    rt: tokio::runtime::Runtime,
    clients: Vec<Client>,
    env_id: String,
    overrides: Overrides,
    config: Config,
    spec: EnvSpec,
    /// (target, batch size) -> session.
    sessions: std::collections::HashMap<(usize, usize), RemoteSession>,
}

impl Remote {
    /// Connects to every target and asks the first one for the env's
    /// resolved config and specs (`DescribeEnv`).
    pub fn new(targets: &[String], env_id: &str, overrides: &Overrides) -> Result<Self, String> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .map_err(|e| e.to_string())?;
        let clients = rt.block_on(async {
            let mut out = Vec::new();
            for t in targets {
                out.push(Client::connect(t).await.map_err(|e| format!("--target {t}: cannot connect: {e}"))?);
            }
            Ok::<_, String>(out)
        })?;
        let first = clients.first().ok_or("no --target given")?;
        let (config, spec) = rt
            .block_on(first.describe(env_id, overrides))
            .map_err(|e| format!("--target {}: DescribeEnv {env_id}: {}", targets[0], e.message()))?;
        Ok(Self {
            rt,
            clients,
            env_id: env_id.to_owned(),
            overrides: overrides.clone(),
            config,
            spec,
            sessions: Default::default(),
        })
    }

    /// The session for a share of `size` jobs on `target` (created on first use).
    fn take_session(&mut self, target: usize, size: usize) -> Result<RemoteSession, String> {
        if let Some(s) = self.sessions.remove(&(target, size)) {
            return Ok(s);
        }
        self.rt
            .block_on(self.clients[target].create(
                &self.env_id,
                &self.overrides,
                size,
                &SeedSpec::Base(0),
                AutoresetMode::NextStep,
            ))
            .map_err(|e| format!("create session on target {target}: {}", e.message()))
    }
}

impl Backend for Remote {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn config(&self) -> &Config {
        &self.config
    }
    fn run(&mut self, jobs: &[Job], frozen: &Frozen) -> Result<Vec<RolloutResult>, String> {
        let t = self.clients.len();
        let policies: Vec<Policy> =
            jobs.iter().map(|j| policy(frozen, &j.params, &self.spec)).collect::<Result<_, _>>()?;
        let mut shares: Vec<Vec<(usize, Job, Policy)>> = (0..t).map(|_| Vec::new()).collect();
        for (j, (job, policy)) in jobs.iter().zip(policies).enumerate() {
            shares[j % t].push((j, job.clone(), policy));
        }
        let mut taken = Vec::new();
        for (target, share) in shares.into_iter().enumerate().filter(|(_, s)| !s.is_empty()) {
            let key = (target, share.len());
            taken.push((key, self.take_session(target, share.len())?, share));
        }
        let (handle, spec) = (self.rt.handle().clone(), &self.spec);
        let finished: Vec<_> = std::thread::scope(|scope| {
            let threads: Vec<_> = taken
                .into_iter()
                .map(|(key, session, share)| {
                    let handle = handle.clone();
                    scope.spawn(move || {
                        let mut env = Blocking { handle, session };
                        let (share, mut policies): (Vec<(usize, Job)>, Vec<Policy>) =
                            share.into_iter().map(|(j, job, p)| ((j, job), p)).unzip();
                        let seeds: Vec<u64> = share.iter().map(|(_, j)| j.seed).collect();
                        let record: Vec<bool> = share.iter().map(|(_, j)| j.record).collect();
                        let mut stats: Vec<RunningStats> =
                            (0..share.len()).map(|_| RunningStats::new(spec.observation.dim())).collect();
                        let r = run_episodes(&mut env, spec, &seeds, &record, |i, obs, action| {
                            stats[i].push(obs);
                            policies[i].act(obs, action);
                        })
                        .map(|eps| {
                            share
                                .iter()
                                .map(|(j, _)| *j)
                                .zip(eps.into_iter().zip(stats).map(|(e, s)| RolloutResult::of(e, s)))
                                .collect::<Vec<_>>()
                        });
                        (key, env.session, r)
                    })
                })
                .collect();
            threads.into_iter().map(|h| h.join().expect("a rollout thread panicked")).collect()
        });
        let mut all: Vec<Option<RolloutResult>> = vec![None; jobs.len()];
        for (key, session, r) in finished {
            self.sessions.insert(key, session);
            for (j, res) in r? {
                all[j] = Some(res);
            }
        }
        all.into_iter().map(|r| r.ok_or_else(|| "a rollout returned no result".to_owned())).collect()
    }
}
