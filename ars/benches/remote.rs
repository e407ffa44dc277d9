//! ARS training throughput, in-process against remote (`RunEpisodes` on a
//! pmtg-server in this process, or `--target HOST:PORT`), measured in turns
//! A B A B so drift hits both, with the ratio per pair; the two runs' curves
//! must be identical (the bench stops otherwise).
//!
//! ```text
//! cargo bench -p pmtg-ars --bench remote -- [--pairs 3] [--iterations 2]
//!     [--config KEY=VALUE ...] [--policy linear|mlp:64,64] [--target HOST:PORT]
//! ```

// A bench binary: its figures go to stdout.
#![allow(clippy::print_stdout)]

use std::time::Instant;

use pmtg_ars::backend::{Backend, InProcess, Remote};
use pmtg_ars::trainer::{Hyper, TrainState};
use pmtg_core::Overrides;
use pmtg_core::config::parse_overrides;

fn train(b: &mut dyn Backend, hyper: &Hyper, iterations: usize) -> (TrainState, f64) {
    let mut s = TrainState::new(hyper.clone(), "minitaur", b);
    let t = Instant::now();
    for _ in 0..iterations {
        s.iterate(b, 0.0).expect("iteration");
    }
    (s, t.elapsed().as_secs_f64())
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let (mut pairs, mut iterations, mut config, mut policy, mut target) =
        (3usize, 2usize, vec!["episode_seconds=5".to_owned()], "linear".to_owned(), None::<String>);
    let mut it = args.into_iter();
    while let Some(a) = it.next() {
        let mut val = || it.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--pairs" => pairs = val().parse().expect("--pairs: a number"),
            "--iterations" => iterations = val().parse().expect("--iterations: a number"),
            "--config" => config.push(val()),
            "--policy" => policy = val(),
            "--target" => target = Some(val()),
            other => panic!("unknown argument {other}"),
        }
    }
    let mut overrides = Overrides::new();
    parse_overrides(&config, "--config", &mut overrides).expect("--config");
    let hyper = Hyper { seed: 1, policy: policy.parse().expect("--policy"), ..Hyper::default() };
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let (addr, _stop) =
        pmtg_server::target_or_local(&rt, target.as_deref(), pmtg_server::ServerConfig::default()).expect("a server");
    let mut local = InProcess::new("minitaur", &overrides).expect("in-process backend");
    let mut remote = Remote::new(std::slice::from_ref(&addr), "minitaur", &overrides).expect("remote backend");
    let rollouts = (iterations * 2 * hyper.directions) as f64;
    println!(
        "ARS on minitaur ({policy}, config {config:?}): {iterations} iterations = {rollouts} training rollouts (+{iterations} evaluations) per run, {pairs} pairs, remote on {addr}"
    );
    let (mut a, mut b, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..pairs {
        let (s_local, t_local) = train(&mut local, &hyper, iterations);
        let (s_remote, t_remote) = train(&mut remote, &hyper, iterations);
        assert_eq!(s_local, s_remote, "the remote curve differs from the in-process one");
        println!(
            "pair {k}: in-process {:.2} rollouts/s, remote {:.2} rollouts/s, remote / in-process {:.3}",
            rollouts / t_local,
            rollouts / t_remote,
            t_local / t_remote
        );
        a.push(rollouts / t_local);
        b.push(rollouts / t_remote);
        ratio.push(t_local / t_remote);
    }
    println!(
        "median: in-process {:.2} rollouts/s, remote {:.2} rollouts/s, remote / in-process {:.3} (min {:.3}, max {:.3}); curves identical",
        median(&mut a),
        median(&mut b),
        median(&mut ratio),
        ratio.iter().copied().fold(f64::INFINITY, f64::min),
        ratio.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    );
}
