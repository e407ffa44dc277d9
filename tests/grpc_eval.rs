//! Evaluation suites over gRPC (issue 16): determinism, reports, digests,
//! and every refusal leaving the server and other sessions unharmed.

use std::time::Duration;

use pmtg_core::eval::{ReportCheck, verify_report};
use pmtg_core::{AutoresetMode, Overrides, SeedSpec};
use pmtg_proto::encode_f32;
use pmtg_proto::proto::{self, session_request::Request as Rq, session_response::Response as Rs};
use pmtg_server::{Limits, ServerConfig};
use pmtg_tests::TestServer;
use serde_json::Value as Json;
use tonic::Code;

const SUITE: &str = "figure-eight-pmtg-v1";

fn fixed(obs: &[f32], a: &mut [f32]) {
    a[0] = (obs[0] * 0.5).clamp(-1.0, 1.0);
    a[1] = (-obs[1] * 0.5).clamp(-1.0, 1.0);
    a[2] = 0.6;
    a[3] = 0.4;
}

#[tokio::test]
async fn same_actions_same_results_digest_and_the_report_verifies() {
    let s = TestServer::start(Limits::default()).await;
    let c = s.client().await;
    let suites = c.list_suites().await.unwrap();
    let ids: Vec<&str> = suites.iter().map(|x| x.id.as_str()).collect();
    assert!(ids.contains(&"minitaur-walk-v1") && ids.contains(&SUITE), "{ids:?}");
    let info = suites.iter().find(|x| x.id == SUITE).unwrap();
    assert_eq!(info.episodes, 10);
    let mut episodes = 0;
    let a = c.evaluate(SUITE, "rust test a", fixed, |_| episodes += 1).await.unwrap();
    assert_eq!(episodes, 10);
    let b = c.evaluate(SUITE, "rust test b", fixed, |_| {}).await.unwrap();
    let (ja, jb): (Json, Json) = (serde_json::from_str(&a).unwrap(), serde_json::from_str(&b).unwrap());
    assert_eq!(ja["results_digest"], jb["results_digest"]);
    assert_ne!(ja["digest"], jb["digest"], "the client and timing differ, so the digests do");
    assert_eq!(ja["client"], "rust test a");
    assert_eq!(ja["server"]["protocol"], pmtg_proto::PROTOCOL_VERSION);
    assert_eq!(verify_report(&a, None), Ok(ReportCheck::Valid { keyed: false }));
    let tampered = a.replacen("\"mean_return\":", "\"mean_return\":1", 1);
    assert_eq!(verify_report(&tampered, None), Ok(ReportCheck::Mismatch));
    let z = c.evaluate(SUITE, "zero", |_, a| a.fill(0.0), |_| {}).await.unwrap();
    let jz: Json = serde_json::from_str(&z).unwrap();
    assert_ne!(ja["results_digest"], jz["results_digest"]);
    s.stop().await;
}

#[tokio::test]
async fn a_keyed_server_signs_reports_with_hmac() {
    let key = b"0123456789abcdef-test-key".to_vec();
    let s = TestServer::start_with(ServerConfig { report_key: Some(key.clone()), ..ServerConfig::default() }).await;
    let c = s.client().await;
    let r = c.evaluate("figure-eight-reactive-v1", "keyed", |_, a| a.fill(0.1), |_| {}).await.unwrap();
    assert!(r.contains("\"digest\":\"hmac-sha256:"));
    assert_eq!(verify_report(&r, Some(&key)), Ok(ReportCheck::Valid { keyed: true }));
    assert_eq!(verify_report(&r, Some(b"another key of 16+")), Ok(ReportCheck::Mismatch));
    assert!(verify_report(&r, None).is_err());
    s.stop().await;
}

#[tokio::test]
async fn bad_input_gets_a_precise_status_and_harms_nothing() {
    let s = TestServer::start(Limits::default()).await;
    let c = s.client().await;
    // Another client's session, stepped before and after every refusal.
    let mut other =
        c.create("figure-eight", &Overrides::new(), 2, &SeedSpec::Base(5), AutoresetMode::NextStep).await.unwrap();
    other.reset(&SeedSpec::Base(5), None).await.unwrap();
    let before = other.step(&[0.1; 8]).await.unwrap();

    let e = c.start_evaluation("minitaur-walk-v9", "x").await.unwrap_err();
    assert_eq!(e.code(), Code::NotFound);
    assert!(e.message().contains("minitaur-walk-v1") && e.message().contains("suite"), "{}", e.message());

    let mut ev = c.start_evaluation("figure-eight-reactive-v1", "x").await.unwrap();
    let bad = ev.step(&[5.0, 0.0]).await.unwrap_err();
    assert_eq!(bad.code(), Code::InvalidArgument);
    assert!(bad.message().contains("outside the bounds"), "{}", bad.message());
    let shape = ev.step(&[0.0]).await.unwrap_err();
    assert_eq!(shape.code(), Code::InvalidArgument);
    assert!(shape.message().contains("8 bytes"), "{}", shape.message());
    let mut finished = None;
    for _ in 0..5000 {
        let r = ev.step(&[0.0, 0.0]).await.unwrap();
        if r.finished {
            finished = Some(r);
            break;
        }
    }
    let last = finished.expect("the suite finishes within 10 x 500 steps");
    assert!(last.observation.is_empty() && !last.report_json.is_empty());
    let late = ev.step(&[0.0, 0.0]).await.unwrap_err();
    assert_eq!(late.code(), Code::FailedPrecondition);
    assert!(late.message().contains("finished all 10 episodes"), "{}", late.message());

    let mut raw = c.raw();
    let unknown = raw
        .evaluation_step(proto::EvaluationStepRequest { evaluation_id: "nope".into(), action: encode_f32(&[0.0, 0.0]) })
        .await
        .unwrap_err();
    assert_eq!(unknown.code(), Code::NotFound);
    assert!(unknown.message().contains("evaluation_id"));
    let long = c.start_evaluation(SUITE, &"x".repeat(201)).await.unwrap_err();
    assert_eq!(long.code(), Code::InvalidArgument);
    assert!(long.message().contains("client") && long.message().contains("200"));

    // The other session went on as if nothing had happened.
    let mut fresh =
        c.create("figure-eight", &Overrides::new(), 2, &SeedSpec::Base(5), AutoresetMode::NextStep).await.unwrap();
    fresh.reset(&SeedSpec::Base(5), None).await.unwrap();
    assert_eq!(fresh.step(&[0.1; 8]).await.unwrap().observations, before.observations);
    other.step(&[0.1; 8]).await.unwrap();
    s.stop().await;
}

fn start_rq(suite: &str) -> Rq {
    Rq::StartEvaluation(proto::StartEvaluationRequest {
        suite: suite.into(),
        client: "stream".into(),
        client_protocol_version: pmtg_proto::PROTOCOL_VERSION.into(),
    })
}

async fn info(c: &pmtg_proto::client::Client) -> proto::GetServerInfoResponse {
    c.raw().get_server_info(proto::GetServerInfoRequest {}).await.unwrap().into_inner()
}

#[tokio::test]
async fn a_stream_runs_one_evaluation_at_a_time_and_drops_it_when_it_ends() {
    let limits = Limits { max_sessions: 2, ..Limits::default() };
    let s = TestServer::start(limits).await;
    let c = s.client().await;
    let mut st = c.stream().await.unwrap();
    let Rs::StartEvaluation(first) = st.call(start_rq(SUITE)).await.unwrap() else { panic!("not a start") };
    let e = st.call(start_rq("figure-eight-reactive-v1")).await.unwrap_err();
    assert_eq!(e.code(), Code::FailedPrecondition);
    assert!(
        e.message().contains("one evaluation at a time") && e.message().contains("episode 0 of 10"),
        "{}",
        e.message()
    );
    let step = Rq::EvaluationStep(proto::EvaluationStepRequest {
        evaluation_id: first.evaluation_id.clone(),
        action: encode_f32(&[0.0; 4]),
    });
    let Rs::EvaluationStep(r) = st.call(step).await.unwrap() else { panic!("not a step") };
    assert_eq!(r.episode_index, 0);
    // Running evaluations count against max_sessions (2): one more fits, then none.
    let other = c.start_evaluation(SUITE, "unary").await.unwrap();
    let full = c.start_evaluation(SUITE, "third").await.unwrap_err();
    assert_eq!(full.code(), Code::ResourceExhausted, "{}", full.message());
    // The client goes away mid-suite: the stream's evaluation is dropped.
    drop(st);
    let mut gone = false;
    for _ in 0..100 {
        let mut raw = c.raw();
        let r = raw
            .evaluation_step(proto::EvaluationStepRequest {
                evaluation_id: first.evaluation_id.clone(),
                action: encode_f32(&[0.0; 4]),
            })
            .await;
        if r.as_ref().is_err_and(|e| e.code() == Code::NotFound) {
            gone = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(gone, "the abandoned evaluation is dropped");
    // Its slot is free again, and the unary one still runs.
    let again = c.start_evaluation(SUITE, "after").await.unwrap();
    let mut other = other;
    assert_eq!(other.step(&[0.0; 4]).await.unwrap().episode_index, 0);
    drop(again);
    assert_eq!(info(&c).await.protocol_version, pmtg_proto::PROTOCOL_VERSION);
    s.stop().await;
}

#[tokio::test]
async fn an_idle_unary_evaluation_is_reaped() {
    let limits = Limits { idle_timeout: Duration::from_millis(200), ..Limits::default() };
    let s = TestServer::start(limits).await;
    let c = s.client().await;
    let mut ev = c.start_evaluation(SUITE, "idle").await.unwrap();
    tokio::time::sleep(Duration::from_millis(900)).await;
    let e = ev.step(&[0.0; 4]).await.unwrap_err();
    assert_eq!(e.code(), Code::NotFound, "{}", e.message());
    s.stop().await;
}
