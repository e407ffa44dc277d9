//! Evaluation suites run in-process: determinism, metrics, refusals.

use pmtg_core::eval::{Evaluation, ReportCheck, ReportContext, verify_report};
use pmtg_core::{EnvError, EnvKind};
use serde_json::Value as Json;

const CTX: ReportContext<'static> =
    ReportContext { server: "test", protocol: "1.3", client: "envs/tests/eval.rs", key: None };

/// Runs suite `id` with `policy(obs, step) -> action` and returns the report.
fn run(id: &str, policy: impl Fn(&[f32], u64) -> Vec<f32>) -> (String, Json) {
    let suites = pmtg_envs::suites::suites();
    let suite = suites.get(id).unwrap();
    let catalog = pmtg_envs::catalog();
    let kind: &dyn EnvKind = catalog.get(&suite.env_id).unwrap().as_ref();
    let (mut e, mut obs) = Evaluation::start("eval-test", suite.clone(), kind).unwrap();
    let mut t = 0;
    let mut ended = 0;
    while !e.finished() {
        let s = e.step(&policy(&obs, t)).unwrap();
        t += 1;
        if let Some(ep) = &s.ended {
            assert_eq!(ep.index, ended);
            assert_eq!(ep.seed, suite.seeds[ended]);
            ended += 1;
        }
        obs = s.observation;
    }
    assert_eq!(ended, suite.seeds.len());
    assert!(obs.is_empty());
    let text = e.report(&CTX).unwrap();
    let v: Json = serde_json::from_str(&text).unwrap();
    (text, v)
}

fn fixed(obs: &[f32], t: u64) -> Vec<f32> {
    // A deterministic, observation-dependent policy inside the bounds.
    let phase = (t % 17) as f32 / 17.0 - 0.5;
    vec![(obs[0] * 0.3 + phase).clamp(-1.0, 1.0), (-obs[1] * 0.3).clamp(-1.0, 1.0), 0.5, 0.5]
}

#[test]
fn same_actions_give_the_same_results_and_a_verifiable_report() {
    let (a_text, a) = run("figure-eight-pmtg-v1", fixed);
    let (_, b) = run("figure-eight-pmtg-v1", fixed);
    assert_eq!(a["results_digest"], b["results_digest"]);
    assert_eq!(a["episodes"], b["episodes"]);
    assert_eq!(verify_report(&a_text, None), Ok(ReportCheck::Valid { keyed: false }));
    let edited = a_text.replacen("\"steps\":500", "\"steps\":499", 1);
    assert_ne!(edited, a_text);
    assert_eq!(verify_report(&edited, None), Ok(ReportCheck::Mismatch));
    // Other actions, other results.
    let (_, z) = run("figure-eight-pmtg-v1", |_, _| vec![0.0; 4]);
    assert_ne!(a["results_digest"], z["results_digest"]);
    let eps = a["episodes"].as_array().unwrap();
    assert_eq!(eps.len(), 10);
    assert!(eps.iter().all(|e| e["steps"] == 500 && e["mean_target_distance"].as_f64().unwrap() > 0.0));
    assert_eq!(a["summary"]["episodes"], 10);
    assert_eq!(a["suite"]["id"], "figure-eight-pmtg-v1");
    assert!(a["suite"]["config_hash"].as_str().unwrap().starts_with("sha256:"));
    assert!(a["timing"]["steps_per_second"].as_f64().unwrap() > 0.0);
}

#[test]
fn refusals_leave_the_evaluation_as_it_was() {
    let suites = pmtg_envs::suites::suites();
    let suite = suites.get("figure-eight-reactive-v1").unwrap();
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get("figure-eight").unwrap();
    let (mut e, obs) = Evaluation::start("e1", suite.clone(), kind.as_ref()).unwrap();
    assert!(matches!(e.step(&[2.0, 0.0]), Err(EnvError::ActionOutOfBounds { .. })));
    assert!(matches!(e.step(&[0.0]), Err(EnvError::ActionShape { .. })));
    assert!(matches!(e.report(&CTX), Err(EnvError::EvaluationRunning { episode: 0, .. })));
    // The refused steps did not count: the run equals one without them.
    let (mut fresh, obs2) = Evaluation::start("e2", suite.clone(), kind.as_ref()).unwrap();
    assert_eq!(obs, obs2);
    assert_eq!(e.step(&[0.1, 0.2]).unwrap().observation, fresh.step(&[0.1, 0.2]).unwrap().observation);
    while !e.finished() {
        e.step(&[0.0, 0.0]).unwrap();
    }
    let err = e.step(&[0.0, 0.0]).unwrap_err();
    assert!(matches!(err, EnvError::EvaluationFinished { episodes: 10, .. }), "{err}");
    assert!(err.to_string().contains("figure-eight-reactive-v1"));
}

#[test]
fn a_minitaur_episode_reports_speed_error_distance_and_the_bar() {
    // One episode of the walk suite under its own TG with zero residuals.
    let suites = pmtg_envs::suites::suites();
    let mut def = (*suites.get("minitaur-walk-v1").unwrap()).clone();
    def.seeds.truncate(1);
    def.config.insert("episode_seconds".into(), pmtg_core::Value::Number(3.0));
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get("minitaur").unwrap();
    let (mut e, _) = Evaluation::start("m", std::sync::Arc::new(def), kind.as_ref()).unwrap();
    let zero = vec![0.0f32; e.spec().action.dim()];
    let mut last = None;
    while !e.finished() {
        last = e.step(&zero).unwrap().ended.or(last);
    }
    let ep = last.unwrap();
    assert_eq!(ep.steps, 300);
    assert!(ep.mean_speed_error.unwrap() > 0.0 && ep.distance.unwrap().is_finite());
    assert_eq!(ep.success, Some(!ep.fell && ep.mean_speed_error.unwrap() <= 0.08));
    let v: Json = serde_json::from_str(&e.report(&CTX).unwrap()).unwrap();
    assert_eq!(v["summary"]["falls"], u64::from(ep.fell));
    assert!(v["summary"]["success_rate"].is_number());
}
