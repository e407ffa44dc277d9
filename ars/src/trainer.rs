//! Augmented Random Search, version V2-t (Mania, Guy and Recht, 2018): a
//! linear policy without bias (or, beyond the paper's ARS, a small MLP whose
//! flat parameters are searched the same way), running observation normalisation, `N`
//! directions per iteration each tried at `+nu delta` and `-nu delta`, the
//! top `b` directions by `max(r+, r-)`, and a step scaled by the std of the
//! `2b` returns used:
//!
//! ```text
//! W <- W + alpha / (b sigma_R) sum_{k in top b} (r+_k - r-_k) delta_k
//! ```
//!
//! Every random number of iteration `i` comes from `(seed, i)`, and both
//! rollouts of a direction share one episode seed, so a run is a pure
//! function of its seed: in-process, remote and resumed runs agree.

use pmtg_core::rng::Rng;
use serde::{Deserialize, Serialize};

use crate::backend::{Backend, Frozen, Job, RolloutResult};
use pmtg_core::policy::{Architecture, Output};
use pmtg_core::stats::RunningStats;

/// Hyper-parameters (command line or a TOML file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Hyper {
    /// Directions per iteration (`N`); the paper's fastest setting is 8.
    pub directions: usize,
    /// Directions used in the update (`b`).
    pub top: usize,
    /// Step size `alpha`.
    pub step_size: f64,
    /// Exploration noise std `nu`.
    pub noise: f64,
    /// Run seed.
    pub seed: u64,
    /// Stop after this many training rollouts.
    pub max_rollouts: usize,
    /// Seed of the evaluation episode run after every iteration.
    pub eval_seed: u64,
    /// Output mapping of the policy.
    pub output: Output,
    /// The policy's shape: `linear` (the paper's ARS) or `mlp:64,64` (tanh; `:relu`).
    pub policy: Architecture,
    /// Also write `average-policy.json`: the mean of the parameters after each
    /// of the run's last this-many iterations (Polyak averaging of the
    /// iterates), with the final normaliser. 0: off.
    pub average_last: usize,
}

impl Default for Hyper {
    fn default() -> Self {
        Self {
            directions: 8,
            top: 4,
            step_size: 0.02,
            noise: 0.03,
            seed: 0,
            max_rollouts: 1000,
            eval_seed: 1_000_003,
            output: Output::Clip,
            policy: Architecture::Linear,
            average_last: 0,
        }
    }
}

impl Hyper {
    /// The iterations the rollout budget allows (`2 directions` rollouts each).
    pub fn iterations(&self) -> usize {
        self.max_rollouts / (2 * self.directions.max(1))
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), String> {
        if self.directions == 0 {
            return Err("directions: must be at least 1".into());
        }
        if self.top == 0 || self.top > self.directions {
            return Err(format!("top: {} must be in [1, directions = {}]", self.top, self.directions));
        }
        if !(self.step_size > 0.0 && self.step_size.is_finite()) {
            return Err(format!("step_size: {} must be a positive number", self.step_size));
        }
        if !(self.noise > 0.0 && self.noise.is_finite()) {
            return Err(format!("noise: {} must be a positive number", self.noise));
        }
        if self.average_last > self.iterations() {
            return Err(format!(
                "average_last: {} must be at most the run's {} iterations ({} rollouts of {} per iteration)",
                self.average_last,
                self.iterations(),
                self.max_rollouts,
                2 * self.directions
            ));
        }
        self.policy.validate("policy").map_err(|e| e.to_string())
    }
}

/// One evaluation: return, and for speed-tracking envs the speed error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Eval {
    /// Undiscounted return.
    pub ret: f64,
    /// Control steps.
    pub steps: usize,
    /// Ended by a fall.
    pub fell: bool,
    /// Mean |forward_speed - target_speed| over the episode (m/s), where the env reports both.
    pub mean_abs_speed_error: Option<f64>,
    /// The heading at the episode's end (rad from the initial one), where the
    /// env reports `yaw`: the speed is measured along the initial heading, so
    /// a policy that turns loses speed it cannot see.
    #[serde(default)]
    pub final_yaw: Option<f64>,
}

impl Eval {
    /// From a recorded rollout and the env's info keys.
    pub fn of(r: &RolloutResult, info_keys: &[String]) -> Self {
        let ix = |k: &str| info_keys.iter().position(|x| x == k);
        let mean_abs_speed_error =
            r.infos.as_deref().and_then(|rows| pmtg_core::rollout::mean_abs_speed_error(info_keys, rows));
        let final_yaw = match (ix("yaw"), &r.infos) {
            (Some(y), Some(rows)) => rows.last().map(|row| f64::from(row[y])),
            _ => None,
        };
        Self { ret: r.ret, steps: r.steps, fell: r.terminated, mean_abs_speed_error, final_yaw }
    }
}

/// One row of the learning curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurveRow {
    /// Iterations done.
    pub iteration: usize,
    /// Training rollouts done.
    pub rollouts: usize,
    /// Wall seconds of training so far.
    pub wall_seconds: f64,
    /// Control steps of the training rollouts so far (evaluations not counted).
    #[serde(default)]
    pub control_steps: usize,
    /// Mean return of this iteration's `2N` rollouts.
    pub mean_return: f64,
    /// Best return among them.
    pub max_return: f64,
    /// The evaluation after this iteration.
    pub eval: Eval,
}

/// Everything a run needs to continue: saved after every iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Hyper-parameters.
    pub hyper: Hyper,
    /// Env id.
    pub env: String,
    /// Resolved env config.
    pub config: pmtg_core::Config,
    /// Policy inputs / outputs.
    pub inputs: usize,
    /// Policy outputs.
    pub outputs: usize,
    /// The policy's shape (runs before the MLP: linear).
    #[serde(default)]
    pub architecture: Architecture,
    /// Iterations done.
    pub iteration: usize,
    /// Training rollouts done.
    pub rollouts: usize,
    /// The flat parameters (linear: `outputs x inputs`; `pmtg_core::policy`'s layout).
    pub weights: Vec<f64>,
    /// Observation statistics.
    pub stats: RunningStats,
    /// The learning curve so far.
    pub curve: Vec<CurveRow>,
    /// The sum of the parameters after each iteration in the last
    /// `hyper.average_last` (empty before the first of them).
    #[serde(default)]
    pub tail_sum: Vec<f64>,
    /// How many iterations `tail_sum` holds.
    #[serde(default)]
    pub tail_count: usize,
}

fn mix(a: u64, b: u64) -> u64 {
    // SplitMix-style mixing of two words into one seed.
    let mut z = a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(17);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl TrainState {
    /// A fresh run: the architecture's starting parameters (linear: zeros;
    /// MLP: seeded hidden layers, a zero output layer), empty statistics.
    pub fn new(hyper: Hyper, env: &str, backend: &dyn Backend) -> Self {
        let (inputs, outputs) = (backend.spec().observation.dim(), backend.spec().action.dim());
        let architecture = hyper.policy.clone();
        let weights = architecture.initial_params(inputs, outputs, mix(hyper.seed, u64::MAX));
        Self {
            hyper,
            env: env.to_owned(),
            config: backend.config().clone(),
            inputs,
            outputs,
            architecture,
            iteration: 0,
            rollouts: 0,
            weights,
            stats: RunningStats::new(inputs),
            curve: Vec::new(),
            tail_sum: Vec::new(),
            tail_count: 0,
        }
    }

    /// Raises the run's rollout budget to `max_rollouts` (a resumed run that
    /// trains on). The budget only grows, and not under `average_last`, whose
    /// tail is counted back from the budget's end. With no averaging the run
    /// then goes on exactly as one started with the larger budget would.
    pub fn extend_budget(&mut self, max_rollouts: usize) -> Result<(), String> {
        let h = &self.hyper;
        if max_rollouts < h.max_rollouts {
            return Err(format!(
                "max_rollouts: {max_rollouts} is below the run's budget of {}; a resumed run's budget can only grow",
                h.max_rollouts
            ));
        }
        if h.average_last > 0 && max_rollouts != h.max_rollouts {
            return Err(format!(
                "max_rollouts: the run averages its last {} iterations (average_last), counted from its budget's end; its budget of {} cannot change",
                h.average_last, h.max_rollouts
            ));
        }
        self.hyper.max_rollouts = max_rollouts;
        self.hyper.validate()
    }

    /// Whether the rollout budget is spent.
    pub fn finished(&self) -> bool {
        self.rollouts + 2 * self.hyper.directions > self.hyper.max_rollouts
    }

    /// The frozen normaliser and the policy's shape, for a backend call.
    pub fn frozen(&self) -> Frozen {
        Frozen {
            architecture: self.architecture.clone(),
            mean: self.stats.mean.clone(),
            std: self.stats.std(),
            output: self.hyper.output,
        }
    }

    /// Runs the evaluation episode of the current policy.
    pub fn evaluate(&self, backend: &mut dyn Backend, seed: u64) -> Result<Eval, String> {
        self.evaluate_params(backend, self.weights.clone(), seed)
    }

    /// Runs the evaluation episode of `params` with this run's normaliser
    /// (the averaged policy's, say).
    pub fn evaluate_params(&self, backend: &mut dyn Backend, params: Vec<f64>, seed: u64) -> Result<Eval, String> {
        let job = Job { params, seed, record: true };
        let r = backend.run(&[job], &self.frozen())?;
        Ok(Eval::of(&r[0], &backend.spec().info_keys))
    }

    /// One ARS iteration plus its evaluation; returns the new curve row.
    pub fn iterate(&mut self, backend: &mut dyn Backend, wall_seconds: f64) -> Result<CurveRow, String> {
        let h = self.hyper.clone();
        let p = self.weights.len();
        let mut rng = Rng::new(mix(h.seed, self.iteration as u64));
        let deltas: Vec<Vec<f64>> = (0..h.directions).map(|_| (0..p).map(|_| rng.normal()).collect()).collect();
        let episode_seeds: Vec<u64> = (0..h.directions).map(|_| rng.next_u64()).collect();
        let mut jobs = Vec::with_capacity(2 * h.directions);
        for (delta, &seed) in deltas.iter().zip(&episode_seeds) {
            for sign in [1.0, -1.0] {
                let params = self.weights.iter().zip(delta).map(|(w, d)| w + sign * h.noise * d).collect();
                jobs.push(Job { params, seed, record: false });
            }
        }
        let results = backend.run(&jobs, &self.frozen())?;
        for r in &results {
            self.stats.merge(&r.stats);
        }
        let pairs: Vec<(f64, f64)> = results.chunks(2).map(|c| (c[0].ret, c[1].ret)).collect();
        let mut order: Vec<usize> = (0..h.directions).collect();
        order.sort_by(|&a, &b| {
            let (ma, mb) = (pairs[a].0.max(pairs[a].1), pairs[b].0.max(pairs[b].1));
            mb.total_cmp(&ma).then(a.cmp(&b))
        });
        let top = &order[..h.top];
        let used: Vec<f64> = top.iter().flat_map(|&k| [pairs[k].0, pairs[k].1]).collect();
        let mu = used.iter().sum::<f64>() / used.len() as f64;
        let sigma = (used.iter().map(|r| (r - mu).powi(2)).sum::<f64>() / used.len() as f64).sqrt();
        let sigma = if sigma < 1e-8 { 1.0 } else { sigma };
        let scale = h.step_size / (h.top as f64 * sigma);
        for &k in top {
            let diff = pairs[k].0 - pairs[k].1;
            for (w, d) in self.weights.iter_mut().zip(&deltas[k]) {
                *w += scale * diff * d;
            }
        }
        self.iteration += 1;
        self.rollouts += jobs.len();
        if h.average_last > 0 && self.iteration + h.average_last > h.iterations() {
            if self.tail_sum.is_empty() {
                self.tail_sum = vec![0.0; p];
            }
            for (s, w) in self.tail_sum.iter_mut().zip(&self.weights) {
                *s += w;
            }
            self.tail_count += 1;
        }
        let returns: Vec<f64> = results.iter().map(|r| r.ret).collect();
        let eval = self.evaluate(backend, h.eval_seed)?;
        let before = self.curve.last().map_or(0, |r| r.control_steps);
        let row = CurveRow {
            iteration: self.iteration,
            rollouts: self.rollouts,
            wall_seconds,
            control_steps: before + results.iter().map(|r| r.steps).sum::<usize>(),
            mean_return: returns.iter().sum::<f64>() / returns.len() as f64,
            max_return: returns.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            eval,
        };
        self.curve.push(row.clone());
        Ok(row)
    }

    /// The learning curve as CSV.
    pub fn curve_csv(&self) -> String {
        let mut s = String::from(
            "iteration,rollouts,wall_seconds,mean_return,max_return,eval_return,eval_steps,eval_fell,eval_speed_error,control_steps\n",
        );
        for r in &self.curve {
            let err = r.eval.mean_abs_speed_error.map(|e| format!("{e:.6}")).unwrap_or_default();
            s += &format!(
                "{},{},{:.3},{:.6},{:.6},{:.6},{},{},{err},{}\n",
                r.iteration,
                r.rollouts,
                r.wall_seconds,
                r.mean_return,
                r.max_return,
                r.eval.ret,
                r.eval.steps,
                u8::from(r.eval.fell),
                r.control_steps
            );
        }
        s
    }

    /// The mean of the parameters over the averaged tail so far (`None`
    /// before its first iteration, or with `average_last` 0).
    pub fn averaged_params(&self) -> Option<Vec<f64>> {
        (self.tail_count > 0).then(|| self.tail_sum.iter().map(|s| s / self.tail_count as f64).collect())
    }

    /// Writes the run folder: `policy.json` (the latest policy),
    /// `best-policy.json` (the best evaluation's, the first on ties),
    /// `average-policy.json` (with `average_last`, once its tail has begun:
    /// the mean over the tail so far), `curve.csv` and `state.json`, each
    /// atomically.
    pub fn save(&self, out: &std::path::Path) -> Result<(), String> {
        use crate::policy::{PolicyFile, write_atomic};
        let policy =
            PolicyFile::of_params(&self.env, &self.config, self.frozen(), &self.weights, self.inputs, self.outputs);
        policy.save(&out.join("policy.json"))?;
        if let Some(avg) = self.averaged_params() {
            PolicyFile::of_params(&self.env, &self.config, self.frozen(), &avg, self.inputs, self.outputs)
                .save(&out.join("average-policy.json"))?;
        }
        if let Some((last, earlier)) = self.curve.split_last()
            && earlier.iter().all(|r| r.eval.ret < last.eval.ret)
        {
            policy.save(&out.join("best-policy.json"))?;
        }
        write_atomic(&out.join("curve.csv"), self.curve_csv().as_bytes())?;
        let s = serde_json::to_string(self).map_err(|e| e.to_string())?;
        write_atomic(&out.join("state.json"), s.as_bytes())
    }
}
