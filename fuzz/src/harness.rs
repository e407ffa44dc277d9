//! One fuzz input through request decoding and validation, without a
//! network: the first byte picks the message (create, describe, step,
//! reset, run-episodes, restore-snapshot, evaluation start and step), the rest is its protobuf encoding. Whatever the bytes, decoding
//! and the domain either accept the request or refuse it with a client-error
//! status; a panic, an INTERNAL or UNKNOWN status, an empty message or a
//! non-finite number in an accepted answer is a bug (the function panics).
//! Decoding is the service's own path (`pmtg_proto::codec::decode_create`,
//! `decode_reset`, `decode_actions`, `policy_from_proto`), and a refusal is classified by the
//! server's own status mapping for domain errors (`pmtg_proto::status`), so
//! the fuzzer tests what the server runs without linking the server.
//!
//! One source file, compiled twice: as a module of the cargo-fuzz target
//! (`fuzz/fuzz_targets/requests.rs`) and of the stable smoke test
//! `tests/fuzz_smoke.rs` (`cargo test -p pmtg-tests --test fuzz_smoke`).

use pmtg_core::{AutoresetMode, EnvError, SeedSpec, Session};
use prost::Message;

use pmtg_proto::codec::{
    decode_action, decode_actions, decode_create, decode_reset, overrides_from_proto, policy_from_proto,
};
use pmtg_proto::proto;
use pmtg_proto::status::{code_of, is_client_error};

fn refused(e: EnvError) {
    let code = code_of(&e);
    assert!(is_client_error(code), "a client error must not be {code:?}: {e}");
    assert!(!e.to_string().is_empty(), "an error without a message");
}

fn finite(v: &[f32]) {
    assert!(v.iter().all(|x| x.is_finite()), "non-finite value in an accepted answer");
}

/// A two-copy figure-eight session, reset, for step and reset inputs.
fn session() -> Session {
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get("figure-eight").expect("hosted");
    let mut s = Session::new("fuzz", kind.as_ref(), &Default::default(), vec![1, 2], AutoresetMode::NextStep)
        .expect("default session");
    s.reset(&SeedSpec::Continue, None).expect("reset");
    s
}

/// Runs one input; panics on a bug.
pub fn one_input(data: &[u8]) {
    let Some((&which, body)) = data.split_first() else { return };
    match which % 7 {
        0 => {
            let Ok(req) = proto::CreateSessionRequest::decode(body) else { return };
            let req = match decode_create(req) {
                Ok(r) => r,
                Err(e) => return refused(e),
            };
            let catalog = pmtg_envs::catalog();
            let kind = match catalog.get(&req.env_id) {
                Ok(k) => k.clone(),
                Err(e) => return refused(e),
            };
            let overrides = req.overrides;
            // Bounded like a server with max_envs_per_session = 4; seeds as the registry resolves them.
            let n = req.num_envs.min(4);
            let seeds = match req.seeds.per_env("seeds", n) {
                Ok(s) => s.unwrap_or_else(|| (0..n as u64).collect()),
                Err(e) => return refused(e),
            };
            match Session::new("fuzz", kind.as_ref(), &overrides, seeds, AutoresetMode::NextStep) {
                Ok(mut s) => {
                    let out = s.reset(&SeedSpec::Continue, None).expect("a created session resets");
                    finite(&out.observations);
                    finite(&out.infos);
                }
                Err(e) => refused(e),
            }
        }
        1 => {
            let Ok(req) = proto::DescribeEnvRequest::decode(body) else { return };
            let overrides = match overrides_from_proto(req.config) {
                Ok(o) => o,
                Err(e) => return refused(e),
            };
            let catalog = pmtg_envs::catalog();
            match catalog.get(&req.env_id) {
                Ok(kind) => {
                    if let Err(e) = pmtg_core::env::describe(kind.as_ref(), &overrides) {
                        refused(e);
                    }
                }
                Err(e) => refused(e),
            }
        }
        2 => {
            let Ok(req) = proto::StepRequest::decode(body) else { return };
            let mut s = session();
            let actions = match decode_actions(&req.actions, &s) {
                Ok(a) => a,
                Err(e) => return refused(e),
            };
            match s.step(&actions) {
                Ok(out) => {
                    finite(&out.observations);
                    finite(&out.rewards);
                    finite(&out.infos);
                }
                Err(e) => refused(e),
            }
        }
        6 => {
            // An evaluation: the suite looked up as StartEvaluation does, then
            // one EvaluationStep's action decoded and stepped.
            let Ok(req) = proto::EvaluationStepRequest::decode(body) else { return };
            let suites = pmtg_envs::suites::suites();
            let id = if req.evaluation_id.is_empty() { "figure-eight-pmtg-v1" } else { req.evaluation_id.as_str() };
            let suite = match suites.get(id) {
                Ok(s) => s,
                Err(e) => return refused(e),
            };
            let catalog = pmtg_envs::catalog();
            let kind = catalog.get(&suite.env_id).expect("suites are checked against the catalog");
            let (mut e, obs) = pmtg_core::eval::Evaluation::start("fuzz", suite.clone(), kind.as_ref()).expect("start");
            finite(&obs);
            let action = match decode_action(&req.action, e.spec().action.dim()) {
                Ok(a) => a,
                Err(err) => return refused(err),
            };
            match e.step(&action) {
                Ok(out) => finite(&out.observation),
                Err(err) => refused(err),
            }
        }
        5 => {
            // RestoreSnapshot's bytes: a session or a snapshot error, never a
            // panic (the body may be anything, the hash included).
            let Ok(req) = proto::RestoreSnapshotRequest::decode(body) else { return };
            match Session::restore(|e| format!("{e}-fuzz"), &pmtg_envs::catalog(), &req.snapshot) {
                Ok((s, _)) => {
                    finite(&s.current().observations);
                    let _ = s.snapshot(0).expect("a restored session snapshots");
                }
                Err(e) => refused(e),
            }
        }
        4 => {
            // A RunEpisodes policy for the figure-eight's default spec (4
            // observations, 4 actions): decoded and built as the service does,
            // then it acts on a few observations (the episodes themselves are
            // the env's, fuzzed above).
            let Ok(req) = proto::RunEpisodesRequest::decode(body) else { return };
            let Some(policy) = req.policy else { return };
            let catalog = pmtg_envs::catalog();
            let kind = catalog.get("figure-eight").expect("hosted");
            let (_, spec) = pmtg_core::env::describe(kind.as_ref(), &Default::default()).expect("default spec");
            let (frozen, params) = match policy_from_proto(policy, 4, 4) {
                Ok(p) => p,
                Err(e) => return refused(e),
            };
            let mut p = match pmtg_core::policy::Policy::new("policy", frozen, params, 4, &spec.action) {
                Ok(p) => p,
                Err(e) => return refused(e),
            };
            let mut a = [0.0f32; 4];
            for obs in [[0.0f32; 4], [1.0, -1.0, 0.5, -0.5], [f32::MAX, f32::MIN, 1e-30, -1e30]] {
                p.act(&obs, &mut a);
                for (i, v) in a.iter().enumerate() {
                    assert!(
                        *v >= spec.action.low[i] && *v <= spec.action.high[i],
                        "action {i} = {v} outside the bounds"
                    );
                }
            }
        }
        _ => {
            let Ok(req) = proto::ResetRequest::decode(body) else { return };
            let mut s = session();
            let r = match decode_reset(req) {
                Ok(r) => r,
                Err(e) => return refused(e),
            };
            match s.reset_with_configs(&r.seeds, r.mask.as_deref(), &r.episode_configs) {
                Ok(out) => finite(&out.observations),
                Err(e) => refused(e),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pmtg_core::rng::Rng;

    /// A stable-toolchain smoke run of the fuzz entry point: valid requests
    /// with random fields, then random bytes, then bit flips of valid ones.
    #[test]
    fn seeded_inputs_never_break_validation() {
        let mut rng = Rng::new(9);
        let mut valid = Vec::new();
        for env_id in ["figure-eight", "minitaur", "nope"] {
            let mut req = proto::CreateSessionRequest { env_id: env_id.into(), num_envs: 2, ..Default::default() };
            req.config.insert(
                "episode_steps".into(),
                proto::ConfigValue { kind: Some(proto::config_value::Kind::Integer(-3)) },
            );
            valid.push([vec![0u8], req.encode_to_vec()].concat());
        }
        let step = proto::StepRequest { session_id: "x".into(), actions: pmtg_proto::encode_f32(&[0.5; 8]) };
        valid.push([vec![2u8], step.encode_to_vec()].concat());
        let reset = proto::ResetRequest {
            session_id: "x".into(),
            seed: Some(3),
            seeds: vec![],
            reset_mask: vec![1, 0],
            ..Default::default()
        };
        valid.push([vec![3u8], reset.encode_to_vec()].concat());
        // With per-episode configs: a per-episode key, a fixed one, an out-of-range value.
        let value = |v: f64| proto::ConfigValue { kind: Some(proto::config_value::Kind::Number(v)) };
        let reset = proto::ResetRequest {
            session_id: "x".into(),
            episode_configs: vec![
                proto::EpisodeConfig { config: [("init_noise".to_owned(), value(0.1))].into() },
                proto::EpisodeConfig { config: [("max_step".to_owned(), value(9.0))].into() },
            ],
            ..Default::default()
        };
        valid.push([vec![3u8], reset.encode_to_vec()].concat());
        let policy = proto::Policy {
            kind: Some(proto::policy::Kind::Linear(proto::LinearPolicy { weights: vec![0.25; 16] })),
            obs_mean: vec![0.0; 4],
            obs_std: vec![1.0; 4],
            output: proto::PolicyOutput::Tanh as i32,
        };
        let run = proto::RunEpisodesRequest { policy: Some(policy), seeds: vec![1], ..Default::default() };
        valid.push([vec![4u8], run.encode_to_vec()].concat());
        // A real snapshot (a figure-eight after a few steps), to flip bits of.
        let mut s = session();
        s.step(&[0.1; 8]).expect("step");
        let snap =
            proto::RestoreSnapshotRequest { snapshot: s.snapshot(1).expect("snapshot").bytes, ..Default::default() };
        valid.push([vec![5u8], snap.encode_to_vec()].concat());
        let eval =
            proto::EvaluationStepRequest { evaluation_id: String::new(), action: pmtg_proto::encode_f32(&[0.5; 4]) };
        valid.push([vec![6u8], eval.encode_to_vec()].concat());
        for v in &valid {
            one_input(v);
        }
        for _ in 0..300 {
            let len = (rng.range(0.0, 64.0)) as usize;
            let bytes: Vec<u8> = (0..len).map(|_| rng.range(0.0, 256.0) as u8).collect();
            one_input(&bytes);
            let mut flipped = valid[(rng.range(0.0, valid.len() as f64)) as usize].clone();
            let last = flipped.len() - 1;
            let i = ((rng.range(1.0, flipped.len() as f64)) as usize).min(last);
            flipped[i] ^= 1 << (rng.range(0.0, 8.0) as u32);
            one_input(&flipped);
        }
    }
}
