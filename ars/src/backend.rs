//! Where rollouts run: in this process (rayon over all cores) or on one or
//! more pmtg-servers (`RunEpisodes`: the policy's weights go to the server,
//! whole episodes run there). Both give bit-identical returns for the same jobs.

use std::sync::Arc;

use pmtg_core::rollout::{Episode, run_policy_episode};
use pmtg_core::{Config, EnvKind, EnvSpec, Overrides};
use pmtg_proto::client::Client;
use pmtg_proto::codec::{decode_f32, policy_to_proto, stats_from_result};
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
/// (its own weights, one seed) to target `j mod T`, all in flight at once;
/// the servers run the episodes on their cores and send back the return,
/// the observation statistics and, for evaluations, the info rows. The
/// episode is the one [`InProcess`] runs (`run_policy_episode` on both
/// sides), so the curve is the same.
#[derive(Debug)]
pub struct Remote {
    rt: tokio::runtime::Runtime,
    clients: Vec<Client>,
    targets: Vec<String>,
    env_id: String,
    overrides: Overrides,
    config: Config,
    spec: EnvSpec,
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
            targets: targets.to_vec(),
            env_id: env_id.to_owned(),
            overrides: overrides.clone(),
            config,
            spec,
        })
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
        let mut calls = tokio::task::JoinSet::new();
        for (j, job) in jobs.iter().enumerate() {
            // Checked here too, so a bad policy is this process's error, not a server's.
            policy(frozen, &job.params, &self.spec)?;
            let t = j % self.clients.len();
            let client = self.clients[t].clone();
            let message = policy_to_proto(frozen, &job.params, inputs, outputs);
            let (env, overrides, target) = (self.env_id.clone(), self.overrides.clone(), self.targets[t].clone());
            let (seed, record) = (job.seed, job.record);
            calls.spawn_on(
                async move {
                    let r = client.run_episodes(&env, &overrides, message, &[seed], record).await;
                    (j, r.map_err(|e| format!("--target {target}: RunEpisodes: {}", e.message())))
                },
                self.rt.handle(),
            );
        }
        let mut all: Vec<Option<RolloutResult>> = vec![None; jobs.len()];
        self.rt.block_on(async {
            while let Some(joined) = calls.join_next().await {
                let (j, r) = joined.map_err(|e| format!("a RunEpisodes task failed: {e}"))?;
                let e = r?.remove(0);
                let infos = if jobs[j].record {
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
                all[j] = Some(RolloutResult {
                    ret: e.episode_return,
                    steps: e.steps as usize,
                    terminated: e.fell,
                    stats: stats_from_result(&e),
                    infos,
                });
            }
            Ok::<_, String>(())
        })?;
        all.into_iter().map(|r| r.ok_or_else(|| "a rollout returned no result".to_owned())).collect()
    }
}
