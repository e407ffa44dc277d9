//! The linear policy and its JSON file: `action = W ((obs - obs_mean) / obs_std)`,
//! then clipped into the action bounds (`clip`) or tanh-scaled into them (`tanh`).

use std::path::Path;

use pmtg_core::{Config, TensorSpec};
use serde::{Deserialize, Serialize};

/// How the linear output becomes an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Output {
    /// Clip each element into `[low, high]`.
    Clip,
    /// `low + (tanh(z) + 1) / 2 (high - low)`.
    Tanh,
}

/// A policy file any language can run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyFile {
    /// The env id.
    pub env: String,
    /// The env config it was trained on (all keys, defaults filled in).
    pub config: Config,
    /// `outputs x inputs`.
    pub weights: Vec<Vec<f64>>,
    /// Observation mean.
    pub obs_mean: Vec<f64>,
    /// Observation std (already floored).
    pub obs_std: Vec<f64>,
    /// Output mapping.
    pub output: Output,
}

impl PolicyFile {
    /// Reads a policy file.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: not a policy file: {e}", path.display()))
    }

    /// Writes atomically (a temporary file renamed over the target).
    pub fn save(&self, path: &Path) -> Result<(), String> {
        let text = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        write_atomic(path, text.as_bytes())
    }
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))
}

/// The policy ready to act.
#[derive(Debug, Clone)]
pub struct LinearPolicy {
    /// `outputs x inputs`, row-major.
    pub weights: Vec<f64>,
    /// Observation mean.
    pub mean: Vec<f64>,
    /// Observation std.
    pub std: Vec<f64>,
    /// Output mapping.
    pub output: Output,
    low: Vec<f64>,
    high: Vec<f64>,
}

impl LinearPolicy {
    /// A policy for the given action spec.
    pub fn new(weights: Vec<f64>, mean: Vec<f64>, std: Vec<f64>, output: Output, action: &TensorSpec) -> Self {
        assert_eq!(weights.len(), action.dim() * mean.len(), "weights must be outputs x inputs");
        Self {
            weights,
            mean,
            std,
            output,
            low: action.low.iter().map(|&v| f64::from(v)).collect(),
            high: action.high.iter().map(|&v| f64::from(v)).collect(),
        }
    }

    /// The action for `obs`, inside the bounds.
    pub fn act(&self, obs: &[f32], out: &mut [f32]) {
        let n = self.mean.len();
        for (j, slot) in out.iter_mut().enumerate() {
            let row = &self.weights[j * n..(j + 1) * n];
            let z: f64 = row
                .iter()
                .zip(obs)
                .enumerate()
                .map(|(i, (w, o))| w * (f64::from(*o) - self.mean[i]) / self.std[i])
                .sum();
            let (lo, hi) = (self.low[j], self.high[j]);
            let a = match self.output {
                Output::Clip => z.clamp(lo, hi),
                Output::Tanh => lo + (z.tanh() + 1.0) / 2.0 * (hi - lo),
            };
            // Rounding to f32 can step just past a bound; keep it inside.
            *slot = (a as f32).clamp(self.low[j] as f32, self.high[j] as f32);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn act_normalises_multiplies_and_clips() {
        let spec = TensorSpec::from_elements("a", &[("a0", -1.0, 1.0), ("a1", 0.0, 4.0)]);
        let p = LinearPolicy::new(vec![1.0, 0.0, 0.0, 10.0], vec![1.0, 0.0], vec![2.0, 1.0], Output::Clip, &spec);
        let mut a = [0.0f32; 2];
        p.act(&[3.0, 0.2], &mut a);
        assert_eq!(a, [1.0, 2.0]); // (3-1)/2 = 1; 10 * 0.2 = 2
        p.act(&[-9.0, 9.0], &mut a);
        assert_eq!(a, [-1.0, 4.0]);
        let t = LinearPolicy { output: Output::Tanh, ..p };
        t.act(&[1.0, 0.0], &mut a);
        assert_eq!(a, [0.0, 2.0]); // tanh(0) maps to the middle
    }
}
