//! Where rollouts run: in this process (rayon over all cores) or on one or
//! more pmtg-servers (one batched session per server, stepped in lockstep).
//! Both give bit-identical returns for the same jobs.

use std::sync::Arc;

use pmtg_core::rng::Rng;
use pmtg_core::{AutoresetMode, Config, EnvKind, EnvSpec, Overrides, SeedSpec};
use pmtg_proto::client::{Client, RemoteSession};
use rayon::prelude::*;

use crate::normalizer::RunningStats;
use crate::policy::{LinearPolicy, Output};

/// One rollout to run: a policy's weights and the episode seed.
#[derive(Debug, Clone)]
pub struct Job {
    /// `outputs x inputs`.
    pub weights: Vec<f64>,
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

/// Runs rollouts.
pub trait Backend {
    /// Specs of the env.
    fn spec(&self) -> &EnvSpec;
    /// The resolved env config.
    fn config(&self) -> &Config;
    /// Runs every job (results in job order) with the frozen normaliser.
    fn run(&mut self, jobs: &[Job], mean: &[f64], std: &[f64], output: Output) -> Result<Vec<RolloutResult>, String>;
}

/// Rollouts in this process, in parallel over rayon's pool.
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

    fn rollout(&self, job: &Job, policy: &LinearPolicy) -> RolloutResult {
        let mut env = self.kind.make(&self.config).expect("config was validated");
        let mut rng = Rng::new(job.seed);
        let (od, ad) = (self.spec.observation.dim(), self.spec.action.dim());
        let mut obs = vec![0.0; od];
        let mut info = vec![0.0; self.spec.info_keys.len()];
        let mut action = vec![0.0; ad];
        env.reset(&mut rng, &mut obs, &mut info);
        let mut r = RolloutResult {
            ret: 0.0,
            steps: 0,
            terminated: false,
            stats: RunningStats::new(od),
            infos: job.record.then(Vec::new),
        };
        loop {
            r.stats.push(&obs);
            policy.act(&obs, &mut action);
            let tr = env.step(&action, &mut rng, &mut obs, &mut info);
            r.ret += f64::from(tr.reward);
            r.steps += 1;
            if let Some(rows) = &mut r.infos {
                rows.push(info.clone());
            }
            if tr.terminated || tr.truncated {
                r.terminated = tr.terminated;
                return r;
            }
        }
    }
}

impl Backend for InProcess {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn config(&self) -> &Config {
        &self.config
    }
    fn run(&mut self, jobs: &[Job], mean: &[f64], std: &[f64], output: Output) -> Result<Vec<RolloutResult>, String> {
        Ok(jobs
            .par_iter()
            .map(|job| {
                let policy =
                    LinearPolicy::new(job.weights.clone(), mean.to_vec(), std.to_vec(), output, &self.spec.action);
                self.rollout(job, &policy)
            })
            .collect())
    }
}

/// Rollouts on pmtg-servers: job `j` goes to target `j mod T`; each target
/// runs its share as one batched session stepped in lockstep.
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
    /// Connects to every target and checks the env.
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
        // The resolved config and specs, from a local resolution of the same overrides
        // (the server validates them again at session creation).
        let local = InProcess::new(env_id, overrides)?;
        Ok(Self {
            rt,
            clients,
            env_id: env_id.to_owned(),
            overrides: overrides.clone(),
            config: local.config,
            spec: local.spec,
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

async fn lockstep(
    session: &mut RemoteSession,
    jobs: Vec<(usize, Job)>,
    mean: Vec<f64>,
    std: Vec<f64>,
    output: Output,
    spec: EnvSpec,
) -> Result<Vec<(usize, RolloutResult)>, String> {
    let n = jobs.len();
    let (od, ad, ik) = (spec.observation.dim(), spec.action.dim(), spec.info_keys.len());
    let policies: Vec<LinearPolicy> = jobs
        .iter()
        .map(|(_, j)| LinearPolicy::new(j.weights.clone(), mean.clone(), std.clone(), output, &spec.action))
        .collect();
    let seeds = jobs.iter().map(|(_, j)| j.seed).collect();
    let reset = session.reset(&SeedSpec::Each(seeds), None).await.map_err(|e| e.message().to_owned())?;
    let mut obs = reset.observations;
    let mut results: Vec<RolloutResult> = jobs
        .iter()
        .map(|(_, j)| RolloutResult {
            ret: 0.0,
            steps: 0,
            terminated: false,
            stats: RunningStats::new(od),
            infos: j.record.then(Vec::new),
        })
        .collect();
    let mut done = vec![false; n];
    // A valid filler action for copies whose rollout is over.
    let filler: Vec<f32> = (0..ad).map(|i| (spec.action.low[i] + spec.action.high[i]) / 2.0).collect();
    let mut actions = vec![0.0f32; n * ad];
    while !done.iter().all(|&d| d) {
        for i in 0..n {
            let a = &mut actions[i * ad..(i + 1) * ad];
            if done[i] {
                a.copy_from_slice(&filler);
            } else {
                results[i].stats.push(&obs[i * od..(i + 1) * od]);
                policies[i].act(&obs[i * od..(i + 1) * od], a);
            }
        }
        let out = session.step(&actions).await.map_err(|e| e.message().to_owned())?;
        for i in 0..n {
            if done[i] {
                continue;
            }
            let r = &mut results[i];
            r.ret += f64::from(out.rewards[i]);
            r.steps += 1;
            if let Some(rows) = &mut r.infos {
                rows.push(out.infos[i * ik..(i + 1) * ik].to_vec());
            }
            if out.terminated[i] != 0 || out.truncated[i] != 0 {
                r.terminated = out.terminated[i] != 0;
                done[i] = true;
            }
        }
        obs = out.observations;
    }
    Ok(jobs.into_iter().map(|(j, _)| j).zip(results).collect())
}

impl Backend for Remote {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn config(&self) -> &Config {
        &self.config
    }
    fn run(&mut self, jobs: &[Job], mean: &[f64], std: &[f64], output: Output) -> Result<Vec<RolloutResult>, String> {
        let t = self.clients.len();
        let mut shares: Vec<Vec<(usize, Job)>> = vec![Vec::new(); t];
        for (j, job) in jobs.iter().enumerate() {
            shares[j % t].push((j, job.clone()));
        }
        let mut taken = Vec::new();
        for (target, share) in shares.into_iter().enumerate().filter(|(_, s)| !s.is_empty()) {
            let key = (target, share.len());
            taken.push((key, self.take_session(target, share.len())?, share));
        }
        let spec = self.spec.clone();
        let finished = self.rt.block_on(async {
            let handles: Vec<_> = taken
                .into_iter()
                .map(|(key, mut session, share)| {
                    let (mean, std, spec) = (mean.to_vec(), std.to_vec(), spec.clone());
                    tokio::spawn(async move {
                        let r = lockstep(&mut session, share, mean, std, output, spec).await;
                        (key, session, r)
                    })
                })
                .collect();
            let mut out = Vec::new();
            for h in handles {
                out.push(h.await.map_err(|e| e.to_string())?);
            }
            Ok::<_, String>(out)
        })?;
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
