//! ARS: convergence on a problem with a known optimum, improvement on the
//! figure-eight, resume == uninterrupted, remote == in-process.

use pmtg_ars::backend::{Backend, Frozen, InProcess, Job, Remote, RolloutResult};
use pmtg_ars::trainer::{Hyper, TrainState};
use pmtg_core::stats::RunningStats;
use pmtg_core::{Config, EnvSpec, Overrides, TensorSpec, Value};

/// A "rollout" whose return is `-|W - W*|^2`: the optimum is known exactly.
struct Quadratic {
    spec: EnvSpec,
    config: Config,
    target: Vec<f64>,
}

impl Quadratic {
    fn new() -> Self {
        let t = TensorSpec::from_elements("x", &[("a", -1.0, 1.0), ("b", -1.0, 1.0), ("c", -1.0, 1.0)]);
        let a = TensorSpec::from_elements("u", &[("u0", -1.0, 1.0), ("u1", -1.0, 1.0)]);
        let schema = pmtg_core::ConfigSchema { env: "quadratic", keys: vec![] };
        Self {
            spec: EnvSpec { observation: t, action: a, info_keys: vec![], max_episode_steps: 1, control_dt: 1.0 },
            config: schema.resolve(&Overrides::new()).unwrap(),
            target: vec![0.5, -1.0, 0.25, 2.0, 0.0, -0.75],
        }
    }
}

impl Backend for Quadratic {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn config(&self) -> &Config {
        &self.config
    }
    fn run(&mut self, jobs: &[Job], _: &Frozen) -> Result<Vec<RolloutResult>, String> {
        Ok(jobs
            .iter()
            .map(|j| RolloutResult {
                ret: -j.params.iter().zip(&self.target).map(|(w, t)| (w - t).powi(2)).sum::<f64>(),
                steps: 1,
                terminated: false,
                stats: RunningStats::new(3),
                infos: Some(vec![]),
            })
            .collect())
    }
}

#[test]
fn ars_converges_to_the_known_optimum() {
    let mut b = Quadratic::new();
    let hyper =
        Hyper { directions: 8, top: 4, step_size: 0.05, noise: 0.05, max_rollouts: 16 * 400, ..Hyper::default() };
    let mut s = TrainState::new(hyper, "quadratic", &b);
    let start = s.weights.iter().zip(&b.target).map(|(w, t)| (w - t).powi(2)).sum::<f64>().sqrt();
    while !s.finished() {
        s.iterate(&mut b, 0.0).unwrap();
    }
    let end = s.weights.iter().zip(&b.target).map(|(w, t)| (w - t).powi(2)).sum::<f64>().sqrt();
    assert!(end < 0.05 * start, "distance to the optimum {start:.3} -> {end:.4}");
}

fn fe(overrides: &[(&str, Value)]) -> Overrides {
    overrides.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect()
}

#[test]
fn ars_improves_the_figure_eight_in_seconds() {
    let mut b = InProcess::new("figure-eight", &fe(&[])).unwrap();
    let mut s = TrainState::new(Hyper { max_rollouts: 480, ..Hyper::default() }, "figure-eight", &b);
    let before = s.evaluate(&mut b, s.hyper.eval_seed).unwrap().ret;
    while !s.finished() {
        s.iterate(&mut b, 0.0).unwrap();
    }
    let after = s.curve.last().unwrap().eval.ret;
    // A policy that does nothing sits at the origin: about -200 over 500 steps.
    assert!(after > before + 0.5 * before.abs(), "eval return {before:.1} -> {after:.1}");
}

#[test]
fn ars_improves_the_figure_eight_with_an_mlp() {
    let mut b = InProcess::new("figure-eight", &fe(&[])).unwrap();
    let hyper = Hyper { max_rollouts: 480, policy: "mlp:32,32".parse().unwrap(), ..Hyper::default() };
    let mut s = TrainState::new(hyper, "figure-eight", &b);
    assert_eq!(s.weights.len(), 4 * 32 + 32 + 32 * 32 + 32 + 32 * 4 + 4);
    let before = s.evaluate(&mut b, s.hyper.eval_seed).unwrap().ret;
    while !s.finished() {
        s.iterate(&mut b, 0.0).unwrap();
    }
    let after = s.curve.last().unwrap().eval.ret;
    assert!(after > before + 0.5 * before.abs(), "eval return {before:.1} -> {after:.1}");
}

#[test]
fn a_resumed_run_equals_an_uninterrupted_one() {
    let hyper = Hyper { max_rollouts: 16 * 6, seed: 3, ..Hyper::default() };
    let mut b = InProcess::new("figure-eight", &fe(&[])).unwrap();
    let mut whole = TrainState::new(hyper.clone(), "figure-eight", &b);
    while !whole.finished() {
        whole.iterate(&mut b, 0.0).unwrap();
    }
    let mut part = TrainState::new(hyper, "figure-eight", &b);
    for _ in 0..2 {
        part.iterate(&mut b, 0.0).unwrap();
    }
    // "Kill": keep only the serialized state, then continue from it.
    let saved = serde_json::to_string(&part).unwrap();
    drop(part);
    let mut resumed: TrainState = serde_json::from_str(&saved).unwrap();
    let mut b2 = InProcess::new("figure-eight", &fe(&[])).unwrap();
    while !resumed.finished() {
        resumed.iterate(&mut b2, 0.0).unwrap();
    }
    assert_eq!(resumed, whole);
}

#[test]
fn a_finished_run_given_a_larger_budget_goes_on_as_one_started_with_it() {
    let mut b = InProcess::new("figure-eight", &fe(&[])).unwrap();
    let big = Hyper { max_rollouts: 16 * 6, seed: 5, ..Hyper::default() };
    let mut whole = TrainState::new(big.clone(), "figure-eight", &b);
    while !whole.finished() {
        whole.iterate(&mut b, 0.0).unwrap();
    }
    let mut small = TrainState::new(Hyper { max_rollouts: 16 * 3, ..big }, "figure-eight", &b);
    while !small.finished() {
        small.iterate(&mut b, 0.0).unwrap();
    }
    assert_eq!(small.rollouts, 16 * 3);
    let mut resumed: TrainState = serde_json::from_str(&serde_json::to_string(&small).unwrap()).unwrap();
    let err = resumed.extend_budget(16).unwrap_err();
    assert!(err.contains("max_rollouts: 16 is below the run's budget of 48"), "{err}");
    resumed.extend_budget(16 * 6).unwrap();
    assert!(!resumed.finished());
    while !resumed.finished() {
        resumed.iterate(&mut b, 0.0).unwrap();
    }
    assert_eq!(resumed, whole);
    // A run that averages its tail keeps its budget.
    let mut avg =
        TrainState::new(Hyper { max_rollouts: 16 * 3, average_last: 2, ..Hyper::default() }, "figure-eight", &b);
    let err = avg.extend_budget(16 * 6).unwrap_err();
    assert!(err.contains("average_last"), "{err}");
    avg.extend_budget(16 * 3).unwrap();
}

#[test]
fn the_averaged_policy_is_the_mean_of_the_last_iterates_and_survives_a_resume() {
    let hyper = Hyper { max_rollouts: 16 * 6, seed: 5, average_last: 3, ..Hyper::default() };
    assert!(Hyper { average_last: 7, ..hyper.clone() }.validate().unwrap_err().contains("average_last: 7"));
    let mut b = InProcess::new("figure-eight", &fe(&[])).unwrap();
    let mut s = TrainState::new(hyper.clone(), "figure-eight", &b);
    let mut iterates = Vec::new();
    while !s.finished() {
        s.iterate(&mut b, 0.0).unwrap();
        assert_eq!(s.averaged_params().is_some(), s.iteration > 3, "iteration {}", s.iteration);
        iterates.push(s.weights.clone());
    }
    let want: Vec<f64> = (0..s.weights.len()).map(|j| iterates[3..].iter().map(|w| w[j]).sum::<f64>() / 3.0).collect();
    let got = s.averaged_params().unwrap();
    assert_eq!(s.tail_count, 3);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() <= 1e-12 * w.abs().max(1.0), "{g} against {w}");
    }
    assert_ne!(got, s.weights, "the average is not the final iterate");
    // Stopped inside the tail and resumed from its state: the same average.
    let mut part = TrainState::new(hyper, "figure-eight", &b);
    for _ in 0..5 {
        part.iterate(&mut b, 0.0).unwrap();
    }
    let mut resumed: TrainState = serde_json::from_str(&serde_json::to_string(&part).unwrap()).unwrap();
    while !resumed.finished() {
        resumed.iterate(&mut b, 0.0).unwrap();
    }
    assert_eq!(resumed.averaged_params(), s.averaged_params());
    // A state written before the key existed reads as "off".
    let mut old: serde_json::Value = serde_json::to_value(&s).unwrap();
    for k in ["tail_sum", "tail_count"] {
        old.as_object_mut().unwrap().remove(k);
    }
    old["hyper"].as_object_mut().unwrap().remove("average_last");
    let old: TrainState = serde_json::from_value(old).unwrap();
    assert_eq!((old.hyper.average_last, old.averaged_params()), (0, None));
}

#[test]
fn remote_and_in_process_give_identical_curves() {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let listener = rt.block_on(tokio::net::TcpListener::bind("127.0.0.1:0")).unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    rt.spawn(pmtg_server::run(
        listener,
        async {
            let _ = rx.await;
        },
        pmtg_server::ServerConfig::default(),
    ));
    let o = fe(&[("episode_steps", Value::Integer(120))]);
    for policy in ["linear", "mlp:16,8"] {
        let hyper = Hyper { max_rollouts: 16 * 4, seed: 9, policy: policy.parse().unwrap(), ..Hyper::default() };
        let curve = |b: &mut dyn Backend| {
            let mut s = TrainState::new(hyper.clone(), "figure-eight", b);
            while !s.finished() {
                s.iterate(b, 0.0).unwrap();
            }
            s
        };
        let local = curve(&mut InProcess::new("figure-eight", &o).unwrap());
        // Two targets: the rollouts are split over two sessions.
        let remote = curve(&mut Remote::new(&[addr.clone(), addr.clone()], "figure-eight", &o).unwrap());
        assert_eq!(local, remote, "{policy}");
    }
    let _ = tx.send(());
}

#[test]
fn the_minitaur_tg_defaults_are_the_committed_optimize_tg_result() {
    // The defaults are session 2's walk TG (optimize-tg on the pre-suite
    // model). The re-runs on the matched model (docs/results/tg-walk/tg.toml,
    // session 5; session 3's fell in the reference after 11.8 s) are passed
    // with --config-file, so the defaults and every test on them stay put.
    #[derive(serde::Deserialize)]
    struct File {
        env: std::collections::BTreeMap<String, pmtg_core::Value>,
    }
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../reference/tgs/walk-session2.toml");
    let f: File = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    use pmtg_core::EnvKind as _;
    let kind = pmtg_envs::minitaur::env::MinitaurKind::new();
    let defaults = kind.schema().resolve(&pmtg_core::Overrides::new()).unwrap();
    assert_eq!(f.env.len(), 7);
    for (k, v) in &f.env {
        assert_eq!(&defaults.values()[k], v, "{k}: the env default differs from {path}");
    }
}
