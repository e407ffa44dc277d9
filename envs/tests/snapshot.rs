//! Snapshots in-process: 1,000 steps after a restore equal the original's bit
//! for bit, for both envs; bad bytes are refused with a message.

use pmtg_core::config::{Overrides, Value};
use pmtg_core::rng::Rng;
use pmtg_core::{AutoresetMode, SeedSpec, Session};

fn actions(s: &Session, k: usize) -> Vec<f32> {
    let a = &s.spec().action;
    let mut rng = Rng::new(1000 + k as u64);
    (0..a.dim()).map(|i| rng.range(f64::from(a.low[i]), f64::from(a.high[i])) as f32).collect()
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn check(env_id: &str, o: Overrides, before: usize, after: usize) {
    let catalog = pmtg_envs::catalog();
    let kind = catalog.get(env_id).unwrap();
    let mut a = Session::new("a", kind.as_ref(), &o, vec![5], AutoresetMode::NextStep).unwrap();
    a.reset(&SeedSpec::Continue, None).unwrap();
    for k in 0..before {
        a.step(&actions(&a, k)).unwrap();
    }
    let snap = a.snapshot(0).unwrap();
    assert_eq!(a.snapshot(0).unwrap(), snap, "a snapshot does not change the state");
    let (mut b, hash) = Session::restore(|e| format!("{e}-b"), &catalog, &snap.bytes).unwrap();
    assert_eq!(hash, snap.hash);
    assert_eq!(bits(&b.current().observations), bits(&a.current().observations));
    for k in before..before + after {
        let (x, y) = (a.step(&actions(&a, k)).unwrap(), b.step(&actions(&b, k)).unwrap());
        assert_eq!(bits(&x.observations), bits(&y.observations), "{env_id}: step {k} differs after restore");
        assert_eq!(bits(&x.rewards), bits(&y.rewards));
        assert_eq!(bits(&x.infos), bits(&y.infos));
        assert_eq!((x.terminated, x.truncated), (y.terminated, y.truncated));
    }
    assert_eq!(a.snapshot(0).unwrap().hash, b.snapshot(0).unwrap().hash, "same state, same hash");

    // Bad bytes: refused with a message, never a panic.
    let err = |bytes: &[u8]| Session::restore(|e| format!("{e}-c"), &catalog, bytes).unwrap_err().to_string();
    assert!(err(&snap.bytes[..snap.bytes.len() / 2]).starts_with("snapshot: "));
    let mut flipped = snap.bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 1;
    assert!(err(&flipped).contains("corrupted"), "{}", err(&flipped));
    assert!(err(b"PMTGSNAP but not really one").starts_with("snapshot: "));
}

#[test]
fn a_restored_figure_eight_continues_bit_for_bit() {
    let o = Overrides::from([("episode_steps".to_owned(), Value::Integer(700))]);
    check("figure-eight", o, 250, 1000);
}

#[test]
fn a_restored_minitaur_continues_bit_for_bit() {
    // Randomised, with latency (a history buffer), pushes, a chassis
    // shake and a surge (their tones), mid-episode.
    let o = Overrides::from([
        ("episode_seconds".to_owned(), Value::Number(20.0)),
        ("randomize_friction".to_owned(), Value::Number(0.2)),
        ("shake_pitch_torque".to_owned(), Value::Number(1.0)),
        ("randomize_shake_pitch_torque".to_owned(), Value::Number(0.5)),
        ("surge_force".to_owned(), Value::Number(4.0)),
        ("randomize_surge_force".to_owned(), Value::Number(2.0)),
        ("latency".to_owned(), Value::Number(0.01)),
        ("imu_noise".to_owned(), Value::Number(0.01)),
        ("speed_observation_tau".to_owned(), Value::Number(0.2)),
        ("speed_integral_limit".to_owned(), Value::Number(1.0)),
    ]);
    check("minitaur", o, 300, 1000);
}

#[test]
fn a_restored_minitaur_with_bullet_rail_contacts_continues_bit_for_bit() {
    // rail_manifold=bullet keeps contact points from step to step outside
    // rapier's world: a snapshot carries them too.
    let o = Overrides::from([
        ("episode_seconds".to_owned(), Value::Number(20.0)),
        ("contact_recycling".to_owned(), Value::Flag(false)),
        ("rail_clearance".to_owned(), Value::Number(0.000038)),
        ("rail_manifold".to_owned(), Value::Text("bullet".to_owned())),
        ("self_contact_frequency".to_owned(), Value::Number(600.0)),
    ]);
    check("minitaur", o, 300, 1000);
}

#[test]
fn a_restored_minitaur_with_the_in_step_stale_brake_continues_bit_for_bit() {
    // rail_stale_test=in_step records each rail pair's deepest point during a
    // step, for the next step's brake: a snapshot carries the record too.
    let o = Overrides::from([
        ("episode_seconds".to_owned(), Value::Number(20.0)),
        ("contact_recycling".to_owned(), Value::Flag(false)),
        ("rail_clearance".to_owned(), Value::Number(0.000038)),
        ("rail_manifold".to_owned(), Value::Text("bullet".to_owned())),
        ("rail_stick_trigger".to_owned(), Value::Text("stale".to_owned())),
        ("rail_stale_test".to_owned(), Value::Text("in_step".to_owned())),
        ("rail_point_source".to_owned(), Value::Text("bullet".to_owned())),
        ("rail_brake_torque".to_owned(), Value::Number(8.0)),
    ]);
    check("minitaur", o, 300, 1000);
}
