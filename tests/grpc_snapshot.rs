//! Snapshots over gRPC: SaveSnapshot and RestoreSnapshot through the real
//! client; 1,000 steps after a restore equal the original's bit for bit for
//! both envs; bad snapshots are INVALID_ARGUMENT naming what is wrong.

use pmtg_core::config::{Overrides, Value};
use pmtg_core::rng::Rng;
use pmtg_core::snapshot::{Reader, Writer, fnv1a, open};
use pmtg_core::{AutoresetMode, SeedSpec};
use pmtg_server::Limits;
use pmtg_tests::TestServer;
use tonic::Code;

fn action(spec: &pmtg_core::EnvSpec, k: usize) -> Vec<f32> {
    let a = &spec.action;
    let mut rng = Rng::new(77 + k as u64);
    (0..a.dim()).map(|i| rng.range(f64::from(a.low[i]), f64::from(a.high[i])) as f32).collect()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

async fn round_trip(s: &TestServer, env_id: &str, o: Overrides, before: usize, after: usize) -> Vec<u8> {
    let c = s.client().await;
    let mut a = c.create(env_id, &o, 2, &SeedSpec::Base(3), AutoresetMode::NextStep).await.unwrap();
    a.reset(&SeedSpec::Continue, None).await.unwrap();
    let spec = a.spec().clone();
    let two = |k: usize| [action(&spec, k), action(&spec, k + 5000)].concat();
    let mut last = None;
    for k in 0..before {
        last = Some(a.step(&two(k)).await.unwrap());
    }
    let (snap, hash) = a.snapshot(1).await.unwrap();
    assert_eq!(hash.len(), 16);
    let (mut b, current, restored_hash) = c.restore(snap.clone()).await.unwrap();
    assert_eq!(restored_hash, hash);
    assert_eq!(b.num_envs(), 1);
    let od = spec.observation.dim();
    assert_eq!(bits(&current.observations), bits(&last.unwrap().observations[od..]), "{env_id}: current obs");
    for k in before..before + after {
        let x = a.step(&two(k)).await.unwrap();
        let y = b.step(&action(&spec, k + 5000)).await.unwrap();
        assert_eq!(bits(&x.observations[od..]), bits(&y.observations), "{env_id}: step {k} after restore");
        assert_eq!(bits(&x.rewards[1..]), bits(&y.rewards));
        assert_eq!((x.terminated[1], x.truncated[1]), (y.terminated[0], y.truncated[0]));
    }
    assert_eq!(a.snapshot(1).await.unwrap().1, b.snapshot(0).await.unwrap().1, "{env_id}: same state, same hash");
    snap
}

/// A snapshot sealed with another software version string.
fn with_version(snap: &[u8], version: &str) -> Vec<u8> {
    let (body, _) = open(snap).unwrap();
    let mut w = Writer::new();
    let mut out = b"PMTGSNAP".to_vec();
    w.u32(pmtg_core::snapshot::FORMAT);
    w.str(version);
    w.bytes(body);
    out.extend(w.into_bytes());
    let h = fnv1a(&out);
    out.extend(h.to_le_bytes());
    out
}

/// A figure-eight snapshot's body with its env id swapped for "minitaur", resealed.
fn as_other_env(snap: &[u8]) -> Vec<u8> {
    let (body, _) = open(snap).unwrap();
    let mut r = Reader::new(body, "t");
    let env_len = r.str().unwrap().len();
    let mut w = Writer::new();
    w.str("minitaur");
    let mut new_body = w.into_bytes();
    new_body.extend_from_slice(&body[8 + env_len..]);
    pmtg_core::snapshot::seal(&new_body).0
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn restored_sessions_continue_bit_for_bit_and_bad_snapshots_are_refused() {
    let s = TestServer::start(Limits::default()).await;
    let fig =
        round_trip(&s, "figure-eight", Overrides::from([("episode_steps".into(), Value::Integer(900))]), 120, 1000)
            .await;
    let o = Overrides::from([
        ("episode_seconds".to_owned(), Value::Number(15.0)),
        ("randomize_motor_strength".to_owned(), Value::Number(0.1)),
        ("latency".to_owned(), Value::Number(0.02)),
        ("speed_observation_tau".to_owned(), Value::Number(0.2)),
        ("speed_integral_limit".to_owned(), Value::Number(1.0)),
    ]);
    let _ = round_trip(&s, "minitaur", o, 200, 1000).await;

    let c = s.client().await;
    let refused = |r: Result<_, tonic::Status>| match r {
        Ok(_) => panic!("a bad snapshot was restored"),
        Err(e) => {
            assert_eq!(e.code(), Code::InvalidArgument, "{e:?}");
            e.message().to_owned()
        }
    };
    let mut flipped = fig.clone();
    let mid = fig.len() / 2;
    flipped[mid] ^= 0x10;
    let cases = [
        (fig[..fig.len() - 9].to_vec(), "snapshot:"),
        (flipped, "corrupted"),
        (b"not a snapshot at all".to_vec(), "not a pmtg snapshot"),
        (with_version(&fig, "0.0.1-other"), "written by pmtg \"0.0.1-other\""),
        (as_other_env(&fig), "snapshot: its config is refused here"),
        (Vec::new(), "not a pmtg snapshot"),
    ];
    for (bytes, want) in cases {
        let msg = refused(c.restore(bytes).await.map(|_| ()));
        assert!(msg.contains(want), "{msg:?} should say {want:?}");
    }
    // A session that was never reset has no state to save; an index past num_envs is refused.
    let mut fresh =
        c.create("figure-eight", &Overrides::new(), 1, &SeedSpec::Base(1), AutoresetMode::NextStep).await.unwrap();
    assert_eq!(fresh.snapshot(0).await.unwrap_err().code(), Code::FailedPrecondition);
    fresh.reset(&SeedSpec::Continue, None).await.unwrap();
    let e = fresh.snapshot(3).await.unwrap_err();
    assert!(e.code() == Code::InvalidArgument && e.message().contains("env_index: 3"), "{e:?}");
    s.stop().await;
}
