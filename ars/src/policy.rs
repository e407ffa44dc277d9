//! The policy file, runnable from any language (`docs/training-ars.md`).
//!
//! Format 2 (written since the MLP): `"format": 2` and `"architecture"`:
//! * `"linear"`: `"weights"` (`outputs x inputs`), `action = W ((obs - obs_mean) / obs_std)`;
//! * `"mlp:W1,W2:tanh"` (or `:relu`): `"layers"`, each `{"weights": out x in, "bias": out}`,
//!   input side first; the hidden layers apply the activation, the last one does not.
//!
//! Then `output` maps into the action bounds: `clip`, or `tanh`
//! (`low + (tanh(z) + 1) / 2 (high - low)`). Format 1 (no `format` key) is the
//! linear file of earlier versions and is still read.

use std::path::Path;

use pmtg_core::Config;
use pmtg_core::policy::{Architecture, Frozen, Output};
use serde::{Deserialize, Serialize};

/// The policy file format this version writes.
pub const FORMAT: u32 = 2;

fn format_1() -> u32 {
    1
}

/// One MLP layer in a policy file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Layer {
    /// `out x in`.
    pub weights: Vec<Vec<f64>>,
    /// `out`.
    pub bias: Vec<f64>,
}

/// A policy file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyFile {
    /// File format: 1 (linear only, no `format` key) or 2.
    #[serde(default = "format_1")]
    pub format: u32,
    /// The env id.
    pub env: String,
    /// The env config it was trained on (all keys, defaults filled in).
    pub config: Config,
    /// `linear` or `mlp:...` (format 1: linear).
    #[serde(default)]
    pub architecture: Architecture,
    /// Linear: `outputs x inputs`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub weights: Vec<Vec<f64>>,
    /// MLP: the layers, input side first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub layers: Vec<Layer>,
    /// Observation mean.
    pub obs_mean: Vec<f64>,
    /// Observation std (already floored).
    pub obs_std: Vec<f64>,
    /// Output mapping.
    pub output: Output,
}

impl PolicyFile {
    /// The file of a policy's flat parameters (the layout of
    /// [`pmtg_core::policy`]): `inputs` observations, `outputs` actions.
    pub fn of_params(
        env: &str,
        config: &Config,
        frozen: Frozen,
        params: &[f64],
        inputs: usize,
        outputs: usize,
    ) -> Self {
        let Frozen { architecture, mean: obs_mean, std: obs_std, output } = frozen;
        let (mut weights, mut layers) = (Vec::new(), Vec::new());
        let mut at = 0;
        for (o, i, bias) in architecture.layers(inputs, outputs) {
            let w: Vec<Vec<f64>> = params[at..at + o * i].chunks(i).map(<[f64]>::to_vec).collect();
            at += o * i;
            if bias {
                layers.push(Layer { weights: w, bias: params[at..at + o].to_vec() });
                at += o;
            } else {
                weights = w;
            }
        }
        Self {
            format: FORMAT,
            env: env.to_owned(),
            config: config.clone(),
            architecture,
            weights,
            layers,
            obs_mean,
            obs_std,
            output,
        }
    }

    /// The normaliser, architecture and output mapping.
    pub fn frozen(&self) -> Frozen {
        Frozen {
            architecture: self.architecture.clone(),
            mean: self.obs_mean.clone(),
            std: self.obs_std.clone(),
            output: self.output,
        }
    }

    /// The flat parameters, checked against `inputs` observations and
    /// `outputs` actions (an error names the file's field and the shape it needs).
    pub fn params(&self, inputs: usize, outputs: usize) -> Result<Vec<f64>, String> {
        let shapes = self.architecture.layers(inputs, outputs);
        let check = |what: &str, w: &[Vec<f64>], o: usize, i: usize| {
            if w.len() != o || w.iter().any(|r| r.len() != i) {
                let got = format!("{} x {}", w.len(), w.first().map_or(0, Vec::len));
                return Err(format!(
                    "{what}: {got}; the env needs {o} x {i} ({inputs} observations, {outputs} actions)"
                ));
            }
            Ok(())
        };
        let mut p = Vec::with_capacity(self.architecture.param_count(inputs, outputs));
        match self.architecture {
            Architecture::Linear => {
                if !self.layers.is_empty() {
                    return Err("layers: a linear policy has weights, not layers".into());
                }
                let (o, i, _) = shapes[0];
                check("weights", &self.weights, o, i)?;
                p.extend(self.weights.concat());
            }
            Architecture::Mlp { .. } => {
                if !self.weights.is_empty() {
                    return Err("weights: an MLP policy has layers, not weights".into());
                }
                if self.layers.len() != shapes.len() {
                    return Err(format!(
                        "layers: {} layers; {} has {}",
                        self.layers.len(),
                        self.architecture,
                        shapes.len()
                    ));
                }
                for (k, (l, &(o, i, _))) in self.layers.iter().zip(&shapes).enumerate() {
                    check(&format!("layers[{k}].weights"), &l.weights, o, i)?;
                    if l.bias.len() != o {
                        return Err(format!("layers[{k}].bias: {} values; the layer has {o} outputs", l.bias.len()));
                    }
                    p.extend(l.weights.concat());
                    p.extend(&l.bias);
                }
            }
        }
        Ok(p)
    }

    /// Reads a policy file (format 1 or 2).
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let p: Self = serde_json::from_str(&text).map_err(|e| format!("{}: not a policy file: {e}", path.display()))?;
        if p.format == 0 || p.format > FORMAT {
            return Err(format!(
                "{}: policy file format {} is not one this version reads (1 to {FORMAT})",
                path.display(),
                p.format
            ));
        }
        if p.format == 1 && p.architecture != Architecture::Linear {
            return Err(format!("{}: format 1 files are linear; an MLP needs format 2", path.display()));
        }
        Ok(p)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(arch: &str, inputs: usize, outputs: usize) {
        let arch: Architecture = arch.parse().unwrap();
        let n = arch.param_count(inputs, outputs);
        let params: Vec<f64> = (0..n).map(|k| k as f64 * 0.5 - 3.0).collect();
        let frozen =
            Frozen { architecture: arch, mean: vec![0.0; inputs], std: vec![1.0; inputs], output: Output::Tanh };
        let f =
            PolicyFile::of_params("e", &Config::from_resolved(Default::default()), frozen, &params, inputs, outputs);
        let text = serde_json::to_string(&f).unwrap();
        let back: PolicyFile = serde_json::from_str(&text).unwrap();
        assert_eq!(back, f);
        assert_eq!(back.params(inputs, outputs).unwrap(), params);
        assert!(back.params(inputs + 1, outputs).is_err());
    }

    #[test]
    fn files_round_trip_their_params() {
        roundtrip("linear", 7, 11);
        roundtrip("mlp:5,3:relu", 7, 11);
        roundtrip("mlp:4", 2, 1);
    }

    #[test]
    fn a_format_1_file_reads_as_linear() {
        let text = r#"{"env": "e", "config": {}, "weights": [[1.0, 2.0]], "obs_mean": [0, 0], "obs_std": [1, 1], "output": "clip"}"#;
        let f: PolicyFile = serde_json::from_str(text).unwrap();
        assert_eq!((f.format, &f.architecture), (1, &Architecture::Linear));
        assert_eq!(f.params(2, 1).unwrap(), vec![1.0, 2.0]);
        let e = f.params(3, 1).unwrap_err();
        assert!(e.starts_with("weights: 1 x 2; the env needs 1 x 3"), "{e}");
    }
}
