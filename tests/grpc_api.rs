//! The gRPC API through the generated client against a server on
//! 127.0.0.1:0: discovery, every error status, isolation between sessions,
//! the Session stream, idle reaping, health and reflection.

use std::time::Duration;

use pmtg_core::{AutoresetMode, Overrides, SeedSpec, Value};
use pmtg_proto::client::create_request;
use pmtg_proto::proto;
use pmtg_proto::proto::session_request::Request as Rq;
use pmtg_proto::proto::session_response::Response as Rs;
use pmtg_server::Limits;
use pmtg_tests::TestServer;
use tonic::Code;

fn cfg(pairs: &[(&str, Value)]) -> Overrides {
    pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect()
}

fn assert_status(r: Result<impl std::fmt::Debug, tonic::Status>, code: Code, needles: &[&str]) {
    let e = r.expect_err("call should fail");
    assert_eq!(e.code(), code, "{e:?}");
    for n in needles {
        assert!(e.message().contains(n), "message {:?} lacks {n:?}", e.message());
    }
}

async fn server() -> TestServer {
    TestServer::start(Limits::default()).await
}

#[tokio::test]
async fn discovery_lists_envs_with_keys_and_specs() {
    let s = server().await;
    let mut raw = s.client().await.raw();
    let info = raw.get_server_info(proto::GetServerInfoRequest {}).await.unwrap().into_inner();
    assert_eq!(info.protocol_version, pmtg_proto::PROTOCOL_VERSION);
    let envs = raw.list_envs(proto::ListEnvsRequest {}).await.unwrap().into_inner().envs;
    let fe = envs.iter().find(|e| e.id == "figure-eight").expect("figure-eight listed");
    let controller = fe.config_keys.iter().find(|k| k.name == "controller").unwrap();
    assert_eq!(controller.choices, ["pmtg", "reactive", "reactive_time"]);
    let episode = fe.config_keys.iter().find(|k| k.name == "episode_steps").unwrap();
    assert_eq!((episode.min, episode.max), (Some(1.0), Some(1_000_000.0)));
    let spec = fe.default_spec.as_ref().unwrap();
    let obs = spec.observation.as_ref().unwrap();
    assert_eq!(obs.shape, [4]);
    assert_eq!(obs.element_names, ["x", "y", "tg_phase_sin", "tg_phase_cos"]);
    assert_eq!(spec.action.as_ref().unwrap().low, [-1.0, -1.0, -1.0, -1.0]);

    let mut config = std::collections::HashMap::new();
    config.insert(
        "controller".into(),
        proto::ConfigValue { kind: Some(proto::config_value::Kind::Text("reactive_time".into())) },
    );
    let d = raw
        .describe_env(proto::DescribeEnvRequest { env_id: "figure-eight".into(), config })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(d.spec.unwrap().observation.unwrap().element_names, ["x", "y", "time"]);
    assert_eq!(d.config.len(), 5, "defaults filled in");
    s.stop().await;
}

#[tokio::test]
async fn every_error_is_a_precise_status() {
    let s = server().await;
    let c = s.client().await;
    let none = Overrides::new();
    let mk = |o: Overrides| {
        let c = c.clone();
        async move { c.create("figure-eight", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await }
    };
    assert_status(
        c.create("no-such-env", &none, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await,
        Code::NotFound,
        &["no-such-env", "figure-eight"],
    );
    assert_status(
        mk(cfg(&[("colour", Value::Text("red".into()))])).await,
        Code::InvalidArgument,
        &["colour", "controller"],
    );
    assert_status(
        mk(cfg(&[("episode_steps", Value::Text("x".into()))])).await,
        Code::InvalidArgument,
        &["episode_steps", "integer"],
    );
    assert_status(
        mk(cfg(&[("episode_steps", Value::Integer(-5))])).await,
        Code::InvalidArgument,
        &["episode_steps", "-5", "[1, 1000000]"],
    );
    assert_status(
        mk(cfg(&[("controller", Value::Text("lqr".into()))])).await,
        Code::InvalidArgument,
        &["controller", "lqr", "reactive_time"],
    );
    assert_status(
        c.create("figure-eight", &none, 100_000, &SeedSpec::Continue, AutoresetMode::NextStep).await,
        Code::InvalidArgument,
        &["num_envs", "100000", "4096"],
    );
    assert_status(
        c.create("figure-eight", &none, 2, &SeedSpec::Each(vec![1, 2, 3]), AutoresetMode::NextStep).await,
        Code::InvalidArgument,
        &["3 seeds", "num_envs = 2"],
    );
    let mut raw = c.raw();
    let mut req = create_request("figure-eight", &none, 1, &SeedSpec::Continue, AutoresetMode::NextStep);
    req.client_protocol_version = "2.0".into();
    assert_status(raw.create_session(req).await, Code::FailedPrecondition, &["2.0", pmtg_proto::PROTOCOL_VERSION]);
    let mut req = create_request("figure-eight", &none, 1, &SeedSpec::Base(3), AutoresetMode::NextStep);
    req.seeds = vec![4];
    assert_status(raw.create_session(req).await, Code::InvalidArgument, &["mutually exclusive"]);
    let mut req = create_request("figure-eight", &none, 1, &SeedSpec::Continue, AutoresetMode::NextStep);
    req.autoreset_mode = 9;
    assert_status(raw.create_session(req).await, Code::InvalidArgument, &["autoreset_mode", "9"]);

    // Session-level errors.
    let mut batch = c.create("figure-eight", &none, 3, &SeedSpec::Base(1), AutoresetMode::NextStep).await.unwrap();
    assert_status(batch.step(&[0.0; 12]).await, Code::FailedPrecondition, &["before reset"]);
    batch.reset(&SeedSpec::Continue, None).await.unwrap();
    assert_status(batch.step(&[0.0; 8]).await, Code::InvalidArgument, &["[3, 4]", "48 bytes", "got 32 bytes"]);
    let mut raw_step = proto::StepRequest { session_id: batch.id().to_owned(), actions: vec![0; 47] };
    assert_status(raw.step(raw_step.clone()).await, Code::InvalidArgument, &["[3, 4]", "got 47 bytes"]);
    let mut a = vec![0.0f32; 12];
    a[5] = f32::NAN;
    assert_status(batch.step(&a).await, Code::InvalidArgument, &["actions[1][1]", "u_fb_y", "NaN"]);
    a[5] = f32::NEG_INFINITY;
    assert_status(batch.step(&a).await, Code::InvalidArgument, &["actions[1][1]", "-inf"]);
    a[5] = 0.0;
    a[11] = 1.25;
    assert_status(batch.step(&a).await, Code::InvalidArgument, &["actions[2][3]", "tg_amplitude_y", "1.25", "[-1, 1]"]);
    assert_status(
        batch.reset(&SeedSpec::Continue, Some(&[true, false])).await,
        Code::InvalidArgument,
        &["reset_mask", "2 entries", "num_envs = 3"],
    );
    raw_step.session_id = "figure-eight-0000000000000000".into();
    raw_step.actions = vec![0; 16];
    assert_status(raw.step(raw_step).await, Code::NotFound, &["figure-eight-0000000000000000"]);
    let id = batch.id().to_owned();
    let mut again = proto::CloseSessionRequest { session_id: id.clone() };
    raw.close_session(again.clone()).await.unwrap();
    assert_status(raw.close_session(again.clone()).await, Code::NotFound, &[id.as_str()]);
    again.session_id = String::new();
    assert_status(raw.close_session(again).await, Code::NotFound, &["session_id"]);
    assert_status(batch.step(&[0.0; 12]).await, Code::NotFound, &["no open session"]);
    s.stop().await;
}

#[tokio::test]
async fn session_limit_is_resource_exhausted_and_frees_on_close() {
    let s = TestServer::start(Limits { max_sessions: 2, ..Limits::default() }).await;
    let c = s.client().await;
    let o = Overrides::new();
    let a = c.create("figure-eight", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    let _b = c.create("figure-eight", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    assert_status(
        c.create("figure-eight", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await,
        Code::ResourceExhausted,
        &["max_sessions = 2"],
    );
    a.close().await.unwrap();
    c.create("figure-eight", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    s.stop().await;
}

/// A session whose client sends nothing but bad requests never disturbs another.
#[tokio::test]
async fn errors_in_one_session_do_not_touch_another() {
    let s = server().await;
    let c = s.client().await;
    let o = Overrides::new();
    let run = |noisy: bool| {
        let c = c.clone();
        let o = o.clone();
        async move {
            let mut good = c.create("figure-eight", &o, 1, &SeedSpec::Base(11), AutoresetMode::NextStep).await.unwrap();
            let mut bad = c.create("figure-eight", &o, 1, &SeedSpec::Base(11), AutoresetMode::NextStep).await.unwrap();
            let mut trace = good.reset(&SeedSpec::Continue, None).await.unwrap().observations;
            bad.reset(&SeedSpec::Continue, None).await.unwrap();
            for k in 0..50 {
                if noisy {
                    assert!(bad.step(&[f32::NAN, 0.0, 0.0, 0.0]).await.is_err());
                    assert!(bad.step(&[0.0; 3]).await.is_err());
                    assert!(bad.reset(&SeedSpec::Each(vec![1, 2]), None).await.is_err());
                }
                let a = (k as f32 * 0.1).sin();
                trace.extend(good.step(&[a, -a, 1.0, 1.0]).await.unwrap().observations);
            }
            trace
        }
    };
    let quiet = run(false).await;
    let noisy = run(true).await;
    assert_eq!(quiet, noisy);
    s.stop().await;
}

#[tokio::test]
async fn stream_sessions_answer_in_order_report_errors_and_close_with_the_stream() {
    let s = server().await;
    let c = s.client().await;
    let o = Overrides::new();
    // Reference trajectory by unary calls.
    let mut unary = c.create("figure-eight", &o, 2, &SeedSpec::Base(5), AutoresetMode::SameStep).await.unwrap();
    unary.reset(&SeedSpec::Continue, None).await.unwrap();
    let actions: Vec<Vec<f32>> = (0..20).map(|k| vec![0.01 * k as f32, 0.0, 1.0, -1.0, 0.0, 0.5, 0.2, 0.2]).collect();
    let mut want = Vec::new();
    for a in &actions {
        want.push(unary.step(a).await.unwrap().observations);
    }

    let mut st = c.stream().await.unwrap();
    let Rs::Create(created) = st
        .call(Rq::Create(create_request("figure-eight", &o, 2, &SeedSpec::Base(5), AutoresetMode::SameStep)))
        .await
        .unwrap()
    else {
        panic!("expected a create response")
    };
    let id = created.session_id.clone();
    assert_eq!(created.seeds, [5, 6]);
    // An error answer keeps the stream open.
    let err = st.call(Rq::Step(proto::StepRequest { session_id: id.clone(), actions: vec![] })).await.unwrap_err();
    assert_eq!(err.code(), Code::FailedPrecondition);
    st.call(Rq::Reset(proto::ResetRequest { session_id: id.clone(), ..Default::default() })).await.unwrap();
    for (a, w) in actions.iter().zip(&want) {
        let Rs::Step(r) = st
            .call(Rq::Step(proto::StepRequest { session_id: id.clone(), actions: pmtg_proto::encode_f32(a) }))
            .await
            .unwrap()
        else {
            panic!("expected a step response")
        };
        assert_eq!(pmtg_proto::decode_f32(&r.observations).unwrap(), *w);
    }
    // The session lives while the stream does and is closed with it.
    let mut raw = c.raw();
    let probe = proto::StepRequest { session_id: id.clone(), actions: pmtg_proto::encode_f32(&actions[0]) };
    raw.step(probe.clone()).await.unwrap();
    drop(st);
    let mut closed = false;
    for _ in 0..100 {
        if raw.step(probe.clone()).await.is_err_and(|e| e.code() == Code::NotFound) {
            closed = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(closed, "stream-bound session outlived its stream");
    s.stop().await;
}

#[tokio::test]
async fn idle_sessions_are_reaped() {
    let s = TestServer::start(Limits { idle_timeout: Duration::from_millis(200), ..Limits::default() }).await;
    let c = s.client().await;
    let o = Overrides::new();
    let mut busy = c.create("figure-eight", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    let mut idle = c.create("figure-eight", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    busy.reset(&SeedSpec::Continue, None).await.unwrap();
    idle.reset(&SeedSpec::Continue, None).await.unwrap();
    for _ in 0..15 {
        tokio::time::sleep(Duration::from_millis(50)).await;
        busy.step(&[0.0; 4]).await.unwrap();
    }
    assert_status(idle.step(&[0.0; 4]).await, Code::NotFound, &["reaped"]);
    s.stop().await;
}

#[tokio::test]
async fn many_clients_step_concurrently_and_stay_isolated() {
    let s = server().await;
    let c = s.client().await;
    let mut tasks = Vec::new();
    for i in 0..16u64 {
        let c = c.clone();
        tasks.push(tokio::spawn(async move {
            let mut sess = c
                .create("figure-eight", &Overrides::new(), 4, &SeedSpec::Base(i % 4), AutoresetMode::NextStep)
                .await
                .unwrap();
            let mut obs = sess.reset(&SeedSpec::Continue, None).await.unwrap().observations;
            for k in 0..200 {
                let a = vec![(k as f32 * 0.03).cos() * 0.5; 16];
                obs = sess.step(&a).await.unwrap().observations;
            }
            sess.close().await.unwrap();
            (i % 4, obs)
        }));
    }
    let mut by_seed = std::collections::BTreeMap::new();
    for t in tasks {
        let (seed, obs) = t.await.unwrap();
        let first = by_seed.entry(seed).or_insert_with(|| obs.clone());
        assert_eq!(*first, obs, "same seed and actions, different result under concurrency");
    }
    assert_eq!(by_seed.len(), 4);
    s.stop().await;
}

#[tokio::test]
async fn health_and_reflection_are_served() {
    let s = server().await;
    let channel =
        tonic::transport::Endpoint::from_shared(format!("http://{}", s.addr)).unwrap().connect().await.unwrap();
    let mut health = tonic_health::pb::health_client::HealthClient::new(channel.clone());
    let r = health
        .check(tonic_health::pb::HealthCheckRequest { service: "pmtg.v1.EnvService".into() })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(r.status, tonic_health::pb::health_check_response::ServingStatus::Serving as i32);

    use tonic_reflection::pb::v1::{
        ServerReflectionRequest, server_reflection_client::ServerReflectionClient,
        server_reflection_request::MessageRequest, server_reflection_response::MessageResponse,
    };
    let mut refl = ServerReflectionClient::new(channel);
    let req = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::ListServices(String::new())),
    };
    let mut resp = refl.server_reflection_info(tokio_stream::iter([req])).await.unwrap().into_inner();
    let msg = resp.message().await.unwrap().unwrap();
    let Some(MessageResponse::ListServicesResponse(list)) = msg.message_response else { panic!("{msg:?}") };
    let names: Vec<_> = list.service.iter().map(|s| s.name.as_str()).collect();
    assert!(names.contains(&"pmtg.v1.EnvService"), "{names:?}");
    s.stop().await;
}

/// An idle open stream must not hold shutdown hostage: the server ends it
/// with UNAVAILABLE and stops (TestServer::stop fails after 10 s otherwise).
#[tokio::test]
async fn shutdown_ends_idle_streams() {
    let s = server().await;
    let c = s.client().await;
    let mut st = c.stream().await.unwrap();
    let req = create_request("figure-eight", &Overrides::new(), 1, &SeedSpec::Base(0), AutoresetMode::NextStep);
    st.call(Rq::Create(req)).await.unwrap();
    s.stop().await;
    let after = st.call(Rq::Close(proto::CloseSessionRequest { session_id: "x".into() })).await.unwrap_err();
    assert_eq!(after.code(), Code::Unavailable, "{after:?}");
}

/// A batch large enough to run on the blocking pool gives the same results
/// as the in-process session.
#[tokio::test]
async fn blocking_pool_batches_match_in_process() {
    use pmtg_core::Session;
    let n = 64; // 64 x the 1 us hint > the 20 us inline budget
    let s = server().await;
    let c = s.client().await;
    let o = Overrides::new();
    let mut remote = c.create("figure-eight", &o, n, &SeedSpec::Base(3), AutoresetMode::SameStep).await.unwrap();
    let catalog = pmtg_envs::catalog();
    let seeds = (3..3 + n as u64).collect();
    let mut local =
        Session::new("l", catalog.get("figure-eight").unwrap().as_ref(), &o, seeds, AutoresetMode::SameStep).unwrap();
    assert!(local.step_cost_hint() > pmtg_server::INLINE_STEP_BUDGET);
    assert_eq!(remote.reset(&SeedSpec::Continue, None).await.unwrap(), local.reset(&SeedSpec::Continue, None).unwrap());
    for k in 0..600 {
        let a: Vec<f32> = (0..n * 4).map(|i| ((i + k) as f32 * 0.37).sin()).collect();
        assert_eq!(remote.step(&a).await.unwrap(), local.step(&a).unwrap(), "step {k}");
    }
    s.stop().await;
}

mod panicking {
    use pmtg_core::config::{Config, ConfigSchema};
    use pmtg_core::env::{Env, EnvKind, Transition};
    use pmtg_core::rng::Rng;
    use pmtg_core::{EnvError, EnvSpec, TensorSpec};

    /// An env whose step panics when its action is positive.
    #[derive(Debug)]
    pub struct Boom(EnvSpec);
    impl Env for Boom {
        fn spec(&self) -> &EnvSpec {
            &self.0
        }
        fn reset(&mut self, _: &mut Rng, obs: &mut [f32], _: &mut [f32]) {
            obs[0] = 0.0;
        }
        fn step(&mut self, a: &[f32], _: &mut Rng, obs: &mut [f32], _: &mut [f32]) -> Transition {
            assert!(a[0] <= 0.0, "boom: the test env panics on a positive action");
            obs[0] = a[0];
            Transition { reward: 0.0, terminated: false, truncated: false }
        }
        fn set_episode_config(&mut self, _: &Config) -> Result<(), EnvError> {
            Ok(())
        }
    }
    #[derive(Debug)]
    pub struct BoomKind(pub ConfigSchema);
    impl EnvKind for BoomKind {
        fn id(&self) -> &'static str {
            "boom"
        }
        fn description(&self) -> &'static str {
            "panics on purpose"
        }
        fn schema(&self) -> &ConfigSchema {
            &self.0
        }
        fn make(&self, _: &Config) -> Result<Box<dyn Env>, EnvError> {
            let t = TensorSpec::from_elements("x", &[("v", -1.0, 1.0)]);
            let spec = EnvSpec {
                observation: t.clone(),
                action: t,
                info_keys: vec![],
                max_episode_steps: 100,
                control_dt: 1.0,
            };
            Ok(Box::new(Boom(spec)))
        }
    }
}

/// A panic inside one env step is INTERNAL for that session only: the
/// session is closed, the server and every other session keep running.
#[tokio::test]
async fn a_panicking_step_is_internal_and_harms_no_one_else() {
    use std::sync::Arc;
    let mut kinds: Vec<Arc<dyn pmtg_core::EnvKind>> = pmtg_envs::catalog().kinds().to_vec();
    kinds.push(Arc::new(panicking::BoomKind(pmtg_core::ConfigSchema { env: "boom", keys: vec![] })));
    let config = pmtg_server::ServerConfig { catalog: pmtg_core::Catalog::new(kinds), ..Default::default() };
    let s = TestServer::start_with(config).await;
    let c = s.client().await;
    let o = Overrides::new();
    let mut other = c.create("figure-eight", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    other.reset(&SeedSpec::Continue, None).await.unwrap();
    let mut boom = c.create("boom", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    boom.reset(&SeedSpec::Continue, None).await.unwrap();
    boom.step(&[-0.5]).await.unwrap();
    assert_status(boom.step(&[0.5]).await, Code::Internal, &["panicked", "boom: the test env panics"]);
    assert_status(boom.step(&[-0.5]).await, Code::NotFound, &["no open session"]);
    other.step(&[0.0; 4]).await.unwrap();
    let mut again = c.create("boom", &o, 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    again.reset(&SeedSpec::Continue, None).await.unwrap();
    again.step(&[-1.0]).await.unwrap();
    s.stop().await;
}
