//! Open-loop pre-optimisation of the Minitaur's leg TG (the paper: the
//! walking TG is "pre-optimized as a standalone open-loop controller").
//!
//! The TG runs alone (zero residuals, zero parameter deltas, so the robot
//! follows the nominal gait) for a few seeded episodes; the score of one
//! episode is the forward distance along world x, and an episode that falls
//! scores `min(distance, 0) - 1 - remaining fraction of the episode`, so any
//! gait that stays up beats every gait that falls. With a target speed `v`
//! the distance counts up to `v T` and every metre beyond it counts against
//! the gait (`d - 2 max(0, d - v T)`): the nominal gait then walks at `v`
//! and the policy modulates around it. The search is a
//! cross-entropy method with a diagonal Gaussian over the searched keys,
//! each scaled to `[0, 1]` by its bounds: sample a population, keep the
//! elite, move the mean to their weighted mean and the spread to their
//! weighted spread (smoothed). Deterministic for a seed: candidates come from
//! one RNG in order and are scored in parallel, results in candidate order.

use std::fmt::Write as _;
use std::sync::Arc;

use pmtg_core::rng::Rng;
use pmtg_core::rollout::run_episodes;
use pmtg_core::{AutoresetMode, Config, EnvKind, Overrides, Session, Value};
use rayon::prelude::*;

/// One searched key and its search bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dim {
    /// Minitaur config key.
    pub key: &'static str,
    /// Lower search bound.
    pub low: f64,
    /// Upper search bound.
    pub high: f64,
}

/// The TG constants (C_s, A_e, theta, beta) and the nominal f, alpha, h,
/// with the ranges searched.
pub const DIMS: [Dim; 7] = [
    Dim { key: "tg_swing_center", low: -0.6, high: 0.6 },
    Dim { key: "tg_extension_amplitude", low: 0.0, high: 0.6 },
    Dim { key: "tg_extension_difference", low: -0.3, high: 0.3 },
    Dim { key: "tg_swing_fraction", low: 0.1, high: 0.6 },
    Dim { key: "tg_nominal_frequency", low: 0.5, high: 3.5 },
    Dim { key: "tg_nominal_amplitude", low: 0.0, high: 0.8 },
    Dim { key: "tg_nominal_height", low: -0.3, high: 0.5 },
];

/// Search settings.
#[derive(Debug, Clone)]
pub struct Search {
    /// Generations.
    pub generations: usize,
    /// Candidates per generation.
    pub population: usize,
    /// Candidates kept per generation.
    pub elite: usize,
    /// Initial spread in scaled units.
    pub sigma: f64,
    /// RNG seed for the candidates.
    pub seed: u64,
    /// Episode seeds each candidate is scored on (pushes follow the config).
    pub episode_seeds: Vec<u64>,
    /// Base config: everything not searched (gait, pushes, episode length...).
    pub base: Overrides,
    /// Searched keys (the rest of [`DIMS`] stay as in `base` or the defaults).
    pub dims: Vec<Dim>,
    /// Optional forward speed (m/s) the nominal gait should walk at.
    pub target_speed: Option<f64>,
}

/// A scored candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// Values of the searched keys, in `dims` order.
    pub values: Vec<f64>,
    /// Mean episode score (m).
    pub score: f64,
    /// Mean forward distance (m).
    pub distance: f64,
    /// Episodes that fell.
    pub falls: usize,
}

/// One generation's summary.
#[derive(Debug, Clone)]
pub struct Generation {
    /// 1-based.
    pub index: usize,
    /// Best of this generation.
    pub best: Scored,
    /// Mean score of this generation.
    pub mean_score: f64,
    /// Best so far.
    pub best_ever: Scored,
}

/// Scores one candidate: its episodes (one per seed) in one session,
/// through the rollout loop every other caller runs.
fn score(kind: &dyn EnvKind, config: &Config, seeds: &[u64], target_speed: Option<f64>) -> (f64, f64, usize) {
    let mut session = Session::new("tg-search", kind, config.values(), seeds.to_vec(), AutoresetMode::NextStep)
        .expect("config was validated");
    let spec = session.spec().clone();
    let d_at = spec.info_keys.iter().position(|k| k == "distance").expect("minitaur info has distance");
    let record = vec![true; seeds.len()];
    let episodes = run_episodes(&mut session, &spec, seeds, &record, |_, _, action| action.fill(0.0))
        .expect("the TG search's own session steps");
    let (mut total, mut dist, mut falls) = (0.0, 0.0, 0);
    let max = f64::from(spec.max_episode_steps);
    for e in episodes {
        let x0 = f64::from(e.reset_info.as_ref().expect("recorded")[d_at]);
        let last = e.infos.as_ref().and_then(|rows| rows.last()).expect("at least one step");
        let d = f64::from(last[d_at]) - x0;
        dist += d;
        if e.terminated {
            falls += 1;
            total += d.min(0.0) - 1.0 - (1.0 - e.steps as f64 / max);
        } else {
            let cap = target_speed.map_or(f64::INFINITY, |v| v * max * spec.control_dt);
            total += d - 2.0 * (d - cap).max(0.0);
        }
    }
    let n = seeds.len() as f64;
    (total / n, dist / n, falls)
}

impl Search {
    /// Checks the settings and resolves the base config.
    pub fn validate(&self, kind: &dyn EnvKind) -> Result<Config, String> {
        if self.population < 2 || self.elite < 1 || self.elite > self.population {
            return Err(format!(
                "population must be at least 2 and elite in [1, population]; got population {}, elite {}",
                self.population, self.elite
            ));
        }
        if self.episode_seeds.is_empty() || self.generations == 0 || self.dims.is_empty() {
            return Err("need at least one episode seed, one generation and one searched key".into());
        }
        if let Some(v) = self.target_speed.filter(|v| !(*v > 0.0 && v.is_finite())) {
            return Err(format!("target speed {v} is not a positive number of m/s"));
        }
        if !(self.sigma > 0.0 && self.sigma <= 1.0) {
            return Err(format!("sigma {} is not in (0, 1]", self.sigma));
        }
        kind.schema().resolve(&self.base).map_err(|e| e.to_string())
    }

    fn config_of(&self, kind: &dyn EnvKind, values: &[f64]) -> Config {
        let mut o = self.base.clone();
        for (d, v) in self.dims.iter().zip(values) {
            o.insert(d.key.to_owned(), Value::Number(*v));
        }
        kind.schema().resolve(&o).expect("search bounds lie inside the schema bounds")
    }

    /// Runs the search, calling `progress` after each generation.
    pub fn run(&self, kind: &Arc<dyn EnvKind>, mut progress: impl FnMut(&Generation)) -> Result<Scored, String> {
        let base = self.validate(kind.as_ref())?;
        let d = self.dims.len();
        let scale = |z: f64, dim: &Dim| dim.low + z.clamp(0.0, 1.0) * (dim.high - dim.low);
        // Start from the base config's values.
        let mut mean: Vec<f64> = self
            .dims
            .iter()
            .map(|dim| ((base.number(dim.key) - dim.low) / (dim.high - dim.low)).clamp(0.0, 1.0))
            .collect();
        let mut sigma = vec![self.sigma; d];
        let mut rng = Rng::new(self.seed);
        // log-rank weights over the elite.
        let raw: Vec<f64> = (0..self.elite).map(|i| ((self.elite as f64 + 0.5) / (i as f64 + 1.0)).ln()).collect();
        let wsum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / wsum).collect();
        let mut best_ever: Option<Scored> = None;
        for g in 1..=self.generations {
            let mut zs: Vec<Vec<f64>> = (0..self.population)
                .map(|_| (0..d).map(|i| (mean[i] + sigma[i] * rng.normal()).clamp(0.0, 1.0)).collect())
                .collect();
            if g == 1 {
                zs[0] = mean.clone(); // the starting point is scored too
            }
            let scored: Vec<Scored> = zs
                .par_iter()
                .map(|z| {
                    let values: Vec<f64> = z.iter().zip(&self.dims).map(|(z, dim)| scale(*z, dim)).collect();
                    let config = self.config_of(kind.as_ref(), &values);
                    let (score, distance, falls) =
                        score(kind.as_ref(), &config, &self.episode_seeds, self.target_speed);
                    Scored { values, score, distance, falls }
                })
                .collect();
            let mut order: Vec<usize> = (0..scored.len()).collect();
            order.sort_by(|&a, &b| scored[b].score.total_cmp(&scored[a].score).then(a.cmp(&b)));
            let elite = &order[..self.elite];
            let new_mean: Vec<f64> =
                (0..d).map(|i| elite.iter().zip(&weights).map(|(&k, w)| w * zs[k][i]).sum()).collect();
            for i in 0..d {
                let var: f64 = elite.iter().zip(&weights).map(|(&k, w)| w * (zs[k][i] - mean[i]).powi(2)).sum();
                sigma[i] = (0.6 * var.sqrt() + 0.4 * sigma[i]).max(0.005);
            }
            mean = new_mean;
            let best = scored[order[0]].clone();
            if best_ever.as_ref().is_none_or(|b| best.score > b.score) {
                best_ever = Some(best.clone());
            }
            let mean_score = scored.iter().map(|s| s.score).sum::<f64>() / scored.len() as f64;
            progress(&Generation { index: g, best, mean_score, best_ever: best_ever.clone().expect("set above") });
        }
        Ok(best_ever.expect("at least one generation"))
    }

    /// The result as a TOML file with an `[env]` table: accepted by
    /// `pmtg-ars train --config-file` and, key by key, by the minitaur env.
    pub fn result_toml(&self, best: &Scored, header: &str) -> String {
        let mut s = String::new();
        for line in header.lines() {
            let _ = writeln!(s, "# {line}");
        }
        // The TG keys of the base config (the gait, fixed constants) go into the
        // table; the scoring settings (episode length, pushes...) only into a comment.
        let is_tg = |k: &str| k == "gait" || k.starts_with("tg_");
        let text = |v: &Value| match v {
            Value::Number(x) => format!("{x:?}"),
            Value::Integer(i) => i.to_string(),
            Value::Flag(b) => b.to_string(),
            Value::Text(t) => format!("{t:?}"),
        };
        let scoring: Vec<String> =
            self.base.iter().filter(|(k, _)| !is_tg(k)).map(|(k, v)| format!("{k} = {}", text(v))).collect();
        if !scoring.is_empty() {
            let _ = writeln!(s, "# scored with: {}", scoring.join(", "));
        }
        s += "[env]\n";
        let mut keys: Vec<(String, String)> = Vec::new();
        for (k, v) in &self.base {
            if is_tg(k) && !self.dims.iter().any(|d| d.key == k) {
                keys.push((k.clone(), text(v)));
            }
        }
        for (d, v) in self.dims.iter().zip(&best.values) {
            keys.push((d.key.to_owned(), format!("{:?}", round6(*v))));
        }
        for (k, v) in keys {
            let _ = writeln!(s, "{k} = {v}");
        }
        s
    }
}

/// Rounded to 6 decimals (the shipped defaults are written this way).
pub fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_result_file_is_an_env_table_that_resolves() {
        let mut base = Overrides::new();
        base.insert("gait".into(), Value::Text("walk".into()));
        base.insert("episode_seconds".into(), Value::Number(2.0));
        let s = Search {
            generations: 1,
            population: 2,
            elite: 1,
            sigma: 0.1,
            seed: 0,
            episode_seeds: vec![0],
            base,
            dims: DIMS.to_vec(),
            target_speed: None,
        };
        let best = Scored {
            values: DIMS.iter().map(|d| (d.low + d.high) / 2.0).collect(),
            score: 0.0,
            distance: 0.0,
            falls: 0,
        };
        let text = s.result_toml(&best, "header");
        #[derive(serde::Deserialize)]
        struct F {
            env: std::collections::BTreeMap<String, Value>,
        }
        let f: F = toml::from_str(&text).unwrap();
        assert_eq!(f.env.len(), 8, "gait and the seven searched keys, not the episode length");
        assert!(text.contains("# scored with: episode_seconds = 2.0"));
        let kind = pmtg_envs::minitaur::env::MinitaurKind::new();
        let c = kind.schema().resolve(&f.env).unwrap();
        assert_eq!(c.number("tg_nominal_frequency"), 2.0);
        assert_eq!(c.choice("gait"), "walk");
    }
}
