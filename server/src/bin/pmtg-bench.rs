//! `pmtg-bench`: throughput and latency of an env (figure-eight or minitaur),
//! in-process and through the server (unary and streaming), for one env and a batch.
//!
//! `cargo run --release -p pmtg-server --bin pmtg-bench -- [--env ID] [--steps N] [--batch N] [--target ADDR] [--config KEY=VALUE]...`
//!
//! The minitaur runs the TG-only walk (zero action: the nominal open-loop
//! gait) with pushes on, so no episode ends early.
//! Without `--target` it starts a server in this process on 127.0.0.1:0
//! (its own runtime, so client and server do not share worker threads).

use std::time::{Duration, Instant};

use clap::Parser;
use pmtg_core::{AutoresetMode, Overrides, SeedSpec, Session, rng::Rng};
use pmtg_proto::client::{Client, create_request, step_output};
use pmtg_proto::encode_f32;
use pmtg_proto::proto::{self, session_request::Request as Rq, session_response::Response as Rs};
use pmtg_server::ServerConfig;

#[derive(Debug, Parser)]
#[command(about = "Benchmark an env in-process and over gRPC")]
struct Args {
    /// The env: figure-eight or minitaur.
    #[arg(long, default_value = "figure-eight")]
    env: String,
    /// Steps per measurement (single-env runs; batches run steps / 8).
    #[arg(long, default_value_t = 20_000)]
    steps: usize,
    /// An already running server to measure instead of an in-process one.
    #[arg(long)]
    target: Option<String>,
    /// Envs in the batched session.
    #[arg(long, default_value_t = 64)]
    batch: usize,
    /// Measure the cost of a frame (the Render rpc) instead: this many frames
    /// per size, in-process and through the server.
    #[arg(long)]
    frames: Option<usize>,
    /// A config override for every session the benchmark makes (repeatable),
    /// e.g. `--config self_collision=false`; checked like any creation key.
    #[arg(long = "config", value_name = "KEY=VALUE")]
    config: Vec<String>,
}

/// Frame sizes the render benchmark draws.
const FRAME_SIZES: [(u32, u32); 3] = [(84, 84), (480, 360), (1280, 720)];

/// Milliseconds per frame of `env` (zero action, one frame per control step
/// so the scene moves), in-process: the scene and the pixels.
fn render_in_process(env: &str, cfg: &Overrides, frames: usize, (w, h): (u32, u32)) -> (f64, f64) {
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get(env).expect("known env");
    let mut s = Session::new("bench", kind.as_ref(), cfg, vec![1], AutoresetMode::NextStep).expect("session");
    s.reset(&SeedSpec::Continue, None).expect("reset");
    let zero = vec![0.0f32; s.spec().action.dim()];
    let (mut scene_t, mut pixel_t) = (Duration::ZERO, Duration::ZERO);
    for _ in 0..frames {
        s.step(&zero).expect("step");
        let t = Instant::now();
        let scenes = s.scenes(&[], w, h).expect("scene");
        scene_t += t.elapsed();
        let t = Instant::now();
        std::hint::black_box(pmtg_core::render::rasterize(&scenes[0], w, h));
        pixel_t += t.elapsed();
    }
    let ms = |d: Duration| d.as_secs_f64() * 1e3 / frames as f64;
    (ms(scene_t), ms(pixel_t))
}

/// Milliseconds per Render call of one copy through the server (the step
/// between frames not counted).
async fn render_remote(client: &Client, env: &str, cfg: &Overrides, frames: usize, (w, h): (u32, u32)) -> f64 {
    let mut s = client.create(env, cfg, 1, &SeedSpec::Base(1), AutoresetMode::NextStep).await.expect("create");
    s.reset(&SeedSpec::Continue, None).await.expect("reset");
    let zero = vec![0.0f32; s.spec().action.dim()];
    let mut total = Duration::ZERO;
    for _ in 0..frames {
        s.step(&zero).await.expect("step");
        let t = Instant::now();
        std::hint::black_box(s.render(&[], w, h).await.expect("render"));
        total += t.elapsed();
    }
    total.as_secs_f64() * 1e3 / frames as f64
}

#[allow(clippy::print_stdout)]
fn render_bench(args: &Args, cfg: &Overrides, frames: usize) {
    let env = args.env.as_str();
    println!("pmtg-bench --frames: {env}, {frames} frames per size (ms per frame)");
    let server_rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("rt");
    let (target, _stop) = pmtg_server::target_or_local(&server_rt, args.target.as_deref(), ServerConfig::default())
        .expect("bind 127.0.0.1:0");
    let client_rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("rt");
    let client = client_rt.block_on(Client::connect(&target)).expect("connect");
    for size in FRAME_SIZES {
        let (scene, pixels) = render_in_process(env, cfg, frames, size);
        let remote = client_rt.block_on(render_remote(&client, env, cfg, frames, size));
        println!(
            "{:>4} x {:<4}  in-process: scene {scene:>7.3} ms + pixels {pixels:>7.3} ms   Render rpc (Rust client): {remote:>7.3} ms",
            size.0, size.1
        );
    }
}

fn actions(env: &str, n: usize, rows: usize) -> Vec<Vec<f32>> {
    let mut r = Rng::new(1);
    if env == "minitaur" {
        return vec![[0.0f32; 11].repeat(rows)];
    }
    (0..n).map(|_| (0..rows * 4).map(|_| r.range(-1.0, 1.0) as f32).collect()).collect()
}

struct Stats {
    steps_per_s: f64,
    p50_us: f64,
    p99_us: f64,
}

fn stats(lat: &mut [Duration], total: Duration) -> Stats {
    lat.sort();
    let q = |p: f64| lat[((lat.len() as f64 - 1.0) * p).round() as usize].as_secs_f64() * 1e6;
    Stats { steps_per_s: lat.len() as f64 / total.as_secs_f64(), p50_us: q(0.50), p99_us: q(0.99) }
}

#[allow(clippy::print_stdout)]
fn report(name: &str, envs: usize, s: &Stats) {
    println!(
        "{name:<34} envs {envs:>4}  {:>12.0} env-steps/s  {:>10.0} calls/s  p50 {:>8.1} us  p99 {:>8.1} us",
        s.steps_per_s * envs as f64,
        s.steps_per_s,
        s.p50_us,
        s.p99_us
    );
}

fn in_process(env: &str, cfg: &Overrides, steps: usize, envs: usize) -> Stats {
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get(env).expect("known env");
    let seeds = (0..envs as u64).collect();
    let mut s = Session::new("bench", kind.as_ref(), cfg, seeds, AutoresetMode::NextStep).expect("session");
    s.reset(&SeedSpec::Continue, None).expect("reset");
    let acts = actions(env, 1024, envs);
    let mut lat = Vec::with_capacity(steps);
    let start = Instant::now();
    for k in 0..steps {
        let t = Instant::now();
        std::hint::black_box(s.step(&acts[k % acts.len()]).expect("step"));
        lat.push(t.elapsed());
    }
    stats(&mut lat, start.elapsed())
}

async fn unary(client: &Client, env: &str, cfg: &Overrides, steps: usize, envs: usize) -> Stats {
    let mut s = client.create(env, cfg, envs, &SeedSpec::Base(0), AutoresetMode::NextStep).await.expect("create");
    s.reset(&SeedSpec::Continue, None).await.expect("reset");
    let acts = actions(env, 1024, envs);
    for k in 0..steps.min(200) / 4 {
        s.step(&acts[k % acts.len()]).await.expect("warm-up");
    }
    let mut lat = Vec::with_capacity(steps);
    let start = Instant::now();
    for k in 0..steps {
        let t = Instant::now();
        std::hint::black_box(s.step(&acts[k % acts.len()]).await.expect("step"));
        lat.push(t.elapsed());
    }
    let total = start.elapsed();
    s.close().await.expect("close");
    stats(&mut lat, total)
}

async fn stream(client: &Client, env: &str, cfg: &Overrides, steps: usize, envs: usize) -> Stats {
    let mut st = client.stream().await.expect("stream");
    let req = create_request(env, cfg, envs, &SeedSpec::Base(0), AutoresetMode::NextStep);
    let Rs::Create(c) = st.call(Rq::Create(req)).await.expect("create") else { panic!("create") };
    let id = c.session_id;
    st.call(Rq::Reset(proto::ResetRequest { session_id: id.clone(), ..Default::default() })).await.expect("reset");
    let acts: Vec<Vec<u8>> = actions(env, 1024, envs).iter().map(|a| encode_f32(a)).collect();
    let step =
        |k: usize| Rq::Step(proto::StepRequest { session_id: id.clone(), actions: acts[k % acts.len()].clone() });
    for k in 0..200 {
        st.call(step(k)).await.expect("warm-up");
    }
    let mut lat = Vec::with_capacity(steps);
    let start = Instant::now();
    for k in 0..steps {
        let t = Instant::now();
        let Rs::Step(r) = st.call(step(k)).await.expect("step") else { panic!("step") };
        std::hint::black_box(step_output(r).expect("decode"));
        lat.push(t.elapsed());
    }
    stats(&mut lat, start.elapsed())
}

#[allow(clippy::print_stdout)]
fn main() {
    let args = Args::parse();
    let mut cfg = Overrides::new();
    if let Err(e) = pmtg_core::config::parse_overrides(&args.config, "--config", &mut cfg) {
        eprintln!("pmtg-bench: {e}");
        std::process::exit(2);
    }
    let cfg = &cfg;
    // The env and its config checked once, before any timing: a clear error, not a panic mid-run.
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get(&args.env).unwrap_or_else(|e| {
        eprintln!("pmtg-bench: {e}");
        std::process::exit(2);
    });
    if let Err(e) = Session::new("check", kind.as_ref(), cfg, vec![1], AutoresetMode::NextStep) {
        eprintln!("pmtg-bench: {e}");
        std::process::exit(2);
    }
    if let Some(frames) = args.frames {
        render_bench(&args, cfg, frames.max(1));
        return;
    }
    let batch_steps = (args.steps / 8).max(100);
    let env = args.env.as_str();
    println!(
        "pmtg-bench: {env} (pmtg controller), {} steps per single-env run, {} per batch run, {} cores{}",
        args.steps,
        batch_steps,
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        if args.config.is_empty() { String::new() } else { format!(", config {}", args.config.join(" ")) }
    );
    report("in-process", 1, &in_process(env, cfg, args.steps, 1));
    report("in-process batch", args.batch, &in_process(env, cfg, batch_steps, args.batch));

    let server_rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().expect("rt");
    let (target, _stop) = pmtg_server::target_or_local(&server_rt, args.target.as_deref(), ServerConfig::default())
        .expect("bind 127.0.0.1:0");
    let client_rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("rt");
    client_rt.block_on(async {
        let client = Client::connect(&target).await.expect("connect");
        report("remote unary (Rust client)", 1, &unary(&client, env, cfg, args.steps, 1).await);
        report("remote stream (Rust client)", 1, &stream(&client, env, cfg, args.steps, 1).await);
        report(
            "remote unary batch (Rust client)",
            args.batch,
            &unary(&client, env, cfg, batch_steps, args.batch).await,
        );
        report(
            "remote stream batch (Rust client)",
            args.batch,
            &stream(&client, env, cfg, batch_steps, args.batch).await,
        );
    });
}
