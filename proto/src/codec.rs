//! Conversions between `pmtg.v1` messages and the domain types of
//! `pmtg-core`, shared by the server and every client (the server's mapping
//! of errors to statuses is `pmtg-server`'s `error.rs`).

use std::collections::{BTreeMap, HashMap};

use pmtg_core::config::KeyKind;
use pmtg_core::policy::{Activation, Architecture, Frozen, Output, check_finite, check_normaliser};
use pmtg_core::stats::RunningStats;
use pmtg_core::{AutoresetMode, ConfigKey, EnvError, EnvSpec, Overrides, SeedSpec, TensorSpec, Value};

use crate::proto;

/// Packs f32 values as little-endian bytes.
pub fn encode_f32(values: &[f32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(values.len() * 4);
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Unpacks little-endian f32 values; `None` when the length is not a multiple of 4.
pub fn decode_f32(bytes: &[u8]) -> Option<Vec<f32>> {
    if !bytes.len().is_multiple_of(4) {
        return None;
    }
    Some(bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
}

pub fn value_to_proto(v: &Value) -> proto::ConfigValue {
    use proto::config_value::Kind;
    let kind = match v {
        Value::Number(x) => Kind::Number(*x),
        Value::Integer(x) => Kind::Integer(*x),
        Value::Text(x) => Kind::Text(x.clone()),
        Value::Flag(x) => Kind::Flag(*x),
    };
    proto::ConfigValue { kind: Some(kind) }
}

pub fn config_to_proto(values: &BTreeMap<String, Value>) -> HashMap<String, proto::ConfigValue> {
    values.iter().map(|(k, v)| (k.clone(), value_to_proto(v))).collect()
}

pub fn overrides_from_proto(config: HashMap<String, proto::ConfigValue>) -> Result<Overrides, EnvError> {
    use proto::config_value::Kind;
    config
        .into_iter()
        .map(|(key, v)| {
            let value = match v.kind {
                Some(Kind::Number(x)) => Value::Number(x),
                Some(Kind::Integer(x)) => Value::Integer(x),
                Some(Kind::Text(x)) => Value::Text(x),
                Some(Kind::Flag(x)) => Value::Flag(x),
                None => {
                    return Err(EnvError::ConfigType { key, expected: "a value", got: "an empty ConfigValue".into() });
                }
            };
            Ok((key, value))
        })
        .collect()
}

pub fn tensor_to_proto(t: &TensorSpec) -> proto::TensorSpec {
    proto::TensorSpec {
        name: t.name.clone(),
        shape: vec![t.dim() as u32],
        dtype: proto::DataType::Float32 as i32,
        low: t.low.clone(),
        high: t.high.clone(),
        element_names: t.element_names.clone(),
    }
}

pub fn spec_to_proto(s: &EnvSpec) -> proto::EnvSpec {
    proto::EnvSpec {
        observation: Some(tensor_to_proto(&s.observation)),
        action: Some(tensor_to_proto(&s.action)),
        info_keys: s.info_keys.clone(),
        max_episode_steps: s.max_episode_steps,
        control_dt: s.control_dt,
    }
}

pub fn key_to_proto(k: &ConfigKey) -> proto::ConfigKeySpec {
    let (ty, min, max, choices) = match &k.kind {
        KeyKind::Number { min, max, .. } => (proto::ConfigType::Number, Some(*min), Some(*max), vec![]),
        KeyKind::Integer { min, max, .. } => (proto::ConfigType::Integer, Some(*min as f64), Some(*max as f64), vec![]),
        KeyKind::Choice { choices, .. } => {
            (proto::ConfigType::Choice, None, None, choices.iter().map(|c| (*c).to_owned()).collect())
        }
        KeyKind::Flag { .. } => (proto::ConfigType::Bool, None, None, vec![]),
    };
    proto::ConfigKeySpec {
        name: k.name.to_owned(),
        description: k.description.to_owned(),
        r#type: ty as i32,
        default_value: Some(value_to_proto(&k.default_value())),
        min,
        max,
        choices,
        per_episode: k.per_episode,
    }
}

pub fn autoreset_from_proto(v: i32) -> Result<AutoresetMode, EnvError> {
    match proto::AutoresetMode::try_from(v) {
        Ok(proto::AutoresetMode::Unspecified | proto::AutoresetMode::NextStep) => Ok(AutoresetMode::NextStep),
        Ok(proto::AutoresetMode::SameStep) => Ok(AutoresetMode::SameStep),
        Ok(proto::AutoresetMode::Disabled) => Ok(AutoresetMode::Disabled),
        Err(_) => Err(EnvError::InvalidArgument {
            field: "autoreset_mode".into(),
            reason: format!("unknown value {v}; expected 0..=3 (UNSPECIFIED, NEXT_STEP, SAME_STEP, DISABLED)"),
        }),
    }
}

pub fn autoreset_to_proto(m: AutoresetMode) -> proto::AutoresetMode {
    match m {
        AutoresetMode::NextStep => proto::AutoresetMode::NextStep,
        AutoresetMode::SameStep => proto::AutoresetMode::SameStep,
        AutoresetMode::Disabled => proto::AutoresetMode::Disabled,
    }
}

/// Domain specs from a proto spec (used by the clients).
pub fn spec_from_proto(s: &proto::EnvSpec) -> Option<EnvSpec> {
    let t = |t: &proto::TensorSpec| TensorSpec {
        name: t.name.clone(),
        low: t.low.clone(),
        high: t.high.clone(),
        element_names: t.element_names.clone(),
    };
    Some(EnvSpec {
        observation: t(s.observation.as_ref()?),
        action: t(s.action.as_ref()?),
        info_keys: s.info_keys.clone(),
        max_episode_steps: s.max_episode_steps,
        control_dt: s.control_dt,
    })
}

/// The seed fields of a create or reset request (`seed`, `seeds`) from a
/// [`SeedSpec`]; [`seed_spec`] is the inverse.
pub fn seed_fields(seeds: &SeedSpec) -> (Option<u64>, Vec<u64>) {
    match seeds {
        SeedSpec::Continue => (None, vec![]),
        SeedSpec::Base(s) => (Some(*s), vec![]),
        SeedSpec::Each(v) => (None, v.clone()),
    }
}

/// A [`SeedSpec`] from a request's `seed` and `seeds`: at most one may be set.
pub fn seed_spec(seed: Option<u64>, seeds: Vec<u64>) -> Result<SeedSpec, EnvError> {
    match (seed, seeds.is_empty()) {
        (Some(_), false) => Err(EnvError::InvalidArgument {
            field: "seed".into(),
            reason: "seed and seeds are mutually exclusive; set one".into(),
        }),
        (Some(s), true) => Ok(SeedSpec::Base(s)),
        (None, false) => Ok(SeedSpec::Each(seeds)),
        (None, true) => Ok(SeedSpec::Continue),
    }
}

/// A decoded `CreateSessionRequest`: every field checked that can be checked
/// without the catalog (the env id and the config's keys are the domain's).
#[derive(Debug, Clone, PartialEq)]
pub struct CreateRequest {
    /// Environment id.
    pub env_id: String,
    /// Config overrides.
    pub overrides: Overrides,
    /// Batch size, at least 1 (0 on the wire means 1).
    pub num_envs: usize,
    /// Seeds.
    pub seeds: SeedSpec,
    /// Autoreset mode.
    pub mode: AutoresetMode,
    /// The client's protocol version ("" when it sent none).
    pub client_protocol_version: String,
}

/// Decodes a create request.
pub fn decode_create(req: proto::CreateSessionRequest) -> Result<CreateRequest, EnvError> {
    Ok(CreateRequest {
        overrides: overrides_from_proto(req.config)?,
        num_envs: req.num_envs.max(1) as usize,
        seeds: seed_spec(req.seed, req.seeds)?,
        mode: autoreset_from_proto(req.autoreset_mode)?,
        env_id: req.env_id,
        client_protocol_version: req.client_protocol_version,
    })
}

/// A decoded `ResetRequest`.
#[derive(Debug, Clone, PartialEq)]
pub struct ResetRequest {
    /// Session id.
    pub session_id: String,
    /// Seeds.
    pub seeds: SeedSpec,
    /// Which envs to reset (`None`: all).
    pub mask: Option<Vec<bool>>,
    /// Per-copy episode configs (empty: keep every copy's).
    pub episode_configs: Vec<Overrides>,
}

/// Decodes a reset request.
pub fn decode_reset(req: proto::ResetRequest) -> Result<ResetRequest, EnvError> {
    let mask = (!req.reset_mask.is_empty()).then(|| req.reset_mask.iter().map(|&b| b != 0).collect());
    let episode_configs = req
        .episode_configs
        .into_iter()
        .enumerate()
        .map(|(index, c)| {
            overrides_from_proto(c.config).map_err(|e| EnvError::EpisodeConfig { index, source: Box::new(e) })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(ResetRequest { session_id: req.session_id, seeds: seed_spec(req.seed, req.seeds)?, mask, episode_configs })
}

/// The `episode_configs` field of a reset request.
pub fn episode_configs_to_proto(configs: &[Overrides]) -> Vec<proto::EpisodeConfig> {
    configs.iter().map(|o| proto::EpisodeConfig { config: config_to_proto(o) }).collect()
}

/// A step request's actions for `session`: INVALID_ARGUMENT naming the field
/// and the expected size when the bytes are not a whole float32 array.
pub fn decode_actions(bytes: &[u8], session: &pmtg_core::Session) -> Result<Vec<f32>, EnvError> {
    decode_f32(bytes).ok_or_else(|| session.action_shape_error(bytes.len()))
}

/// A policy as a `pmtg.v1.Policy` message: `frozen`'s shape and normaliser,
/// `params` in `pmtg_core::policy`'s flat layout for `inputs` observations
/// and `outputs` actions.
pub fn policy_to_proto(frozen: &Frozen, params: &[f64], inputs: usize, outputs: usize) -> proto::Policy {
    use proto::policy::Kind;
    let kind = match &frozen.architecture {
        Architecture::Linear => Kind::Linear(proto::LinearPolicy { weights: params.to_vec() }),
        Architecture::Mlp { hidden, activation } => {
            let mut at = 0;
            let mut layers = Vec::new();
            for (o, i, _) in frozen.architecture.layers(inputs, outputs) {
                let weights = params[at..at + o * i].to_vec();
                let bias = params[at + o * i..at + o * i + o].to_vec();
                at += o * i + o;
                layers.push(proto::MlpLayer { weights, bias });
            }
            let activation = match activation {
                Activation::Tanh => proto::Activation::Tanh,
                Activation::Relu => proto::Activation::Relu,
            };
            Kind::Mlp(proto::MlpPolicy {
                hidden: hidden.iter().map(|&w| w as u32).collect(),
                activation: activation as i32,
                layers,
            })
        }
    };
    let output = match frozen.output {
        Output::Clip => proto::PolicyOutput::Clip,
        Output::Tanh => proto::PolicyOutput::Tanh,
    };
    proto::Policy {
        kind: Some(kind),
        obs_mean: frozen.mean.clone(),
        obs_std: frozen.std.clone(),
        output: output as i32,
    }
}

fn bad(field: impl Into<String>, reason: impl Into<String>) -> EnvError {
    EnvError::InvalidArgument { field: field.into(), reason: reason.into() }
}

/// Decodes a `pmtg.v1.Policy` for an env with `inputs` observations and
/// `outputs` actions: its shape, normaliser and flat parameters. Every
/// mismatch is INVALID_ARGUMENT naming the message's field (`policy.linear.weights`,
/// `policy.mlp.layers[1].bias`, `policy.obs_std[3]`) and the size it needs.
pub fn policy_from_proto(p: proto::Policy, inputs: usize, outputs: usize) -> Result<(Frozen, Vec<f64>), EnvError> {
    use proto::policy::Kind;
    let output = match proto::PolicyOutput::try_from(p.output) {
        Ok(proto::PolicyOutput::Unspecified | proto::PolicyOutput::Clip) => Output::Clip,
        Ok(proto::PolicyOutput::Tanh) => Output::Tanh,
        Err(_) => return Err(bad("policy.output", format!("{} is not a PolicyOutput", p.output))),
    };
    let (architecture, params) = match p.kind {
        None => return Err(bad("policy.kind", "set linear or mlp")),
        Some(Kind::Linear(l)) => {
            if l.weights.len() != inputs * outputs {
                return Err(bad(
                    "policy.linear.weights",
                    format!(
                        "{} values; the env needs [{outputs}, {inputs}] = {} (action_dim x obs_dim)",
                        l.weights.len(),
                        inputs * outputs
                    ),
                ));
            }
            check_finite("policy.linear.weights", &l.weights)?;
            (Architecture::Linear, l.weights)
        }
        Some(Kind::Mlp(m)) => {
            let activation = match proto::Activation::try_from(m.activation) {
                Ok(proto::Activation::Tanh) => Activation::Tanh,
                Ok(proto::Activation::Relu) => Activation::Relu,
                _ => return Err(bad("policy.mlp.activation", format!("{} is not TANH or RELU", m.activation))),
            };
            let arch = Architecture::Mlp { hidden: m.hidden.iter().map(|&w| w as usize).collect(), activation };
            arch.validate("policy.mlp")?;
            let shapes = arch.layers(inputs, outputs);
            if m.layers.len() != shapes.len() {
                return Err(bad(
                    "policy.mlp.layers",
                    format!("{} layers; {} hidden layers need {}", m.layers.len(), m.hidden.len(), shapes.len()),
                ));
            }
            let mut params = Vec::with_capacity(arch.param_count(inputs, outputs));
            for (k, (l, (o, i, _))) in m.layers.into_iter().zip(shapes).enumerate() {
                if l.weights.len() != o * i {
                    return Err(bad(
                        format!("policy.mlp.layers[{k}].weights"),
                        format!("{} values; the layer needs [{o}, {i}] = {}", l.weights.len(), o * i),
                    ));
                }
                if l.bias.len() != o {
                    return Err(bad(
                        format!("policy.mlp.layers[{k}].bias"),
                        format!("{} values; the layer needs {o}", l.bias.len()),
                    ));
                }
                check_finite(&format!("policy.mlp.layers[{k}].weights"), &l.weights)?;
                check_finite(&format!("policy.mlp.layers[{k}].bias"), &l.bias)?;
                params.extend(l.weights);
                params.extend(l.bias);
            }
            (arch, params)
        }
    };
    check_normaliser("policy", &p.obs_mean, &p.obs_std, inputs)?;
    Ok((Frozen { architecture, mean: p.obs_mean, std: p.obs_std, output }, params))
}

/// An `EpisodeResult` for episode `index` (seed `seed`) of a RunEpisodes
/// call on an env with `spec`; its info rows go along with `send_infos`.
pub fn episode_to_proto(
    index: usize,
    seed: u64,
    r: &pmtg_core::rollout::PolicyEpisode,
    spec: &EnvSpec,
    send_infos: bool,
) -> proto::EpisodeResult {
    let rows = r.episode.infos.as_deref().unwrap_or(&[]);
    let (obs_sum, obs_sum_sq) = r.stats.sums();
    proto::EpisodeResult {
        index: index as u32,
        seed,
        episode_return: r.episode.ret,
        steps: r.episode.steps as u32,
        fell: r.episode.terminated,
        mean_speed_error: pmtg_core::rollout::mean_abs_speed_error(&spec.info_keys, rows),
        obs_count: r.stats.count as u64,
        obs_sum,
        obs_sum_sq,
        obs_mean: r.stats.mean.clone(),
        obs_m2: r.stats.m2.clone(),
        infos: if send_infos { encode_f32(&rows.concat()) } else { Vec::new() },
    }
}

/// The running statistics an `EpisodeResult` carries (Welford's mean and
/// m2; the sums are for clients that want those).
pub fn stats_from_result(r: &proto::EpisodeResult) -> RunningStats {
    RunningStats { count: r.obs_count as f64, mean: r.obs_mean.clone(), m2: r.obs_m2.clone() }
}

/// An evaluation step's action: float32 `[action_dim]`, else the shape error.
pub fn decode_action(bytes: &[u8], action_dim: usize) -> Result<Vec<f32>, EnvError> {
    decode_f32(bytes).filter(|a| a.len() == action_dim).ok_or(EnvError::ActionShape {
        num_envs: 1,
        action_dim,
        expected_bytes: action_dim * 4,
        got_bytes: bytes.len(),
    })
}

/// A suite as `pmtg.v1.SuiteInfo` (its seeds stay on the server).
pub fn suite_to_proto(s: &pmtg_core::eval::SuiteDef) -> proto::SuiteInfo {
    proto::SuiteInfo {
        id: s.id(),
        name: s.name.clone(),
        version: s.version,
        description: s.description.clone(),
        env_id: s.env_id.clone(),
        config: config_to_proto(&s.config),
        episodes: s.seeds.len() as u32,
        metrics: s.metrics.iter().map(|m| m.name().to_owned()).collect(),
        speed_error_bar: s.speed_error_bar,
    }
}

/// A finished evaluation episode as `pmtg.v1.EpisodeMetrics`.
pub fn episode_metrics_to_proto(e: &pmtg_core::eval::EpisodeReport) -> proto::EpisodeMetrics {
    proto::EpisodeMetrics {
        index: e.index as u32,
        seed: e.seed,
        episode_return: e.ret,
        steps: e.steps as u32,
        fell: e.fell,
        mean_speed_error: e.mean_speed_error,
        distance: e.distance,
        mean_target_distance: e.mean_target_distance,
        success: e.success,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policies_round_trip_and_bad_ones_name_the_field() {
        for arch in ["linear", "mlp:5,3:relu", "mlp:4:tanh"] {
            let architecture: Architecture = arch.parse().unwrap();
            let n = architecture.param_count(3, 2);
            let params: Vec<f64> = (0..n).map(|k| k as f64 - 1.5).collect();
            let frozen = Frozen { architecture, mean: vec![0.1; 3], std: vec![2.0; 3], output: Output::Tanh };
            let p = policy_to_proto(&frozen, &params, 3, 2);
            assert_eq!(policy_from_proto(p, 3, 2).unwrap(), (frozen, params));
        }
        let linear = |w: Vec<f64>, std: Vec<f64>| proto::Policy {
            kind: Some(proto::policy::Kind::Linear(proto::LinearPolicy { weights: w })),
            obs_mean: vec![0.0; 2],
            obs_std: std,
            output: 0,
        };
        let err = |p| policy_from_proto(p, 2, 2).unwrap_err().to_string();
        assert!(
            err(linear(vec![0.0; 3], vec![1.0; 2]))
                .starts_with("policy.linear.weights: 3 values; the env needs [2, 2] = 4")
        );
        assert!(
            err(linear(vec![0.0, f64::INFINITY, 0.0, 0.0], vec![1.0; 2]))
                .starts_with("policy.linear.weights[1]: value inf")
        );
        assert!(err(linear(vec![0.0; 4], vec![1.0, 0.0])).starts_with("policy.obs_std[1]: value 0 must be positive"));
        assert!(err(linear(vec![0.0; 4], vec![1.0, f64::NAN])).starts_with("policy.obs_std[1]: value NaN"));
        assert!(err(proto::Policy { kind: None, ..linear(vec![], vec![]) }).starts_with("policy.kind"));
        let mlp = proto::Policy {
            kind: Some(proto::policy::Kind::Mlp(proto::MlpPolicy {
                hidden: vec![300],
                activation: proto::Activation::Tanh as i32,
                layers: vec![],
            })),
            ..linear(vec![], vec![1.0; 2])
        };
        assert!(err(mlp).starts_with("policy.mlp.hidden[0]: width 300 is outside [1, 200]"));
    }

    #[test]
    fn f32_round_trip_and_bad_length() {
        let v = [0.0f32, -1.5, f32::MAX, 1e-30];
        assert_eq!(decode_f32(&encode_f32(&v)).unwrap(), v);
        assert!(decode_f32(&[0, 1, 2]).is_none());
        assert_eq!(encode_f32(&[1.0]), 1.0f32.to_le_bytes());
    }

    #[test]
    fn seed_fields_and_seed_spec_are_inverse() {
        for spec in [SeedSpec::Continue, SeedSpec::Base(7), SeedSpec::Each(vec![1, 2, 3])] {
            let (seed, seeds) = seed_fields(&spec);
            assert_eq!(seed_spec(seed, seeds).unwrap(), spec);
        }
        let err = seed_spec(Some(1), vec![2]).unwrap_err().to_string();
        assert!(err.contains("seed") && err.contains("mutually exclusive"), "{err}");
    }
}
