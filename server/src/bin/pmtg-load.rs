//! `pmtg-load`: many training clients on one server, loopback only.
//!
//! `cargo run --release -p pmtg-server --bin pmtg-load -- [--clients 1,2,4,64] [--fig-steps 10000] [--minitaur-steps 1000]`
//!
//! For every k in `--clients`, k clients (each its own connection and
//! session stream, one env) run two episodes of the figure-eight of
//! `--fig-steps / 2` steps each, then of the Minitaur (`--minitaur-steps / 2`),
//! all at once, through the one rollout loop (`pmtg_core::rollout`). Each
//! client's trajectory (the bits of every observation, each episode's
//! return, length and ending) is hashed and compared with the same seeds and
//! actions run alone in this process, through the same loop: any cross-talk
//! between sessions changes a hash. Prints aggregate throughput
//! and the scaling against k x one client, then a fairness run: a client
//! with a `--big-batch`-env Minitaur session next to a single-env client,
//! with the small client's latency alone and beside it. Exits non-zero on
//! any error or mismatch.

use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Parser;
use pmtg_core::rollout::{BatchEnv, run_episodes};
use pmtg_core::{AutoresetMode, EnvSpec, Overrides, SeedSpec, Session, Value, rng::Rng};
use pmtg_proto::client::{Blocking, Client, StreamSession, StreamedSession, create_request};
use pmtg_proto::encode_f32;
use pmtg_proto::proto::{self, session_request::Request as Rq, session_response::Response as Rs};
use pmtg_server::ServerConfig;

#[derive(Debug, Parser)]
#[command(about = "Concurrent clients against one pmtg-server: isolation, throughput, fairness")]
struct Args {
    /// Client counts to run, comma-separated.
    #[arg(long, default_value = "1,2,4,64", value_delimiter = ',')]
    clients: Vec<usize>,
    /// Figure-eight steps per client.
    #[arg(long, default_value_t = 10_000)]
    fig_steps: usize,
    /// Minitaur steps per client.
    #[arg(long, default_value_t = 1_000)]
    minitaur_steps: usize,
    /// Envs in the fairness run's big session (0: skip the fairness run).
    #[arg(long, default_value_t = 256)]
    big_batch: usize,
    /// Small-client steps in the fairness run.
    #[arg(long, default_value_t = 2_000)]
    fair_steps: usize,
    /// A running server to load instead of one in this process (loopback only).
    #[arg(long)]
    target: Option<String>,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Env {
    FigureEight,
    Minitaur,
}

impl Env {
    fn id(self) -> &'static str {
        match self {
            Env::FigureEight => "figure-eight",
            Env::Minitaur => "minitaur",
        }
    }
    /// The config of a client's episodes: [`EPISODES`] of them fill `steps`
    /// (the Minitaur's pushes on, seeded).
    fn overrides(self, steps: usize) -> Overrides {
        let per = (steps / EPISODES).max(1);
        let (key, value) = match self {
            Env::FigureEight => ("episode_steps", Value::Integer(per as i64)),
            Env::Minitaur => ("episode_seconds", Value::Number(per as f64 * 0.01)),
        };
        [(key.to_owned(), value)].into_iter().collect()
    }
    /// The env's spec as a client gets it (`DescribeEnv`) or as it is here.
    fn spec(self, steps: usize) -> EnvSpec {
        let catalog = pmtg_envs::catalog();
        let kind = catalog.get(self.id()).expect("known env");
        pmtg_core::env::describe(kind.as_ref(), &self.overrides(steps)).expect("valid config").1
    }
    fn action_dim(self) -> usize {
        match self {
            Env::FigureEight => 4,
            Env::Minitaur => 11,
        }
    }
}

/// Episodes per client and env.
const EPISODES: usize = 2;

/// The actions of client `i` at step `k`: small seeded noise around zero
/// (for the Minitaur: residuals around the nominal gait).
fn action(env: Env, rng: &mut Rng) -> Vec<f32> {
    let scale = if env == Env::Minitaur { 0.05 } else { 1.0 };
    (0..env.action_dim()).map(|_| (rng.range(-1.0, 1.0) * scale) as f32).collect()
}

/// FNV-1a over the bits of everything a client received.
#[derive(Clone, Copy)]
struct Hash(u64);

impl Hash {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn f32s(&mut self, v: &[f32]) {
        for x in v {
            for b in x.to_bits().to_le_bytes() {
                self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
            }
        }
    }
    fn bytes(&mut self, v: &[u8]) {
        for b in v {
            self.0 = (self.0 ^ u64::from(*b)).wrapping_mul(0x100_0000_01b3);
        }
    }
}

fn seed_of(i: usize) -> u64 {
    1000 + i as u64
}

/// Client `i`'s episodes on `batch` (one env) through the rollout loop: the
/// trajectory hash and the control steps run.
fn trajectory(batch: &mut dyn BatchEnv, spec: &EnvSpec, env: Env, i: usize) -> Result<(u64, usize), String> {
    let mut h = Hash::new();
    let mut rng = Rng::new(seed_of(i));
    let mut steps = 0;
    for e in 0..EPISODES as u64 {
        let seed = seed_of(i) + 1_000_000 * e;
        let episodes = run_episodes(batch, spec, &[seed], &[false], |_, obs, a| {
            h.f32s(obs);
            a.copy_from_slice(&action(env, &mut rng));
        })?;
        for ep in episodes {
            h.bytes(&ep.ret.to_bits().to_le_bytes());
            h.bytes(&(ep.steps as u64).to_le_bytes());
            h.bytes(&[u8::from(ep.terminated)]);
            steps += ep.steps;
        }
    }
    Ok((h.0, steps))
}

/// The trajectory hash of client `i` run alone, in this process.
fn expected(env: Env, i: usize, steps: usize) -> u64 {
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get(env.id()).expect("known env");
    let overrides = env.overrides(steps);
    let mut s =
        Session::new("alone", kind.as_ref(), &overrides, vec![seed_of(i)], AutoresetMode::NextStep).expect("session");
    trajectory(&mut s, &env.spec(steps), env, i).expect("in-process episodes").0
}

/// A session on a new stream, for the fairness run: the figure-eight at its
/// defaults, the Minitaur with episodes longer than the run.
async fn open(client: &Client, env: Env, envs: usize, seed: u64) -> Result<(StreamSession, String), String> {
    let mut st = client.stream().await.map_err(|e| e.to_string())?;
    let overrides: Overrides = match env {
        Env::FigureEight => Overrides::new(),
        Env::Minitaur => [("episode_seconds".to_owned(), Value::Number(600.0))].into_iter().collect(),
    };
    let req = create_request(env.id(), &overrides, envs, &SeedSpec::Base(seed), AutoresetMode::NextStep);
    let Rs::Create(c) = st.call(Rq::Create(req)).await.map_err(|e| e.to_string())? else {
        return Err("create: unexpected response".into());
    };
    Ok((st, c.session_id))
}

/// One client: its own connection and session stream, driven from a
/// blocking thread through the rollout loop; returns its trajectory hash and
/// the steps it ran.
async fn client_run(target: String, env: Env, i: usize, steps: usize) -> Result<(u64, usize), String> {
    let client = Client::connect(&target).await?;
    let overrides = env.overrides(steps);
    let (_, spec) = client.describe(env.id(), &overrides).await.map_err(|e| e.message().to_owned())?;
    let session =
        StreamedSession::create(&client, env.id(), &overrides, 1, &SeedSpec::Base(seed_of(i)), AutoresetMode::NextStep)
            .await
            .map_err(|e| e.message().to_owned())?;
    let handle = tokio::runtime::Handle::current();
    let (result, session) = tokio::task::spawn_blocking(move || {
        let mut batch = Blocking { handle, session };
        (trajectory(&mut batch, &spec, env, i), batch.session)
    })
    .await
    .map_err(|e| format!("client thread: {e}"))?;
    session.close().await.map_err(|e| e.message().to_owned())?;
    result
}

struct Round {
    k: usize,
    env: Env,
    seconds: f64,
    steps_per_s: f64,
    errors: usize,
    mismatches: usize,
}

async fn round(target: &str, env: Env, k: usize, steps: usize, want: &[u64]) -> Round {
    let start = Instant::now();
    let tasks: Vec<_> = (0..k).map(|i| tokio::spawn(client_run(target.to_owned(), env, i, steps))).collect();
    let (mut errors, mut mismatches, mut total) = (0, 0, 0);
    for (i, t) in tasks.into_iter().enumerate() {
        match t.await {
            Ok(Ok((h, n))) => {
                total += n;
                mismatches += usize::from(h != want[i]);
            }
            Ok(Err(e)) => {
                errors += 1;
                tracing::error!(client = i, "{e}");
            }
            Err(e) => {
                errors += 1;
                tracing::error!(client = i, "task: {e}");
            }
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    Round { k, env, seconds, steps_per_s: total as f64 / seconds, errors, mismatches }
}

fn quantiles(mut lat: Vec<Duration>) -> (f64, f64, f64) {
    lat.sort();
    let q = |p: f64| lat[((lat.len() as f64 - 1.0) * p).round() as usize].as_secs_f64() * 1e6;
    (q(0.5), q(0.99), q(1.0))
}

/// Single-env figure-eight step latencies of a small client.
async fn small_client(target: &str, steps: usize) -> Result<Vec<Duration>, String> {
    let client = Client::connect(target).await?;
    let (mut st, id) = open(&client, Env::FigureEight, 1, 7).await?;
    st.call(Rq::Reset(proto::ResetRequest { session_id: id.clone(), ..Default::default() }))
        .await
        .map_err(|e| e.to_string())?;
    let mut rng = Rng::new(7);
    let mut lat = Vec::with_capacity(steps);
    for _ in 0..steps {
        let req =
            proto::StepRequest { session_id: id.clone(), actions: encode_f32(&action(Env::FigureEight, &mut rng)) };
        let t = Instant::now();
        st.call(Rq::Step(req)).await.map_err(|e| e.to_string())?;
        lat.push(t.elapsed());
    }
    Ok(lat)
}

#[allow(clippy::print_stdout)]
fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_env_filter("warn")
        .init();
    let args = Args::parse();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let kmax = args.clients.iter().copied().max().unwrap_or(1);
    println!(
        "pmtg-load: clients {:?}, {} figure-eight + {} minitaur steps each, {cores} cores",
        args.clients, args.fig_steps, args.minitaur_steps
    );
    if cfg!(debug_assertions) {
        println!(
            "(a debug build: the isolation checks hold, the throughput figures are not benchmarks; `cargo run --release -p pmtg-server --bin pmtg-load` for those)"
        );
    }

    // Expected hashes, each client stepped alone in this process (all cores).
    let t = Instant::now();
    let want: Arc<Vec<(u64, u64)>> = Arc::new(std::thread::scope(|s| {
        let chunks: Vec<_> = (0..cores)
            .map(|c| {
                let a = &args;
                s.spawn(move || {
                    (0..kmax)
                        .filter(|i| i % cores == c)
                        .map(|i| {
                            (
                                i,
                                expected(Env::FigureEight, i, a.fig_steps),
                                expected(Env::Minitaur, i, a.minitaur_steps),
                            )
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut all: Vec<(usize, u64, u64)> = chunks.into_iter().flat_map(|h| h.join().expect("worker")).collect();
        all.sort();
        all.into_iter().map(|(_, f, m)| (f, m)).collect()
    }));
    println!("reference trajectories of {kmax} clients stepped alone: {:.1} s", t.elapsed().as_secs_f64());

    let server_rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("rt");
    let (target, _stop) = pmtg_server::target_or_local(&server_rt, args.target.as_deref(), ServerConfig::default())
        .expect("bind 127.0.0.1:0");
    let client_rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("rt");
    let mut failed = false;
    client_rt.block_on(async {
        let mut rounds = Vec::new();
        for env in [Env::FigureEight, Env::Minitaur] {
            let steps = if env == Env::FigureEight { args.fig_steps } else { args.minitaur_steps };
            let w: Vec<u64> = want.iter().map(|(f, m)| if env == Env::FigureEight { *f } else { *m }).collect();
            for &k in &args.clients {
                let r = round(&target, env, k, steps, &w).await;
                failed |= r.errors > 0 || r.mismatches > 0;
                rounds.push(r);
            }
        }
        println!("\n| env | clients | wall (s) | aggregate steps/s | vs k x one client | errors | trajectories differing from alone |");
        println!("|---|---|---|---|---|---|---|");
        for r in &rounds {
            let single = rounds.iter().find(|s| s.env == r.env && s.k == 1).map(|s| s.steps_per_s);
            let scaling = single.map_or("n/a".to_owned(), |s| format!("{:.2}", r.steps_per_s / (r.k as f64 * s)));
            println!(
                "| {} | {} | {:.2} | {:.0} | {scaling} | {} | {} of {} |",
                r.env.id(),
                r.k,
                r.seconds,
                r.steps_per_s,
                r.errors,
                r.mismatches,
                r.k
            );
        }

        if args.big_batch > 0 {
            let alone = match small_client(&target, args.fair_steps).await {
                Ok(l) => quantiles(l),
                Err(e) => {
                    tracing::error!("small client alone: {e}");
                    failed = true;
                    return;
                }
            };
            let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
            let (t2, stop2, n) = (target.clone(), stop.clone(), args.big_batch);
            let (started_tx, started_rx) = tokio::sync::oneshot::channel::<()>();
            let big = tokio::spawn(async move {
                let mut started = Some(started_tx);
                let client = Client::connect(&t2).await?;
                let (mut st, id) = open(&client, Env::Minitaur, n, 99).await?;
                st.call(Rq::Reset(proto::ResetRequest { session_id: id.clone(), ..Default::default() }))
                    .await
                    .map_err(|e| e.to_string())?;
                let actions = encode_f32(&vec![0.0; n * 11]);
                let (mut steps, t) = (0usize, Instant::now());
                while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
                    st.call(Rq::Step(proto::StepRequest { session_id: id.clone(), actions: actions.clone() }))
                        .await
                        .map_err(|e| e.to_string())?;
                    steps += 1;
                    if let Some(tx) = started.take() {
                        let _ = tx.send(());
                    }
                }
                Ok::<_, String>((steps, t.elapsed()))
            });
            let _ = started_rx.await; // the big session has stepped once and goes on
            let beside = small_client(&target, args.fair_steps).await;
            stop.store(true, std::sync::atomic::Ordering::Relaxed);
            let big = big.await;
            match (beside, big) {
                (Ok(l), Ok(Ok((steps, took)))) => {
                    let b = quantiles(l);
                    println!(
                        "\nfairness: a {n}-env minitaur session stepping ({:.1} batched steps/s, {:.0} env-steps/s) beside a single-env figure-eight client",
                        steps as f64 / took.as_secs_f64(),
                        (steps * n) as f64 / took.as_secs_f64()
                    );
                    println!("| small client | p50 (us) | p99 (us) | max (us) |");
                    println!("|---|---|---|---|");
                    println!("| alone | {:.0} | {:.0} | {:.0} |", alone.0, alone.1, alone.2);
                    println!("| beside the big session | {:.0} | {:.0} | {:.0} |", b.0, b.1, b.2);
                }
                (s, b) => {
                    tracing::error!("fairness run failed: small {:?}, big {:?}", s.err(), b.map(|r| r.err()));
                    failed = true;
                }
            }
        }
    });
    if failed {
        println!("\nFAILED: errors or trajectories that differ from the clients stepped alone");
        std::process::ExitCode::FAILURE
    } else {
        println!("\nok: no errors, every trajectory bit-identical to its client stepped alone");
        std::process::ExitCode::SUCCESS
    }
}
