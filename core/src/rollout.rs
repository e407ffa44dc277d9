//! The one rollout loop: a batch of episodes, one per seed, stepped in
//! lockstep until each has ended, wherever the envs live (an in-process
//! [`Session`] here; `pmtg-ars` drives a remote session through it). ARS training and
//! evaluation, the TG search and the remote backend all run it, so an
//! episode means the same thing everywhere.

use crate::config::Config;
use crate::env::EnvKind;
use crate::policy::Policy;
use crate::session::{AutoresetMode, ResetOutput, SeedSpec, Session, StepOutput};
use crate::spec::EnvSpec;
use crate::stats::RunningStats;

/// A batch of envs that can be reset with one seed per env and stepped with
/// one action per env (row-major `num_envs x action_dim`).
pub trait BatchEnv {
    /// Resets every env, env `i` from `seeds[i]`.
    fn reset_each(&mut self, seeds: &[u64]) -> Result<ResetOutput, String>;
    /// Steps every env.
    fn step_all(&mut self, actions: &[f32]) -> Result<StepOutput, String>;
}

impl BatchEnv for Session {
    fn reset_each(&mut self, seeds: &[u64]) -> Result<ResetOutput, String> {
        self.reset(&SeedSpec::Each(seeds.to_vec()), None).map_err(|e| e.to_string())
    }
    fn step_all(&mut self, actions: &[f32]) -> Result<StepOutput, String> {
        self.step(actions).map_err(|e| e.to_string())
    }
}

/// What one episode gave.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Undiscounted return.
    pub ret: f64,
    /// Control steps.
    pub steps: usize,
    /// Ended by termination (a fall) rather than the time limit.
    pub terminated: bool,
    /// With recording: the info row after the reset.
    pub reset_info: Option<Vec<f32>>,
    /// With recording: the info row of every step.
    pub infos: Option<Vec<Vec<f32>>>,
}

/// Runs one episode per seed on `env` (a batch of `seeds.len()` envs with
/// `spec`): `act(i, obs, action)` fills episode `i`'s action from its
/// observation while it runs; an episode that has ended is given the middle
/// of the action bounds until the others end. `record[i]` keeps episode
/// `i`'s info rows (after the reset and after every step).
pub fn run_episodes(
    env: &mut dyn BatchEnv,
    spec: &EnvSpec,
    seeds: &[u64],
    record: &[bool],
    mut act: impl FnMut(usize, &[f32], &mut [f32]),
) -> Result<Vec<Episode>, String> {
    let n = seeds.len();
    let (od, ad, ik) = (spec.observation.dim(), spec.action.dim(), spec.info_keys.len());
    let reset = env.reset_each(seeds)?;
    let mut obs = reset.observations;
    let mut episodes: Vec<Episode> = (0..n)
        .map(|i| {
            let rec = record.get(i).copied().unwrap_or(false);
            Episode {
                ret: 0.0,
                steps: 0,
                terminated: false,
                reset_info: rec.then(|| reset.infos[i * ik..(i + 1) * ik].to_vec()),
                infos: rec.then(Vec::new),
            }
        })
        .collect();
    let mut done = vec![false; n];
    let filler: Vec<f32> = (0..ad).map(|i| (spec.action.low[i] + spec.action.high[i]) / 2.0).collect();
    let mut actions = vec![0.0f32; n * ad];
    while !done.iter().all(|&d| d) {
        for i in 0..n {
            let a = &mut actions[i * ad..(i + 1) * ad];
            if done[i] {
                a.copy_from_slice(&filler);
            } else {
                act(i, &obs[i * od..(i + 1) * od], a);
            }
        }
        let out = env.step_all(&actions)?;
        for i in 0..n {
            if done[i] {
                continue;
            }
            let e = &mut episodes[i];
            e.ret += f64::from(out.rewards[i]);
            e.steps += 1;
            if let Some(rows) = &mut e.infos {
                rows.push(out.infos[i * ik..(i + 1) * ik].to_vec());
            }
            if out.terminated[i] != 0 || out.truncated[i] != 0 {
                e.terminated = out.terminated[i] != 0;
                done[i] = true;
            }
        }
        obs = out.observations;
    }
    Ok(episodes)
}

/// Mean `|forward_speed - target_speed|` over recorded info `rows`, for envs
/// whose `info_keys` have both (the paper's speed-tracking metric); `None`
/// otherwise or without rows.
pub fn mean_abs_speed_error(info_keys: &[String], rows: &[Vec<f32>]) -> Option<f64> {
    let ix = |k: &str| info_keys.iter().position(|x| x == k);
    match (ix("forward_speed"), ix("target_speed")) {
        (Some(v), Some(t)) if !rows.is_empty() => {
            Some(rows.iter().map(|row| f64::from((row[v] - row[t]).abs())).sum::<f64>() / rows.len() as f64)
        }
        _ => None,
    }
}

/// What [`run_policy_episode`] gave: the episode and the statistics of the
/// observations the policy acted on (one per step, the reset's included).
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyEpisode {
    /// The episode.
    pub episode: Episode,
    /// Its observations' running statistics.
    pub stats: RunningStats,
}

/// Why [`run_policy_episode`] did not finish.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RolloutStop {
    /// `stop()` said so (the caller went away).
    Cancelled,
    /// The env failed (a bug: the config was resolved before).
    Failed(String),
}

/// A one-env session that refuses to step once `stop()` is true.
struct Stoppable<'a> {
    session: Session,
    stop: &'a dyn Fn() -> bool,
    stopped: bool,
}

impl BatchEnv for Stoppable<'_> {
    fn reset_each(&mut self, seeds: &[u64]) -> Result<ResetOutput, String> {
        self.session.reset_each(seeds)
    }
    fn step_all(&mut self, actions: &[f32]) -> Result<StepOutput, String> {
        if (self.stop)() {
            self.stopped = true;
            return Err("cancelled".into());
        }
        self.session.step_all(actions)
    }
}

/// One episode of `policy` from `seed` on a fresh one-env session of `kind`
/// under the resolved `config` (with `spec`), through [`run_episodes`]:
/// the rollout `pmtg-ars` runs in-process and the server runs for
/// `RunEpisodes`, so both give the same bits. `stop` is asked before every
/// step.
pub fn run_policy_episode(
    kind: &dyn EnvKind,
    config: &Config,
    spec: &EnvSpec,
    seed: u64,
    policy: &mut Policy,
    record: bool,
    stop: &dyn Fn() -> bool,
) -> Result<PolicyEpisode, RolloutStop> {
    let session = Session::new("rollout", kind, config.values(), vec![seed], AutoresetMode::NextStep)
        .map_err(|e| RolloutStop::Failed(e.to_string()))?;
    let mut env = Stoppable { session, stop, stopped: false };
    let mut stats = RunningStats::new(spec.observation.dim());
    let r = run_episodes(&mut env, spec, &[seed], &[record], |_, obs, action| {
        stats.push(obs);
        policy.act(obs, action);
    });
    match r {
        Ok(mut eps) => Ok(PolicyEpisode { episode: eps.remove(0), stats }),
        Err(_) if env.stopped => Err(RolloutStop::Cancelled),
        Err(e) => Err(RolloutStop::Failed(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, ConfigSchema};
    use crate::env::{Env, EnvKind, Transition};
    use crate::error::EnvError;
    use crate::rng::Rng;
    use crate::session::AutoresetMode;
    use crate::spec::TensorSpec;

    /// Falls after a seed-drawn number of steps (3-9); reward = action.
    #[derive(Debug)]
    struct Counter(EnvSpec, u32, u32);
    impl Env for Counter {
        fn spec(&self) -> &EnvSpec {
            &self.0
        }
        fn reset(&mut self, rng: &mut Rng, obs: &mut [f32], info: &mut [f32]) {
            self.1 = 0;
            self.2 = 3 + (rng.range(0.0, 7.0) as u32);
            obs[0] = 0.0;
            info[0] = self.2 as f32;
        }
        fn step(&mut self, action: &[f32], _: &mut Rng, obs: &mut [f32], info: &mut [f32]) -> Transition {
            self.1 += 1;
            obs[0] = self.1 as f32 / 10.0;
            info[0] = self.1 as f32;
            Transition { reward: action[0], terminated: self.1 >= self.2, truncated: false }
        }
        fn set_episode_config(&mut self, _: &Config) -> Result<(), EnvError> {
            Ok(())
        }
    }
    #[derive(Debug)]
    struct CounterKind(ConfigSchema);
    impl EnvKind for CounterKind {
        fn id(&self) -> &'static str {
            "counter"
        }
        fn description(&self) -> &'static str {
            "falls after 3-9 steps"
        }
        fn schema(&self) -> &ConfigSchema {
            &self.0
        }
        fn make(&self, _: &Config) -> Result<Box<dyn Env>, EnvError> {
            let t = TensorSpec::from_elements("o", &[("v", -1.0, 1.0)]);
            let spec = EnvSpec {
                observation: t.clone(),
                action: t,
                info_keys: vec!["n".into()],
                max_episode_steps: 50,
                control_dt: 1.0,
            };
            Ok(Box::new(Counter(spec, 0, 0)))
        }
    }

    fn session(seeds: &[u64]) -> Session {
        let kind = CounterKind(ConfigSchema { env: "counter", keys: vec![] });
        Session::new("t", &kind, &Default::default(), seeds.to_vec(), AutoresetMode::NextStep).unwrap()
    }

    #[test]
    fn a_batch_gives_each_episode_as_if_run_alone() {
        let seeds = [11u64, 12, 13, 14];
        let mut s = session(&seeds);
        let spec = s.spec().clone();
        let batch = run_episodes(&mut s, &spec, &seeds, &[true; 4], |_, obs, a| a[0] = 1.0 - obs[0]).unwrap();
        let lengths: Vec<usize> = batch.iter().map(|e| e.steps).collect();
        assert!(lengths.iter().any(|&l| l != lengths[0]), "the seeds should give different lengths: {lengths:?}");
        for (i, seed) in seeds.iter().enumerate() {
            let mut alone = session(&[*seed]);
            let one = run_episodes(&mut alone, &spec, &[*seed], &[true], |_, obs, a| a[0] = 1.0 - obs[0]).unwrap();
            assert_eq!(one[0], batch[i], "episode {i}");
            let e = &batch[i];
            assert!(e.terminated);
            assert_eq!(e.reset_info.as_ref().unwrap()[0] as usize, e.steps);
            assert_eq!(e.infos.as_ref().unwrap().len(), e.steps);
        }
    }
}
