//! Where rollouts run: in this process (rayon over all cores) or on one or
//! more pmtg-servers (`RunEpisodes`: the policy's weights go to the server,
//! whole episodes run there, spread over the replicas that answer). Both give bit-identical returns for the same jobs.

use std::sync::Arc;

use pmtg_core::rollout::{Episode, run_policy_episode};
use pmtg_core::{Config, EnvKind, EnvSpec, Overrides};
use pmtg_proto::codec::{decode_f32, policy_to_proto, stats_from_result};
use rayon::prelude::*;

use crate::replicas::{Pool, PoolOptions};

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
        let r = run_policy_episode(
            self.kind.as_ref(),
            &self.config,
            &self.spec,
            job.seed,
            &mut policy,
            job.record,
            &|| false,
        )
        .map_err(|e| format!("{e:?}"))?;
        Ok(RolloutResult::of(r.episode, r.stats))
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

/// Rollouts on pmtg-servers, through `RunEpisodes`: each job is one call
/// (its own weights, one seed), spread over the replicas behind the
/// `--target`s (literal addresses or `dns:///NAME:PORT`, re-resolved every
/// batch), all in flight at once; the servers run the episodes on their cores
/// and send back the return, the observation statistics and, for
/// evaluations, the info rows. The episode is the one [`InProcess`] runs
/// (`run_policy_episode` on both sides), so the curve is the same, and a
/// rollout whose replica dies, hangs or drains runs again on another
/// ([`crate::replicas::Pool::run`]) with the same result.
#[derive(Debug)]
pub struct Remote {
    rt: tokio::runtime::Runtime,
    pool: Pool,
    env_id: String,
    overrides: Overrides,
    config: Config,
    spec: EnvSpec,
}

impl Remote {
    /// [`Remote::with_options`] under the default options (no token, no TLS).
    pub fn new(targets: &[String], env_id: &str, overrides: &Overrides) -> Result<Self, String> {
        Self::with_options(targets, env_id, overrides, PoolOptions::default())
    }

    /// Connects to every replica behind `targets` and asks one of them for
    /// the env's resolved config and specs (`DescribeEnv`).
    pub fn with_options(
        targets: &[String],
        env_id: &str,
        overrides: &Overrides,
        opts: PoolOptions,
    ) -> Result<Self, String> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .map_err(|e| e.to_string())?;
        let pool = rt.block_on(Pool::connect(targets, opts))?;
        let (address, first) = pool.any().ok_or("no replica answers")?;
        let (config, spec) = rt
            .block_on(first.describe(env_id, overrides))
            .map_err(|e| format!("--target {address}: DescribeEnv {env_id}: {}", e.message()))?;
        Ok(Self { rt, pool, env_id: env_id.to_owned(), overrides: overrides.clone(), config, spec })
    }

    /// The replicas that answered at the last batch.
    pub fn replicas(&self) -> Vec<String> {
        self.pool.up().into_iter().map(str::to_owned).collect()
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
        let (inputs, outputs, ik) = (self.spec.observation.dim(), self.spec.action.dim(), self.spec.info_keys.len());
        let mut messages = Vec::with_capacity(jobs.len());
        for job in jobs {
            // Checked here too, so a bad policy is this process's error, not a server's.
            policy(frozen, &job.params, &self.spec)?;
            messages.push(policy_to_proto(frozen, &job.params, inputs, outputs));
        }
        let messages = Arc::new(messages);
        let calls: Arc<Vec<(u64, bool)>> = Arc::new(jobs.iter().map(|j| (j.seed, j.record)).collect());
        let (env, overrides) = (Arc::new(self.env_id.clone()), Arc::new(self.overrides.clone()));
        let results = self.rt.block_on(self.pool.run(jobs.len(), |client, j| {
            let (messages, calls, env, overrides) = (messages.clone(), calls.clone(), env.clone(), overrides.clone());
            async move {
                let (seed, record) = calls[j];
                let mut r = client.run_episodes(&env, &overrides, messages[j].clone(), &[seed], record).await?;
                Ok(r.remove(0))
            }
        }))?;
        jobs.iter()
            .zip(results)
            .map(|(job, e)| {
                let infos = if job.record {
                    let flat = decode_f32(&e.infos).ok_or("RunEpisodes: infos are not float32")?;
                    if flat.len() != e.steps as usize * ik {
                        return Err(format!(
                            "RunEpisodes: {} info values for {} steps of {ik} keys",
                            flat.len(),
                            e.steps
                        ));
                    }
                    Some(flat.chunks(ik.max(1)).map(<[f32]>::to_vec).collect())
                } else {
                    None
                };
                Ok(RolloutResult {
                    ret: e.episode_return,
                    steps: e.steps as usize,
                    terminated: e.fell,
                    stats: stats_from_result(&e),
                    infos,
                })
            })
            .collect()
    }
}
