//! The `pmtg-ars` binary: a run stopped after k iterations and resumed ends
//! where an uninterrupted run ends, `eval` reproduces the trainer's
//! evaluation, and an existing run is not overwritten; for the linear policy
//! and for an MLP.

use std::path::Path;
use std::process::Command;

fn ars(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pmtg-ars")).args(args).output().expect("run pmtg-ars")
}

fn without_wall(state: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(state).unwrap()).unwrap();
    for row in v["curve"].as_array_mut().unwrap() {
        row.as_object_mut().unwrap().remove("wall_seconds");
    }
    v
}

#[test]
fn stop_resume_eval_and_refuse_overwrite() {
    stop_resume_eval("linear", &[]);
}

#[test]
fn stop_resume_eval_and_refuse_overwrite_with_an_mlp() {
    let policy = stop_resume_eval("mlp", &["--policy", "mlp:8,6:relu"]);
    assert_eq!((policy["format"].as_u64(), policy["architecture"].as_str()), (Some(2), Some("mlp:8,6:relu")));
    let layers = policy["layers"].as_array().unwrap();
    let shape = |l: &serde_json::Value| {
        let w = l["weights"].as_array().unwrap();
        (w.len(), w[0].as_array().unwrap().len(), l["bias"].as_array().unwrap().len())
    };
    // The figure-eight: 4 observations with PMTG's phase, 4 actions.
    let inputs = policy["obs_mean"].as_array().unwrap().len();
    assert_eq!(layers.iter().map(shape).collect::<Vec<_>>(), [(8, inputs, 8), (6, 8, 6), (4, 6, 4)]);
    assert!(policy.get("weights").is_none());
}

#[test]
fn a_bad_policy_spec_is_refused_with_its_bound() {
    for (spec, want) in
        [("mlp:300", "hidden[0]: width 300 is outside [1, 200]"), ("deep", "expected `linear` or `mlp:")]
    {
        let out = ars(&["train", "--env", "figure-eight", "--policy", spec, "--out", "/nonexistent/never"]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--policy") && err.contains(want), "{spec}: {err}");
    }
}

/// Trains, stops and resumes, evaluates; returns the final policy file.
fn stop_resume_eval(tag: &str, policy: &[&str]) -> serde_json::Value {
    let tmp = std::env::temp_dir().join(format!("pmtg-ars-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let (a, b, e) = (tmp.join("a"), tmp.join("b"), tmp.join("eval"));
    let common = [
        &["train", "--env", "figure-eight", "--max-rollouts", "80", "--seed", "4", "--config", "episode_steps=200"][..],
        policy,
    ]
    .concat();
    let out = ars(&[&common[..], &["--out", a.to_str().unwrap()]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = ars(&[&common[..], &["--out", b.to_str().unwrap(), "--stop-after", "2"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let partial = without_wall(&b.join("state.json"));
    assert_eq!(partial["iteration"], 2);
    let out = ars(&["train", "--out", b.to_str().unwrap(), "--resume"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(without_wall(&a.join("state.json")), without_wall(&b.join("state.json")));
    assert_eq!(std::fs::read(a.join("policy.json")).unwrap(), std::fs::read(b.join("policy.json")).unwrap());

    // eval with the trainer's eval seed gives the curve's last evaluation.
    let out = ars(&["eval", "--policy", a.join("policy.json").to_str().unwrap(), "--out", e.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(e.join("summary.json")).unwrap()).unwrap();
    let state = without_wall(&a.join("state.json"));
    let last = state["curve"].as_array().unwrap().last().unwrap();
    assert_eq!(summary["ret"], last["eval"]["ret"]);
    assert!(std::fs::read_to_string(e.join("trace.csv")).unwrap().lines().count() == 201);

    // best-policy.json is the best evaluation's policy (resumed runs agree).
    assert_eq!(std::fs::read(a.join("best-policy.json")).unwrap(), std::fs::read(b.join("best-policy.json")).unwrap());
    let e2 = tmp.join("eval-best");
    let out = ars(&["eval", "--policy", a.join("best-policy.json").to_str().unwrap(), "--out", e2.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let best: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(e2.join("summary.json")).unwrap()).unwrap();
    let best_ret =
        state["curve"].as_array().unwrap().iter().map(|r| r["eval"]["ret"].as_f64().unwrap()).fold(f64::MIN, f64::max);
    assert_eq!(best["ret"].as_f64().unwrap(), best_ret);

    // --resume with a flag that would change the run is refused by name.
    let out = ars(&["train", "--out", b.to_str().unwrap(), "--resume", "--seed", "9"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--seed cannot change it"), "{err}");
    let out = ars(&["train", "--out", b.to_str().unwrap(), "--resume", "--max-rollouts", "1"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("a resumed run's budget can only grow"));

    // The same --out without --resume is refused and left alone.
    let out = ars(&[&common[..], &["--out", a.to_str().unwrap()]].concat());
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("already holds a run"));
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("policy.json")).unwrap()).unwrap();
    std::fs::remove_dir_all(&tmp).unwrap();
    file
}

#[test]
fn eval_html_writes_a_self_contained_replay() {
    let tmp = std::env::temp_dir().join(format!("pmtg-ars-cli-html-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let policy = root.join("docs/results/minitaur-walk-pmtg-tg25-seed1.best-policy.json");
    let html = tmp.join("walk.html");
    let out = ars(&[
        "eval",
        "--policy",
        policy.to_str().unwrap(),
        "--config",
        "episode_seconds=1.0",
        "--summary-only",
        "--out",
        tmp.to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("\"rows_b64\":\"") && page.contains("const t=\"170\"") && page.contains("pose_chassis_px"));
    assert!(!page.contains("<script src") && page.len() > 600_000, "{} bytes", page.len());
    let _ = std::fs::remove_dir_all(&tmp);
}
