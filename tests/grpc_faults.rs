//! Faults: physics blow-ups, clients that vanish, and what they leave behind.

use std::time::Duration;

use pmtg_core::{AutoresetMode, Overrides, SeedSpec, Value};
use pmtg_proto::client::{Client, create_request};
use pmtg_proto::decode_f32;
use pmtg_proto::proto::{self, session_request::Request as Rq, session_response::Response as Rs};
use pmtg_server::Limits;
use pmtg_tests::TestServer;

fn minitaur(pairs: &[(&str, Value)]) -> Overrides {
    let mut o: Overrides = [("pushes", Value::Flag(false)), ("episode_seconds", Value::Number(1.0))]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect();
    o.extend(pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())));
    o
}

/// 500 physics steps per control step and no settling: each step of a
/// batch of a few dozen robots takes hundreds of milliseconds.
fn heavy_minitaur() -> Overrides {
    minitaur(&[
        ("physics_dt", Value::Number(0.0002)),
        ("control_dt", Value::Number(0.1)),
        ("settle_seconds", Value::Number(0.0)),
    ])
}

async fn open_sessions(c: &Client) -> u32 {
    c.raw().get_server_info(proto::GetServerInfoRequest {}).await.unwrap().into_inner().open_sessions
}

/// Resident set size of this process (the in-process server included), bytes.
fn rss_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: u64 = statm.split_whitespace().nth(1).and_then(|v| v.parse().ok()).unwrap_or(0);
    pages * 4096
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_physics_blow_up_ends_that_episode_with_a_flag_and_no_nan() {
    let s = TestServer::start(Limits::default()).await;
    let c = s.client().await;
    let walk = [0.0f32; 11];
    // A reference session stepped alone.
    let mut alone = c.create("minitaur", &minitaur(&[]), 1, &SeedSpec::Base(4), AutoresetMode::Disabled).await.unwrap();
    alone.reset(&SeedSpec::Continue, None).await.unwrap();
    let mut want = Vec::new();
    for _ in 0..20 {
        want.push(alone.step(&walk).await.unwrap().observations);
    }
    // Now the same next to a session whose physics blows up at step 5.
    let bad_cfg = minitaur(&[("debug_blowup_at_step", Value::Integer(5))]);
    let mut bad = c.create("minitaur", &bad_cfg, 2, &SeedSpec::Base(1), AutoresetMode::Disabled).await.unwrap();
    let mut good = c.create("minitaur", &minitaur(&[]), 1, &SeedSpec::Base(4), AutoresetMode::Disabled).await.unwrap();
    let keys = bad.spec().info_keys.clone();
    let col = |k: &str| keys.iter().position(|x| x == k).unwrap();
    let spec = bad.spec().clone();
    bad.reset(&SeedSpec::Continue, None).await.unwrap();
    good.reset(&SeedSpec::Continue, None).await.unwrap();
    for (k, w) in want.iter().enumerate() {
        if k < 5 {
            let out = bad.step(&[walk, walk].concat()).await.unwrap();
            assert!(out.observations.iter().all(|v| v.is_finite()));
            assert!(out.infos.iter().all(|v| v.is_finite()));
            for row in out.observations.chunks(spec.observation.dim()) {
                assert!(spec.observation.contains(row), "{row:?}");
            }
            let ended = k == 4;
            assert_eq!(out.terminated, [u8::from(ended); 2], "step {}", k + 1);
            let info = out.infos.chunks(keys.len()).next().unwrap();
            assert_eq!(info[col("physics_error")], if ended { 1.0 } else { 0.0 });
            assert_eq!(out.rewards.iter().all(|r| *r == 0.0), ended);
        }
        assert_eq!(&good.step(&walk).await.unwrap().observations, w, "the healthy session at step {}", k + 1);
    }
    // The broken episode is over; a reset starts a clean one.
    let e = bad.step(&[walk, walk].concat()).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::FailedPrecondition, "{e:?}");
    bad.reset(&SeedSpec::Continue, None).await.unwrap();
    assert_eq!(bad.step(&[walk, walk].concat()).await.unwrap().terminated, [0, 0]);
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sessions_of_vanished_clients_are_freed_and_memory_does_not_grow() {
    // The idle timeout must outlast setting up the 8 sessions (32 robots
    // built and settled, in a debug build, on a busy machine: 3 s was not
    // enough with two training runs beside the test).
    let idle = Duration::from_millis(8000);
    let s = TestServer::start(Limits { idle_timeout: idle, ..Limits::default() }).await;
    let observer = s.client().await;
    let base = open_sessions(&observer).await;
    let target = s.addr.to_string();
    let mut rss = Vec::new();
    for cycle in 0..6 {
        // A client opens stream-bound and unary sessions, steps, and vanishes
        // (its connection dropped without closing anything).
        {
            let c = Client::connect(&target).await.unwrap();
            let mut streams = Vec::new();
            for i in 0..4 {
                let mut st = c.stream().await.unwrap();
                let req = create_request("minitaur", &minitaur(&[]), 4, &SeedSpec::Base(i), AutoresetMode::NextStep);
                let Rs::Create(created) = st.call(Rq::Create(req)).await.unwrap() else { panic!("create") };
                let id = created.session_id;
                st.call(Rq::Reset(proto::ResetRequest { session_id: id.clone(), ..Default::default() })).await.unwrap();
                let a = pmtg_proto::encode_f32(&[0.0; 44]);
                st.call(Rq::Step(proto::StepRequest { session_id: id, actions: a })).await.unwrap();
                streams.push(st);
            }
            for i in 0..4 {
                let mut u =
                    c.create("minitaur", &minitaur(&[]), 4, &SeedSpec::Base(i), AutoresetMode::NextStep).await.unwrap();
                u.reset(&SeedSpec::Continue, None).await.unwrap();
                u.step(&[0.0; 44]).await.unwrap();
                drop(u); // dropped without close(): the server does not know
            }
            assert_eq!(open_sessions(&observer).await, base + 8, "cycle {cycle}");
            drop(streams);
            drop(c);
        }
        // Stream-bound sessions go at once; the unary ones after the idle timeout.
        let mut seen = Vec::new();
        let deadline = std::time::Instant::now() + idle * 2 + Duration::from_secs(5);
        while std::time::Instant::now() < deadline {
            let n = open_sessions(&observer).await;
            if seen.last() != Some(&n) {
                seen.push(n);
            }
            if n == base {
                break;
            }
            tokio::time::sleep(Duration::from_millis(25)).await;
        }
        assert_eq!(*seen.last().unwrap(), base, "cycle {cycle}: open sessions over time {seen:?}");
        assert!(seen.iter().any(|&n| n == base + 4), "the stream sessions go at once, the unary ones later: {seen:?}");
        rss.push(rss_bytes());
    }
    // 32 minitaur worlds per cycle come and go; what stays must not grow with the cycles.
    let (first, last) = (rss[1], *rss.last().unwrap());
    assert!(
        last <= first + 16 * 1024 * 1024,
        "RSS after each cycle (MiB): {:?}",
        rss.iter().map(|b| b / (1024 * 1024)).collect::<Vec<_>>()
    );
    eprintln!("RSS after each cycle (MiB): {:?}", rss.iter().map(|b| b / (1024 * 1024)).collect::<Vec<_>>());
    s.stop().await;
}

#[tokio::test]
async fn a_cancelled_stream_mid_call_frees_its_session() {
    let s = TestServer::start(Limits::default()).await;
    let observer = s.client().await;
    let base = open_sessions(&observer).await;
    let c = s.client().await;
    let mut st = c.stream().await.unwrap();
    let req = create_request("minitaur", &minitaur(&[]), 8, &SeedSpec::Base(0), AutoresetMode::NextStep);
    let Rs::Create(created) = st.call(Rq::Create(req)).await.unwrap() else { panic!("create") };
    let id = created.session_id;
    st.call(Rq::Reset(proto::ResetRequest { session_id: id.clone(), ..Default::default() })).await.unwrap();
    // Cancel while a batched physics step is in flight.
    let step = Rq::Step(proto::StepRequest { session_id: id.clone(), actions: pmtg_proto::encode_f32(&[0.0; 88]) });
    let _ = tokio::time::timeout(Duration::from_micros(200), st.call(step)).await;
    drop(st);
    let mut n = u32::MAX;
    for _ in 0..100 {
        n = open_sessions(&observer).await;
        if n == base {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert_eq!(n, base);
    let e = c.raw().step(proto::StepRequest { session_id: id, actions: vec![] }).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::NotFound);
    // The server still serves.
    let mut fresh = c.create("minitaur", &minitaur(&[]), 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    fresh.reset(&SeedSpec::Continue, None).await.unwrap();
    let out = fresh.step(&[0.0; 11]).await.unwrap();
    assert!(decode_f32(&pmtg_proto::encode_f32(&out.observations)).is_some());
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_finishes_the_step_in_flight_refuses_new_sessions_and_exits() {
    let mut s = TestServer::start(Limits { call_timeout: None, ..Limits::default() }).await;
    let c = s.client().await;
    // One control step = 500 physics steps for 32 robots: several hundred ms.
    let heavy = heavy_minitaur();
    let n = 32;
    let mut sess = c.create("minitaur", &heavy, n, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    sess.reset(&SeedSpec::Continue, None).await.unwrap();
    let t = std::time::Instant::now();
    sess.step(&vec![0.0f32; n * 11]).await.unwrap();
    let one_step = t.elapsed();
    let stepper = tokio::spawn(async move {
        let t = std::time::Instant::now();
        let r = sess.step(&vec![0.0f32; n * 11]).await;
        (r, t.elapsed())
    });
    // Well after the request reached the server, well before the step is done.
    tokio::time::sleep(one_step / 3).await;
    s.begin_stop();
    tokio::time::sleep(Duration::from_millis(10)).await;
    let refused = c.create("figure-eight", &Overrides::new(), 1, &SeedSpec::Base(0), AutoresetMode::NextStep).await;
    assert!(refused.is_err(), "new sessions are refused once shutdown began");
    let (r, took) = stepper.await.unwrap();
    let out = r.expect("the step in flight when shutdown began is answered");
    assert_eq!(out.rewards.len(), n);
    let t = std::time::Instant::now();
    s.stop().await; // at most 10 s, or it panics
    eprintln!("in-flight step answered after {took:?} (one step {one_step:?}); server stopped {:?} later", t.elapsed());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_step_past_the_call_timeout_is_deadline_exceeded_and_needs_a_full_reset() {
    let limit = Duration::from_millis(150);
    let s = TestServer::start(Limits { call_timeout: Some(limit), ..Limits::default() }).await;
    let c = s.client().await;
    // 500 physics steps per control step for 16 robots: far beyond 150 ms.
    let heavy = heavy_minitaur();
    let n = 16;
    let mut sess = c.create("minitaur", &heavy, n, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    let t = std::time::Instant::now();
    sess.reset(&SeedSpec::Continue, None).await.unwrap();
    let reset_took = t.elapsed();
    let a = vec![0.0f32; n * 11];
    let e = sess.step(&a).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::DeadlineExceeded, "{e:?}");
    assert!(e.message().contains("call timeout of 0.15 s") && e.message().contains("reset"), "{}", e.message());
    // The step finished in the background: its effect is unknown, so stepping is refused...
    let e = sess.step(&a).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::FailedPrecondition, "{e:?}");
    assert!(e.message().contains("state is unknown"), "{}", e.message());
    let mut mask = vec![false; n];
    mask[0] = true;
    let e = sess.reset(&SeedSpec::Continue, Some(&mask)).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::FailedPrecondition, "a partial reset is not enough");
    // ...until a full reset, after which the session is as good as new.
    sess.reset(&SeedSpec::Base(0), None).await.unwrap();
    let mut twin = c.create("minitaur", &heavy, n, &SeedSpec::Base(0), AutoresetMode::NextStep).await.unwrap();
    twin.reset(&SeedSpec::Base(0), None).await.unwrap();
    eprintln!("reset of {n} heavy robots took {reset_took:?} (the limit is {limit:?})");
    s.stop().await;
}
