//! `pmtg-load`: many training clients on one server, loopback only.
//!
//! `cargo run --release -p pmtg-server --bin pmtg-load -- [--clients 1,2,4,64] [--fig-steps 10000] [--minitaur-steps 1000]`
//!
//! For every k in `--clients`, k clients (each its own connection and
//! session stream, one env) step the figure-eight `--fig-steps` times, then
//! the Minitaur `--minitaur-steps` times, all at once. Each client's
//! trajectory (observation, reward and flag bits) is hashed and compared
//! with the same seed and actions stepped alone in this process: any
//! cross-talk between sessions changes a hash. Prints aggregate throughput
//! and the scaling against k x one client, then a fairness run: a client
//! with a `--big-batch`-env Minitaur session next to a single-env client,
//! with the small client's latency alone and beside it. Exits non-zero on
//! any error or mismatch.

use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Parser;
use pmtg_core::{AutoresetMode, Overrides, SeedSpec, Session, Value, rng::Rng};
use pmtg_proto::client::{Client, StreamSession, create_request, step_output};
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
    fn overrides(self) -> Overrides {
        match self {
            Env::FigureEight => Overrides::new(),
            // Long enough that an episode spans the run; pushes on (seeded).
            Env::Minitaur => [("episode_seconds".to_owned(), Value::Number(600.0))].into_iter().collect(),
        }
    }
    fn action_dim(self) -> usize {
        match self {
            Env::FigureEight => 4,
            Env::Minitaur => 11,
        }
    }
}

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

/// The trajectory hash of client `i` stepped alone, in this process.
fn expected(env: Env, i: usize, steps: usize) -> u64 {
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get(env.id()).expect("known env");
    let mut s = Session::new("alone", kind.as_ref(), &env.overrides(), vec![seed_of(i)], AutoresetMode::NextStep)
        .expect("session");
    let mut h = Hash::new();
    h.f32s(&s.reset(&SeedSpec::Continue, None).expect("reset").observations);
    let mut rng = Rng::new(seed_of(i));
    for _ in 0..steps {
        let out = s.step(&action(env, &mut rng)).expect("step");
        h.f32s(&out.observations);
        h.f32s(&out.rewards);
        h.bytes(&out.terminated);
    }
    h.0
}

async fn open(client: &Client, env: Env, envs: usize, seed: u64) -> Result<(StreamSession, String), String> {
    let mut st = client.stream().await.map_err(|e| e.to_string())?;
    let req = create_request(env.id(), &env.overrides(), envs, &SeedSpec::Base(seed), AutoresetMode::NextStep);
    let Rs::Create(c) = st.call(Rq::Create(req)).await.map_err(|e| e.to_string())? else {
        return Err("create: unexpected response".into());
    };
    Ok((st, c.session_id))
}

/// One client: its own connection and session; returns its trajectory hash.
async fn client_run(target: String, env: Env, i: usize, steps: usize) -> Result<u64, String> {
    let client = Client::connect(&target).await?;
    let (mut st, id) = open(&client, env, 1, seed_of(i)).await?;
    let mut h = Hash::new();
    let Rs::Reset(r) = st
        .call(Rq::Reset(proto::ResetRequest { session_id: id.clone(), ..Default::default() }))
        .await
        .map_err(|e| e.to_string())?
    else {
        return Err("reset: unexpected response".into());
    };
    h.f32s(&pmtg_proto::decode_f32(&r.observations).ok_or("reset: bad observations")?);
    let mut rng = Rng::new(seed_of(i));
    for k in 0..steps {
        let req = proto::StepRequest { session_id: id.clone(), actions: encode_f32(&action(env, &mut rng)) };
        let Rs::Step(r) = st.call(Rq::Step(req)).await.map_err(|e| format!("step {k}: {e}"))? else {
            return Err("step: unexpected response".into());
        };
        let out = step_output(r).map_err(|e| e.to_string())?;
        h.f32s(&out.observations);
        h.f32s(&out.rewards);
        h.bytes(&out.terminated);
    }
    st.call(Rq::Close(proto::CloseSessionRequest { session_id: id })).await.map_err(|e| e.to_string())?;
    Ok(h.0)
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
    let (mut errors, mut mismatches) = (0, 0);
    for (i, t) in tasks.into_iter().enumerate() {
        match t.await {
            Ok(Ok(h)) if h == want[i] => {}
            Ok(Ok(_)) => mismatches += 1,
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
    Round { k, env, seconds, steps_per_s: (k * steps) as f64 / seconds, errors, mismatches }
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
    tracing_subscriber::fmt().with_writer(std::io::stderr).with_env_filter("warn").init();
    let args = Args::parse();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let kmax = args.clients.iter().copied().max().unwrap_or(1);
    println!(
        "pmtg-load: clients {:?}, {} figure-eight + {} minitaur steps each, {cores} cores",
        args.clients, args.fig_steps, args.minitaur_steps
    );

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
