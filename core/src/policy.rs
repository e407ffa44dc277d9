//! Policies that act from observations, as `pmtg-ars` trains them and the
//! server runs them: the observation is normalised (`x = (obs - mean) / std`),
//! fed through a linear map (ARS's policy, no bias) or a small MLP (hidden
//! layers with biases and tanh or ReLU, a linear output layer with a bias),
//! and the result is mapped into the action bounds (`clip` or `tanh`).
//!
//! The parameters are one flat vector, the layout ARS perturbs:
//! * linear: `W` (`outputs x inputs`, row-major);
//! * MLP: for each layer in order, its weights (`out x in`, row-major) and
//!   then its bias (`out`).

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::error::EnvError;
use crate::rng::Rng;
use crate::spec::TensorSpec;

/// The widest hidden layer an MLP may have (the paper's networks have up to 200 units).
pub const MAX_HIDDEN_WIDTH: usize = 200;
/// The most hidden layers an MLP may have.
pub const MAX_HIDDEN_LAYERS: usize = 4;

/// How the last layer's output becomes an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Output {
    /// Clip each element into `[low, high]`.
    Clip,
    /// `low + (tanh(z) + 1) / 2 (high - low)`.
    Tanh,
}

/// The hidden layers' nonlinearity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// `tanh(x)`.
    Tanh,
    /// `max(x, 0)`.
    Relu,
}

impl Activation {
    fn apply(self, x: f64) -> f64 {
        match self {
            Activation::Tanh => x.tanh(),
            Activation::Relu => x.max(0.0),
        }
    }
    fn name(self) -> &'static str {
        match self {
            Activation::Tanh => "tanh",
            Activation::Relu => "relu",
        }
    }
}

/// The policy's shape. Written `linear` or `mlp:W1,W2[:tanh|:relu]` (tanh
/// when not given) on the command line and in files.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Architecture {
    /// `a = W x`, no bias.
    #[default]
    Linear,
    /// Hidden layers of these widths, then a linear output layer.
    Mlp {
        /// Hidden layer widths, input side first.
        hidden: Vec<usize>,
        /// Their nonlinearity.
        activation: Activation,
    },
}

impl fmt::Display for Architecture {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Architecture::Linear => f.write_str("linear"),
            Architecture::Mlp { hidden, activation } => {
                let w: Vec<String> = hidden.iter().map(|w| w.to_string()).collect();
                write!(f, "mlp:{}:{}", w.join(","), activation.name())
            }
        }
    }
}

impl std::str::FromStr for Architecture {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let help = "expected `linear` or `mlp:W1,W2[:tanh|:relu]` (e.g. mlp:64,64)";
        if s == "linear" {
            return Ok(Architecture::Linear);
        }
        let Some(rest) = s.strip_prefix("mlp:") else {
            return Err(format!("policy {s:?}: {help}"));
        };
        let (widths, activation) = match rest.split_once(':') {
            None => (rest, Activation::Tanh),
            Some((w, "tanh")) => (w, Activation::Tanh),
            Some((w, "relu")) => (w, Activation::Relu),
            Some((_, a)) => return Err(format!("policy {s:?}: activation {a:?} is not tanh or relu")),
        };
        let hidden = widths
            .split(',')
            .map(|w| {
                w.trim()
                    .parse::<usize>()
                    .map_err(|_| format!("policy {s:?}: width {w:?} is not a whole number; {help}"))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let arch = Architecture::Mlp { hidden, activation };
        arch.validate("policy").map_err(|e| e.to_string())?;
        Ok(arch)
    }
}

impl TryFrom<String> for Architecture {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<Architecture> for String {
    fn from(a: Architecture) -> String {
        a.to_string()
    }
}

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> EnvError {
    EnvError::InvalidArgument { field: field.into(), reason: reason.into() }
}

/// `InvalidArgument` for the first NaN or infinite element of `v`, named `field[i]`.
pub fn check_finite(field: &str, v: &[f64]) -> Result<(), EnvError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(invalid(format!("{field}[{i}]"), format!("value {} is not finite", v[i]))),
        None => Ok(()),
    }
}

/// Checks a normaliser for `inputs` observations: both vectors of that
/// length and finite, every std positive (fields `{field}.obs_mean`,
/// `{field}.obs_std[i]`).
pub fn check_normaliser(field: &str, mean: &[f64], std: &[f64], inputs: usize) -> Result<(), EnvError> {
    for (name, v) in [("obs_mean", mean), ("obs_std", std)] {
        if v.len() != inputs {
            return Err(invalid(
                format!("{field}.{name}"),
                format!("{} values; the observation has {inputs}", v.len()),
            ));
        }
        check_finite(&format!("{field}.{name}"), v)?;
    }
    match std.iter().position(|&s| s <= 0.0) {
        Some(i) => Err(invalid(format!("{field}.obs_std[{i}]"), format!("value {} must be positive", std[i]))),
        None => Ok(()),
    }
}

impl Architecture {
    /// Checks the widths (`field` names the architecture in the error).
    pub fn validate(&self, field: &str) -> Result<(), EnvError> {
        if let Architecture::Mlp { hidden, .. } = self {
            if hidden.is_empty() || hidden.len() > MAX_HIDDEN_LAYERS {
                return Err(invalid(
                    format!("{field}.hidden"),
                    format!("{} hidden layers; an MLP has 1 to {MAX_HIDDEN_LAYERS}", hidden.len()),
                ));
            }
            for (i, &w) in hidden.iter().enumerate() {
                if w == 0 || w > MAX_HIDDEN_WIDTH {
                    return Err(invalid(
                        format!("{field}.hidden[{i}]"),
                        format!("width {w} is outside [1, {MAX_HIDDEN_WIDTH}]"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// `(out, in, has_bias)` of every layer, input side first.
    pub fn layers(&self, inputs: usize, outputs: usize) -> Vec<(usize, usize, bool)> {
        match self {
            Architecture::Linear => vec![(outputs, inputs, false)],
            Architecture::Mlp { hidden, .. } => {
                let mut sizes = vec![inputs];
                sizes.extend(hidden);
                sizes.push(outputs);
                sizes.windows(2).map(|w| (w[1], w[0], true)).collect()
            }
        }
    }

    /// Length of the flat parameter vector.
    pub fn param_count(&self, inputs: usize, outputs: usize) -> usize {
        self.layers(inputs, outputs).iter().map(|&(o, i, b)| o * i + if b { o } else { 0 }).sum()
    }

    /// The starting parameters. Linear: zeros (ARS's start). MLP: hidden
    /// weights normal with std `1/sqrt(fan_in)` from `seed`, biases zero and
    /// the output layer zero, so the starting policy's action is the middle of
    /// the bounds (with PMTG: the open-loop TG) as the linear policy's is.
    pub fn initial_params(&self, inputs: usize, outputs: usize, seed: u64) -> Vec<f64> {
        let layers = self.layers(inputs, outputs);
        let mut rng = Rng::new(seed);
        let mut p = Vec::with_capacity(self.param_count(inputs, outputs));
        for (k, &(o, i, bias)) in layers.iter().enumerate() {
            let last = k + 1 == layers.len();
            let scale = 1.0 / (i as f64).sqrt();
            for _ in 0..o * i {
                p.push(if last { 0.0 } else { rng.normal() * scale });
            }
            if bias {
                p.extend(std::iter::repeat_n(0.0, o));
            }
        }
        p
    }
}

/// What the policies of one ARS iteration share: the architecture, the
/// frozen normaliser and the output mapping.
#[derive(Debug, Clone, PartialEq)]
pub struct Frozen {
    /// The policy's shape.
    pub architecture: Architecture,
    /// Observation mean.
    pub mean: Vec<f64>,
    /// Observation std.
    pub std: Vec<f64>,
    /// Output mapping.
    pub output: Output,
}

/// A policy ready to act.
#[derive(Debug, Clone)]
pub struct Policy {
    architecture: Architecture,
    inputs: usize,
    params: Vec<f64>,
    mean: Vec<f64>,
    std: Vec<f64>,
    output: Output,
    low: Vec<f64>,
    high: Vec<f64>,
    layers: Vec<(usize, usize, bool)>,
    scratch: (Vec<f64>, Vec<f64>),
}

impl Policy {
    /// A policy of `frozen`'s shape with `params`, for `inputs` observations
    /// and `action`'s bounds. Every problem is an `InvalidArgument` naming
    /// the field under `field`: the parameter count, the normaliser's
    /// lengths, a NaN or infinite value, a std that is not positive.
    pub fn new(
        field: &str,
        frozen: Frozen,
        params: Vec<f64>,
        inputs: usize,
        action: &TensorSpec,
    ) -> Result<Self, EnvError> {
        let Frozen { architecture, mean, std, output } = frozen;
        architecture.validate(&format!("{field}.architecture"))?;
        let outputs = action.dim();
        let want = architecture.param_count(inputs, outputs);
        if params.len() != want {
            return Err(invalid(
                format!("{field}.params"),
                format!(
                    "{} values; a {architecture} policy for {inputs} observations and {outputs} actions has {want}",
                    params.len()
                ),
            ));
        }
        check_finite(&format!("{field}.params"), &params)?;
        check_normaliser(field, &mean, &std, inputs)?;
        let layers = architecture.layers(inputs, outputs);
        let widest = layers.iter().map(|l| l.0.max(l.1)).max().unwrap_or(0);
        Ok(Self {
            architecture,
            inputs,
            params,
            mean,
            std,
            output,
            low: action.low.iter().map(|&v| f64::from(v)).collect(),
            high: action.high.iter().map(|&v| f64::from(v)).collect(),
            layers,
            scratch: (vec![0.0; widest], vec![0.0; widest]),
        })
    }

    /// The architecture.
    pub fn architecture(&self) -> &Architecture {
        &self.architecture
    }

    /// The action for `obs`, inside the bounds.
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        let n = self.inputs;
        match &self.architecture {
            Architecture::Linear => {
                for (j, slot) in out.iter_mut().enumerate() {
                    let row = &self.params[j * n..(j + 1) * n];
                    // This exact expression order keeps the committed linear
                    // policies' trajectories bit for bit.
                    let z: f64 = row
                        .iter()
                        .zip(obs)
                        .enumerate()
                        .map(|(i, (w, o))| w * (f64::from(*o) - self.mean[i]) / self.std[i])
                        .sum();
                    *slot = map_output(self.output, z, self.low[j], self.high[j]);
                }
            }
            Architecture::Mlp { activation, .. } => {
                let (x, y) = (&mut self.scratch.0, &mut self.scratch.1);
                for i in 0..n {
                    x[i] = (f64::from(obs[i]) - self.mean[i]) / self.std[i];
                }
                let mut at = 0;
                let last = self.layers.len() - 1;
                for (k, &(o, i, _)) in self.layers.iter().enumerate() {
                    let (w, rest) = self.params[at..].split_at(o * i);
                    let b = &rest[..o];
                    at += o * i + o;
                    for r in 0..o {
                        let z = w[r * i..(r + 1) * i].iter().zip(&x[..i]).map(|(a, b)| a * b).sum::<f64>() + b[r];
                        y[r] = if k == last { z } else { activation.apply(z) };
                    }
                    std::mem::swap(x, y);
                }
                for (j, slot) in out.iter_mut().enumerate() {
                    *slot = map_output(self.output, x[j], self.low[j], self.high[j]);
                }
            }
        }
    }
}

fn map_output(output: Output, z: f64, lo: f64, hi: f64) -> f32 {
    let a = match output {
        Output::Clip => z.clamp(lo, hi),
        Output::Tanh => lo + (z.tanh() + 1.0) / 2.0 * (hi - lo),
    };
    // Rounding to f32 can step just past a bound; keep it inside.
    (a as f32).clamp(lo as f32, hi as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec2() -> TensorSpec {
        TensorSpec::from_elements("a", &[("a0", -1.0, 1.0), ("a1", 0.0, 4.0)])
    }

    #[test]
    fn the_linear_policy_normalises_multiplies_and_clips() {
        let mk = |output| {
            let f = Frozen { architecture: Architecture::Linear, mean: vec![1.0, 0.0], std: vec![2.0, 1.0], output };
            Policy::new("p", f, vec![1.0, 0.0, 0.0, 10.0], 2, &spec2()).unwrap()
        };
        let mut p = mk(Output::Clip);
        let mut a = [0.0f32; 2];
        p.act(&[3.0, 0.2], &mut a);
        assert_eq!(a, [1.0, 2.0]); // (3-1)/2 = 1; 10 * 0.2 = 2
        p.act(&[-9.0, 9.0], &mut a);
        assert_eq!(a, [-1.0, 4.0]);
        mk(Output::Tanh).act(&[1.0, 0.0], &mut a);
        assert_eq!(a, [0.0, 2.0]); // tanh(0) maps to the middle
    }

    #[test]
    fn the_mlp_computes_its_layers_by_hand() {
        // 2 inputs -> 2 hidden (relu) -> 2 outputs.
        let arch: Architecture = "mlp:2:relu".parse().unwrap();
        assert_eq!(arch.param_count(2, 2), 2 * 2 + 2 + 2 * 2 + 2);
        #[rustfmt::skip]
        let params = vec![
            1.0, -1.0,  0.5, 0.5,   // W1
            0.0, -10.0,             // b1
            1.0, 0.0,   0.0, 1.0,   // W2
            0.25, 1.0,              // b2
        ];
        let f = Frozen { architecture: arch, mean: vec![0.0, 0.0], std: vec![1.0, 2.0], output: Output::Clip };
        let mut p = Policy::new("p", f, params, 2, &spec2()).unwrap();
        let mut a = [0.0f32; 2];
        // x = (0.5, 1.0); h = relu(0.5 - 1.0, 0.25 + 0.5 - 10) = (0, 0); y = (0.25, 1.0)
        p.act(&[0.5, 2.0], &mut a);
        assert_eq!(a, [0.25, 1.0]);
        // x = (-0.5, 0); h = relu(-0.5, -0.25 - 10) = (0, 0) -> same
        p.act(&[-0.5, 0.0], &mut a);
        assert_eq!(a, [0.25, 1.0]);
        // x = (2, -1); h = relu(3, 0.5 - 10) = (3, 0); y = (3.25 -> clipped 1, 1)
        p.act(&[2.0, -2.0], &mut a);
        assert_eq!(a, [1.0, 1.0]);
    }

    #[test]
    fn architectures_parse_print_and_refuse_bad_widths() {
        assert_eq!("linear".parse::<Architecture>().unwrap(), Architecture::Linear);
        let a: Architecture = "mlp:64,64".parse().unwrap();
        assert_eq!(a, Architecture::Mlp { hidden: vec![64, 64], activation: Activation::Tanh });
        assert_eq!(a.to_string(), "mlp:64,64:tanh");
        assert_eq!(a.to_string().parse::<Architecture>().unwrap(), a);
        for bad in ["mlp:", "mlp:0", "mlp:201", "mlp:8,x", "mlp:8:sigmoid", "mlp:1,1,1,1,1", "conv"] {
            assert!(bad.parse::<Architecture>().is_err(), "{bad} parsed");
        }
        let e = "mlp:201".parse::<Architecture>().unwrap_err();
        assert!(e.contains("hidden[0]") && e.contains("[1, 200]"), "{e}");
    }

    #[test]
    fn the_initial_mlp_acts_as_the_zero_policy_and_is_seeded() {
        let arch: Architecture = "mlp:8,8".parse().unwrap();
        let p0 = arch.initial_params(3, 2, 7);
        assert_eq!(p0, arch.initial_params(3, 2, 7));
        assert_ne!(p0, arch.initial_params(3, 2, 8));
        assert!(p0[..24].iter().any(|&v| v != 0.0));
        let f = Frozen { architecture: arch, mean: vec![0.0; 3], std: vec![1.0; 3], output: Output::Clip };
        let mut p = Policy::new("p", f, p0, 3, &spec2()).unwrap();
        let mut a = [9.0f32; 2];
        p.act(&[0.3, -1.0, 2.0], &mut a);
        assert_eq!(a, [0.0, 0.0]);
    }

    #[test]
    fn bad_policies_are_refused_naming_the_field() {
        let mk = |params: Vec<f64>, std: Vec<f64>| {
            let f = Frozen { architecture: Architecture::Linear, mean: vec![0.0; 2], std, output: Output::Clip };
            Policy::new("policy", f, params, 2, &spec2()).unwrap_err().to_string()
        };
        let e = mk(vec![0.0; 3], vec![1.0; 2]);
        assert!(e.starts_with("policy.params:") && e.contains("has 4"), "{e}");
        let e = mk(vec![0.0, f64::NAN, 0.0, 0.0], vec![1.0; 2]);
        assert!(e.starts_with("policy.params[1]:") && e.contains("not finite"), "{e}");
        let e = mk(vec![0.0; 4], vec![1.0, 0.0]);
        assert!(e.starts_with("policy.obs_std[1]:") && e.contains("positive"), "{e}");
        let e = mk(vec![0.0; 4], vec![1.0]);
        assert!(e.starts_with("policy.obs_std:") && e.contains("has 2"), "{e}");
    }
}
