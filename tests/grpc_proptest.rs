//! Property tests over the request messages: whatever a client sends, the
//! answer is OK or a precise client-error status (never INTERNAL or
//! UNKNOWN, never an empty message), the server stays up, and a canary
//! session stepped between the bad requests follows exactly the trajectory
//! it follows alone.

use std::collections::HashMap;

use pmtg_core::{AutoresetMode, Overrides, SeedSpec};
use pmtg_proto::client::{Client, RemoteSession};
use pmtg_proto::encode_f32;
use pmtg_proto::proto::{self, config_value::Kind};
use pmtg_server::Limits;
use pmtg_tests::TestServer;
use proptest::prelude::*;
use tonic::Code;

const KEYS: [&str; 12] = [
    "controller",
    "episode_steps",
    "period_steps",
    "max_step",
    "init_noise",
    "v_max",
    "gait",
    "physics_dt",
    "control_dt",
    "kd",
    "no_such_key",
    "",
];

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(-1e300),
        Just(1e300),
        Just(0.0),
        Just(-0.0),
        -10.0f64..10.0,
        any::<f64>(),
    ]
}

fn config_value() -> impl Strategy<Value = proto::ConfigValue> {
    prop_oneof![
        number().prop_map(Kind::Number),
        prop_oneof![Just(i64::MIN), Just(i64::MAX), Just(-1i64), Just(0i64), -5i64..1000].prop_map(Kind::Integer),
        prop_oneof![Just("pmtg".to_owned()), Just("walk".to_owned()), ".{0,12}"].prop_map(Kind::Text),
        any::<bool>().prop_map(Kind::Flag),
    ]
    .prop_map(|k| proto::ConfigValue { kind: Some(k) })
    .boxed()
    .prop_union(Just(proto::ConfigValue { kind: None }).boxed())
}

fn env_id() -> impl Strategy<Value = String> {
    prop_oneof![Just("figure-eight".to_owned()), Just("minitaur".to_owned()), Just(String::new()), "[a-z-]{1,12}"]
}

#[derive(Debug, Clone)]
enum Call {
    Create(proto::CreateSessionRequest),
    Describe(proto::DescribeEnvRequest),
    /// `(which session: 0 = the target, 1 = empty id, 2 = random), actions)`.
    Step(u8, String, Vec<u8>),
    Reset(u8, String, Option<u64>, Vec<u64>, Vec<u8>, Vec<proto::EpisodeConfig>),
    Close(u8, String),
    /// `(which session, id, env_index)`.
    Snapshot(u8, String, u32),
    /// Snapshot bytes: random, or the target's snapshot with a byte flipped at
    /// `(position, bit)` (`None`: unflipped).
    Restore(Vec<u8>, Option<(usize, u8)>),
    /// StartEvaluation of an unknown or empty suite (a known one would hold
    /// a slot until the idle timeout).
    StartEval(String, String),
    /// EvaluationStep: `(which evaluation: 0 = the target's, 1 = empty id, 2 = random), action)`.
    EvalStep(u8, String, Vec<u8>),
    /// Render: `(which session, id, env_indices, width, height)`.
    Render(u8, String, Vec<u32>, u32, u32),
}

fn floats_as_bytes() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        // Whole float arrays of random length with special values.
        prop::collection::vec(number().prop_map(|v| v as f32), 0..40).prop_map(|v| encode_f32(&v)),
        // Right shape for a 2-env figure-eight, in bounds or not.
        prop::collection::vec(-2.0f32..2.0, 8..=8).prop_map(|v| encode_f32(&v)),
        // Raw bytes, not a multiple of 4.
        prop::collection::vec(any::<u8>(), 0..23),
    ]
}

fn call() -> impl Strategy<Value = Call> {
    let create = (
        env_id(),
        prop::collection::btree_map(prop::sample::select(KEYS.to_vec()), config_value(), 0..4),
        prop_oneof![Just(0u32), Just(1u32), Just(2u32), Just(9u32), Just(u32::MAX), any::<u32>()],
        prop::option::of(any::<u64>()),
        prop::collection::vec(any::<u64>(), 0..4),
        prop_oneof![Just(0i32), Just(1), Just(2), Just(3), Just(-1), Just(99)],
        prop_oneof![Just("1.0".to_owned()), Just("2.0".to_owned()), Just(String::new()), ".{0,6}"],
    )
        .prop_map(|(env_id, cfg, num_envs, seed, seeds, mode, version)| {
            Call::Create(proto::CreateSessionRequest {
                env_id,
                config: cfg.into_iter().map(|(k, v)| (k.to_owned(), v)).collect::<HashMap<_, _>>(),
                num_envs,
                seed,
                seeds,
                autoreset_mode: mode,
                client_protocol_version: version,
            })
        });
    let describe = (env_id(), prop::collection::btree_map(prop::sample::select(KEYS.to_vec()), config_value(), 0..4))
        .prop_map(|(env_id, cfg)| {
            Call::Describe(proto::DescribeEnvRequest {
                env_id,
                config: cfg.into_iter().map(|(k, v)| (k.to_owned(), v)).collect(),
            })
        });
    let which = 0u8..3;
    prop_oneof![
        create,
        describe,
        (which.clone(), ".{0,40}", floats_as_bytes()).prop_map(|(w, id, a)| Call::Step(w, id, a)),
        (
            which.clone(),
            ".{0,40}",
            prop::option::of(any::<u64>()),
            prop::collection::vec(any::<u64>(), 0..4),
            prop::collection::vec(any::<u8>(), 0..4),
            // Per-episode configs: none, or random keys (fixed, per-episode or
            // unknown) and values for 0-3 copies.
            prop::collection::vec(
                prop::collection::btree_map(prop::sample::select(KEYS.to_vec()), config_value(), 0..3),
                0..4
            )
        )
            .prop_map(|(w, id, s, ss, m, cfgs)| {
                let cfgs = cfgs
                    .into_iter()
                    .map(|c| proto::EpisodeConfig { config: c.into_iter().map(|(k, v)| (k.to_owned(), v)).collect() })
                    .collect();
                Call::Reset(w, id, s, ss, m, cfgs)
            }),
        (which.clone(), ".{0,40}").prop_map(|(w, id)| Call::Close(w, id)),
        (which, ".{0,40}", prop_oneof![Just(0u32), Just(1), Just(2), any::<u32>()])
            .prop_map(|(w, id, i)| Call::Snapshot(w, id, i)),
        (prop::collection::vec(any::<u8>(), 0..64), prop::option::of((any::<usize>(), 0u8..8)))
            .prop_map(|(b, f)| Call::Restore(b, f)),
        (prop_oneof![Just(String::new()), "[a-z-]{1,20}-v[0-9]"], ".{0,300}").prop_map(|(s, c)| Call::StartEval(s, c)),
        (0u8..3, ".{0,40}", floats_as_bytes()).prop_map(|(w, id, a)| Call::EvalStep(w, id, a)),
        {
            // Sizes around the bounds (16, 1920) and cheap valid ones.
            let side = || prop_oneof![Just(0u32), Just(15), Just(16), Just(1921), Just(u32::MAX), 16u32..120];
            let indices = prop::collection::vec(prop_oneof![Just(0u32), Just(1), Just(2), any::<u32>()], 0..4);
            (0u8..3, ".{0,40}", indices, side(), side()).prop_map(|(w, id, i, x, y)| Call::Render(w, id, i, x, y))
        },
    ]
}

fn id_for(which: u8, target: &str, random: String) -> String {
    match which {
        0 => target.to_owned(),
        1 => String::new(),
        _ => random,
    }
}

/// The codes a bad request may get; anything else is a server bug.
const CLIENT_ERRORS: [Code; 5] =
    [Code::InvalidArgument, Code::NotFound, Code::FailedPrecondition, Code::ResourceExhausted, Code::OutOfRange];

static OUTCOMES: std::sync::Mutex<Vec<Code>> = std::sync::Mutex::new(Vec::new());

fn check(r: Result<(), tonic::Status>) -> Result<(), TestCaseError> {
    OUTCOMES.lock().unwrap().push(r.as_ref().map_or_else(|s| s.code(), |_| Code::Ok));
    if let Err(s) = r {
        prop_assert!(CLIENT_ERRORS.contains(&s.code()), "unexpected status {s:?}");
        prop_assert!(!s.message().is_empty(), "status without a message: {s:?}");
    }
    Ok(())
}

struct World {
    rt: tokio::runtime::Runtime,
    _server: TestServer,
    client: Client,
    canary: RemoteSession,
    reference: Vec<Vec<f32>>,
    target_id: String,
    eval_id: String,
}

const CANARY_STEPS: usize = 64;

fn canary_action(k: usize) -> [f32; 4] {
    let a = (k as f32 * 0.37).sin();
    [a, -a, 0.6, 0.9]
}

fn world() -> World {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let (server, client, canary, reference, target_id, eval_id) = rt.block_on(async {
        let limits = Limits { max_sessions: 64, max_envs_per_session: 8, ..Limits::default() };
        let server = TestServer::start(limits).await;
        let client = server.client().await;
        let o = Overrides::new();
        let mut alone =
            client.create("figure-eight", &o, 1, &SeedSpec::Base(42), AutoresetMode::NextStep).await.unwrap();
        alone.reset(&SeedSpec::Continue, None).await.unwrap();
        let mut reference = Vec::new();
        for k in 0..CANARY_STEPS {
            reference.push(alone.step(&canary_action(k)).await.unwrap().observations);
        }
        alone.close().await.unwrap();
        let mut canary =
            client.create("figure-eight", &o, 1, &SeedSpec::Base(42), AutoresetMode::NextStep).await.unwrap();
        canary.reset(&SeedSpec::Continue, None).await.unwrap();
        let target = client.create("figure-eight", &o, 2, &SeedSpec::Base(1), AutoresetMode::NextStep).await.unwrap();
        let target_id = target.id().to_owned();
        let eval_id = client.start_evaluation("figure-eight-pmtg-v1", "proptest").await.unwrap().id;
        (server, client, canary, reference, target_id, eval_id)
    });
    World { rt, _server: server, client, canary, reference, target_id, eval_id }
}

#[test]
fn any_request_gets_ok_or_a_precise_client_error_and_harms_no_other_session() {
    let w = std::cell::RefCell::new(world());
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig { cases: 256, ..ProptestConfig::default() });
    let step_cell = std::cell::Cell::new(0usize);
    runner
        .run(&prop::collection::vec(call(), 1..8), |calls| {
            let mut guard = w.borrow_mut();
            let World { rt, client, canary, reference, target_id, eval_id, .. } = &mut *guard;
            let mut step = step_cell.get();
            rt.block_on(async {
                let mut raw = client.raw();
                for c in calls {
                    match c {
                        Call::Create(req) => {
                            let r = raw.create_session(req).await;
                            if let Ok(ok) = &r {
                                let id = ok.get_ref().session_id.clone();
                                raw.close_session(proto::CloseSessionRequest { session_id: id }).await.unwrap();
                            }
                            check(r.map(|_| ()))?;
                        }
                        Call::Describe(req) => check(raw.describe_env(req).await.map(|_| ()))?,
                        Call::Step(wh, id, actions) => {
                            let session_id = id_for(wh, target_id, id);
                            check(raw.step(proto::StepRequest { session_id, actions }).await.map(|_| ()))?;
                        }
                        Call::Reset(wh, id, seed, seeds, reset_mask, episode_configs) => {
                            let session_id = id_for(wh, target_id, id);
                            let req = proto::ResetRequest { session_id, seed, seeds, reset_mask, episode_configs };
                            check(raw.reset(req).await.map(|_| ()))?;
                        }
                        Call::Snapshot(wh, id, env_index) => {
                            let session_id = id_for(wh, target_id, id);
                            let r = raw.save_snapshot(proto::SaveSnapshotRequest { session_id, env_index }).await;
                            check(r.map(|_| ()))?;
                        }
                        Call::Restore(random, flip) => {
                            // The target's real snapshot, bit-flipped, or random bytes.
                            let mut snapshot = random;
                            if let Some((at, bit)) = flip {
                                // The target may not be reset yet: then random bytes it is.
                                let req = proto::SaveSnapshotRequest { session_id: target_id.clone(), env_index: 0 };
                                if let Ok(r) = raw.save_snapshot(req).await {
                                    snapshot = r.into_inner().snapshot;
                                    let i = at % snapshot.len();
                                    snapshot[i] ^= 1 << bit;
                                }
                            }
                            let r = raw
                                .restore_snapshot(proto::RestoreSnapshotRequest { snapshot, ..Default::default() })
                                .await;
                            if let Ok(ok) = &r {
                                let id =
                                    ok.get_ref().session.as_ref().map(|s| s.session_id.clone()).unwrap_or_default();
                                raw.close_session(proto::CloseSessionRequest { session_id: id }).await.unwrap();
                            }
                            check(r.map(|_| ()))?;
                        }
                        Call::StartEval(suite, client) => {
                            let req =
                                proto::StartEvaluationRequest { suite, client, client_protocol_version: String::new() };
                            check(raw.start_evaluation(req).await.map(|_| ()))?;
                        }
                        Call::EvalStep(wh, id, action) => {
                            let evaluation_id = id_for(wh, eval_id, id);
                            let req = proto::EvaluationStepRequest { evaluation_id, action };
                            check(raw.evaluation_step(req).await.map(|_| ()))?;
                        }
                        Call::Render(wh, id, env_indices, width, height) => {
                            let session_id = id_for(wh, target_id, id);
                            let req = proto::RenderRequest { session_id, env_indices, width, height };
                            check(raw.render(req).await.map(|_| ()))?;
                        }
                        Call::Close(wh, id) => {
                            // Never close the shared target: that would only test NOT_FOUND from then on.
                            let session_id = if wh == 0 { String::new() } else { id_for(wh, target_id, id) };
                            check(raw.close_session(proto::CloseSessionRequest { session_id }).await.map(|_| ()))?;
                        }
                    }
                }
                // The canary follows its solo trajectory, step for step.
                if step < CANARY_STEPS {
                    let out =
                        canary.step(&canary_action(step)).await.map_err(|e| TestCaseError::fail(e.to_string()))?;
                    prop_assert_eq!(&out.observations, &reference[step], "canary step {}", step);
                    step += 1;
                }
                Ok(())
            })?;
            step_cell.set(step);
            Ok(())
        })
        .unwrap();
    let step = step_cell.get();
    assert!(step >= 40, "the canary stepped {step} times");
    // The generator reaches both sides: accepted requests and each kind of refusal.
    let outcomes = OUTCOMES.lock().unwrap();
    let count = |c: Code| outcomes.iter().filter(|&&o| o == c).count();
    let seen: Vec<(Code, usize)> =
        [Code::Ok, Code::InvalidArgument, Code::NotFound].into_iter().map(|c| (c, count(c))).collect();
    eprintln!(
        "outcomes of {} requests: {seen:?}, resource exhausted {}",
        outcomes.len(),
        count(Code::ResourceExhausted)
    );
    assert!(seen.iter().all(|(_, n)| *n > 0), "{seen:?}");
}
