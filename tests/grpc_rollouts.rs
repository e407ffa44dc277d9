//! `RunEpisodes` (server-side rollouts) through the client against a server on
//! 127.0.0.1:0: the episodes equal the in-process ones bit for bit (linear and
//! MLP policies), bad requests get INVALID_ARGUMENT or RESOURCE_EXHAUSTED naming
//! the field and leave the server serving, and a cancelled call stops its episodes.

use std::time::{Duration, Instant};

use pmtg_core::policy::{Architecture, Frozen, Output, Policy};
use pmtg_core::rollout::run_policy_episode;
use pmtg_core::{Overrides, Value};
use pmtg_proto::codec::{decode_f32, policy_to_proto, stats_from_result};
use pmtg_proto::proto;
use pmtg_server::Limits;
use pmtg_tests::TestServer;
use tonic::Code;

fn cfg(pairs: &[(&str, Value)]) -> Overrides {
    pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect()
}

/// A policy of `arch` with deterministic, non-trivial parameters.
fn policy_for(arch: &str, inputs: usize, outputs: usize) -> (Frozen, Vec<f64>) {
    let architecture: Architecture = arch.parse().unwrap();
    let n = architecture.param_count(inputs, outputs);
    let params = (0..n).map(|k| ((k * 37 % 23) as f64 - 11.0) * 0.01).collect();
    let frozen = Frozen {
        architecture,
        mean: (0..inputs).map(|i| 0.01 * i as f64).collect(),
        std: vec![0.5; inputs],
        output: Output::Clip,
    };
    (frozen, params)
}

#[tokio::test]
async fn run_episodes_equals_the_in_process_rollout_bit_for_bit() {
    let s = TestServer::start(Limits::default()).await;
    let c = s.client().await;
    let catalog = pmtg_envs::catalog();
    for (env, overrides, arch) in [
        ("figure-eight", cfg(&[("episode_steps", Value::Integer(150))]), "linear"),
        ("minitaur", cfg(&[("episode_seconds", Value::Number(0.6))]), "mlp:8,4:relu"),
    ] {
        let kind = catalog.get(env).unwrap().clone();
        let (config, spec) = pmtg_core::env::describe(kind.as_ref(), &overrides).unwrap();
        let (inputs, outputs) = (spec.observation.dim(), spec.action.dim());
        let (frozen, params) = policy_for(arch, inputs, outputs);
        let seeds = [5u64, 6, 7];
        let message = policy_to_proto(&frozen, &params, inputs, outputs);
        let remote = c.run_episodes(env, &overrides, message, &seeds, true).await.unwrap();
        assert_eq!(remote.len(), 3);
        for (i, (r, &seed)) in remote.iter().zip(&seeds).enumerate() {
            let mut p = Policy::new("policy", frozen.clone(), params.clone(), inputs, &spec.action).unwrap();
            let local = run_policy_episode(kind.as_ref(), &config, &spec, seed, &mut p, true, &|| false).unwrap();
            assert_eq!((r.index as usize, r.seed), (i, seed));
            assert_eq!(r.episode_return.to_bits(), local.episode.ret.to_bits(), "{env} seed {seed}");
            assert_eq!((r.steps as usize, r.fell), (local.episode.steps, local.episode.terminated));
            assert_eq!(stats_from_result(r), local.stats);
            assert_eq!(r.obs_count, r.steps as u64, "one observation acted on per step");
            let (sum, sum_sq) = local.stats.sums();
            assert_eq!((&r.obs_sum, &r.obs_sum_sq), (&sum, &sum_sq));
            let rows = local.episode.infos.as_ref().unwrap();
            assert_eq!(decode_f32(&r.infos).unwrap(), rows.concat());
            let speed = pmtg_core::rollout::mean_abs_speed_error(&spec.info_keys, rows);
            assert_eq!(r.mean_speed_error, speed);
            assert_eq!(r.mean_speed_error.is_some(), env == "minitaur");
        }
        // Without record_infos the rows stay on the server; the rest is the same.
        let message = policy_to_proto(&frozen, &params, inputs, outputs);
        let lean = c.run_episodes(env, &overrides, message, &seeds[..1], false).await.unwrap();
        assert!(lean[0].infos.is_empty());
        assert_eq!(lean[0].episode_return, remote[0].episode_return);
        assert_eq!(lean[0].mean_speed_error, remote[0].mean_speed_error);
    }
}

#[tokio::test]
async fn bad_run_episodes_requests_name_the_field_and_leave_the_server_serving() {
    let limits = Limits { max_rollouts_per_call: 4, ..Limits::default() };
    let s = TestServer::start(limits).await;
    let c = s.client().await;
    let fe = cfg(&[("episode_steps", Value::Integer(20))]);
    let (frozen, params) = policy_for("linear", 4, 4);
    let good = || policy_to_proto(&frozen, &params, 4, 4);
    let call = |env: &str, policy: Option<proto::Policy>, seeds: Vec<u64>| {
        let mut raw = c.raw();
        let req = proto::RunEpisodesRequest {
            env_id: env.to_owned(),
            config: pmtg_proto::codec::config_to_proto(&fe),
            policy,
            seeds,
            record_infos: false,
        };
        async move {
            let mut stream = raw.run_episodes(req).await?.into_inner();
            let mut n = 0;
            while stream.message().await?.is_some() {
                n += 1;
            }
            Ok::<usize, tonic::Status>(n)
        }
    };
    let check = |r: Result<usize, tonic::Status>, code: Code, needles: &[&str]| {
        let e = r.expect_err("the call should fail");
        assert_eq!(e.code(), code, "{e:?}");
        for n in needles {
            assert!(e.message().contains(n), "{:?} lacks {n:?}", e.message());
        }
    };
    let mut short = good();
    if let Some(proto::policy::Kind::Linear(l)) = &mut short.kind {
        l.weights.pop();
    }
    check(
        call("figure-eight", Some(short), vec![1]).await,
        Code::InvalidArgument,
        &["policy.linear.weights", "15 values", "[4, 4] = 16"],
    );
    let mut nan = good();
    if let Some(proto::policy::Kind::Linear(l)) = &mut nan.kind {
        l.weights[2] = f64::NAN;
    }
    check(call("figure-eight", Some(nan), vec![1]).await, Code::InvalidArgument, &["policy.linear.weights[2]", "NaN"]);
    let mut zero = good();
    zero.obs_std[3] = 0.0;
    check(call("figure-eight", Some(zero), vec![1]).await, Code::InvalidArgument, &["policy.obs_std[3]", "positive"]);
    let mut short_mean = good();
    short_mean.obs_mean.pop();
    check(call("figure-eight", Some(short_mean), vec![1]).await, Code::InvalidArgument, &["policy.obs_mean", "has 4"]);
    check(call("figure-eight", None, vec![1]).await, Code::InvalidArgument, &["policy", "missing"]);
    check(call("figure-eight", Some(good()), vec![]).await, Code::InvalidArgument, &["seeds", "at least 1"]);
    check(
        call("figure-eight", Some(good()), vec![1, 2, 3, 4, 5]).await,
        Code::ResourceExhausted,
        &["seeds", "5 episodes", "max_rollouts_per_call = 4"],
    );
    check(call("no-such-env", Some(good()), vec![1]).await, Code::NotFound, &["env_id", "no-such-env"]);
    // A MLP whose layers do not match the env (the minitaur's 7 x 11 spec).
    let (mf, mp) = policy_for("mlp:3", 4, 4);
    let mut wrong = fe.clone();
    wrong.insert("controller".into(), Value::Text("reactive".into()));
    let message = policy_to_proto(&mf, &mp, 4, 4);
    let e = c.run_episodes("figure-eight", &wrong, message, &[1], false).await.unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(e.message().contains("policy.mlp.layers[0].weights") || e.message().contains("policy.obs_mean"), "{e:?}");

    // The server still serves: the same call with good input runs every seed.
    assert_eq!(call("figure-eight", Some(good()), vec![1, 2, 3, 4]).await.unwrap(), 4);
    let info = c.raw().get_server_info(proto::GetServerInfoRequest {}).await.unwrap().into_inner();
    assert_eq!((info.max_rollouts_per_call, info.running_episodes), (4, 0));
}

#[tokio::test]
async fn a_cancelled_run_stops_its_episodes() {
    let s = TestServer::start(Limits::default()).await;
    let c = s.client().await;
    // Four 10-minute Minitaur episodes standing still (no TG motion, no
    // pushes, the zero policy: they never fall), 60,000 control steps each:
    // tens of seconds of work for each of the two that run at once.
    let long = cfg(&[
        ("episode_seconds", Value::Number(600.0)),
        ("pushes", Value::Flag(false)),
        ("tg_nominal_amplitude", Value::Number(0.0)),
        ("tg_extension_amplitude", Value::Number(0.0)),
    ]);
    let (mut frozen, params) = policy_for("linear", 7, 11);
    let params = vec![0.0; params.len()];
    frozen.mean = vec![0.0; 7];
    let req = proto::RunEpisodesRequest {
        env_id: "minitaur".into(),
        config: pmtg_proto::codec::config_to_proto(&long),
        policy: Some(policy_to_proto(&frozen, &params, 7, 11)),
        seeds: vec![1, 2, 3, 4],
        record_infos: false,
    };
    let stream = c.raw().run_episodes(req).await.unwrap().into_inner();
    let running = || async {
        c.raw().get_server_info(proto::GetServerInfoRequest {}).await.unwrap().into_inner().running_episodes
    };
    let deadline = Instant::now() + Duration::from_secs(30);
    while running().await == 0 {
        assert!(Instant::now() < deadline, "the episodes never started");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    drop(stream); // the client cancels
    // Far sooner than the episodes would take: they stop at their next step.
    let deadline = Instant::now() + Duration::from_secs(20);
    while running().await != 0 {
        assert!(Instant::now() < deadline, "the cancelled episodes kept running");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    // And the server takes new work.
    let fe = cfg(&[("episode_steps", Value::Integer(10))]);
    let (ff, fp) = policy_for("linear", 4, 4);
    let r = c.run_episodes("figure-eight", &fe, policy_to_proto(&ff, &fp, 4, 4), &[3], false).await.unwrap();
    assert_eq!(r[0].steps, 10);
}
