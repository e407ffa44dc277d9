//! The `minitaur` env's domain randomisation: which keys may be drawn per
//! episode, their ranges checked against the schema, and the command-line
//! `KEY=LOW:HIGH` form (`pmtg-ars train --randomize`).

use pmtg_core::config::{Config, ConfigSchema, Overrides, Value};
use pmtg_core::error::EnvError;

use super::settings::invalid;

/// The description of every `randomize_<key>` key.
pub(crate) const RANDOMIZE_DOC: &str = "half-width of the per-episode randomisation of <key>: each episode draws <key> uniformly from \
     [value - w, value + w] (inside <key>'s bounds) from the episode's seed; 0: not randomised";

/// The keys that may be randomised per episode, in the order their values
/// are drawn from the episode's random stream.
pub const RANDOMIZABLE: [&str; 18] = [
    "friction",
    "mass_scale",
    "motor_strength",
    "latency",
    "imu_noise",
    "ground_contact_frequency",
    "self_contact_frequency",
    "shake_roll_torque",
    "shake_pitch_torque",
    "surge_force",
    "rail_clearance",
    "link_friction",
    "rail_stick",
    "rail_brake_torque",
    "rail_stale_depth",
    "rail_stale_lead",
    "yaw_torque",
    "stride_asymmetry",
];

/// A key that may be randomised per episode, in [`RANDOMIZABLE`] order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RandomKey {
    /// `friction`.
    Friction,
    /// `mass_scale`.
    MassScale,
    /// `motor_strength`.
    MotorStrength,
    /// `latency`.
    Latency,
    /// `imu_noise`.
    ImuNoise,
    /// `ground_contact_frequency`.
    GroundContactFrequency,
    /// `self_contact_frequency`.
    SelfContactFrequency,
    /// `shake_roll_torque`.
    ShakeRollTorque,
    /// `shake_pitch_torque`.
    ShakePitchTorque,
    /// `surge_force`.
    SurgeForce,
    /// `rail_clearance`.
    RailClearance,
    /// `link_friction`.
    LinkFriction,
    /// `rail_stick`.
    RailStick,
    /// `rail_brake_torque`.
    RailBrakeTorque,
    /// `rail_stale_depth`.
    RailStaleDepth,
    /// `rail_stale_lead`.
    RailStaleLead,
    /// `yaw_torque`.
    YawTorque,
    /// `stride_asymmetry`.
    StrideAsymmetry,
}

impl RandomKey {
    /// Every randomizable key, in draw order.
    pub const ALL: [RandomKey; 18] = [
        RandomKey::Friction,
        RandomKey::MassScale,
        RandomKey::MotorStrength,
        RandomKey::Latency,
        RandomKey::ImuNoise,
        RandomKey::GroundContactFrequency,
        RandomKey::SelfContactFrequency,
        RandomKey::ShakeRollTorque,
        RandomKey::ShakePitchTorque,
        RandomKey::SurgeForce,
        RandomKey::RailClearance,
        RandomKey::LinkFriction,
        RandomKey::RailStick,
        RandomKey::RailBrakeTorque,
        RandomKey::RailStaleDepth,
        RandomKey::RailStaleLead,
        RandomKey::YawTorque,
        RandomKey::StrideAsymmetry,
    ];

    /// The config key's name.
    pub fn name(self) -> &'static str {
        RANDOMIZABLE[self as usize]
    }
}

/// One randomised key and its range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Randomized {
    /// The key.
    pub key: RandomKey,
    /// Lowest value.
    pub low: f64,
    /// Highest value.
    pub high: f64,
}

/// The randomisation spec of a config: every key with a non-zero
/// `randomize_<key>`, its range checked against the key's bounds.
pub fn randomization(schema: &ConfigSchema, c: &Config) -> Result<Vec<Randomized>, EnvError> {
    let mut out = Vec::new();
    for random_key in RandomKey::ALL {
        let key = random_key.name();
        let name = format!("randomize_{key}");
        let w = c.number(&name);
        if w <= 0.0 {
            continue;
        }
        let v = c.number(key);
        let (min, max) = schema
            .keys
            .iter()
            .find(|k| k.name == key)
            .and_then(|k| match k.kind {
                pmtg_core::config::KeyKind::Number { min, max, .. } => Some((min, max)),
                _ => None,
            })
            .expect("randomizable keys are number keys");
        // A range given as LOW:HIGH comes back as middle +- half-width up to
        // rounding: allow an ulp-sized slack at the bounds, then clamp.
        let slack = 1e-9 * (1.0 + min.abs().max(max.abs()));
        let (low, high) = (v - w, v + w);
        if low < min - slack || high > max + slack {
            return Err(invalid(
                &name,
                format!("{key} = {v} +- {w} spans [{low}, {high}], outside {key}'s bounds [{min}, {max}]"),
            ));
        }
        out.push(Randomized { key: random_key, low: low.max(min), high: high.min(max) });
    }
    Ok(out)
}

/// Config overrides for a randomisation spec written as the CLIs take it:
/// `key=low:high[,key=low:high...]`, e.g. `friction=0.6:1.2,latency=0:0.02`.
/// Each range becomes the key's value (its middle) and `randomize_<key>`
/// (its half-width); the ranges are checked against the keys' bounds when
/// the env is created.
pub fn randomize_overrides(spec: &str) -> Result<Overrides, String> {
    let mut o = Overrides::new();
    for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let bad = || format!("--randomize {part:?}: expected KEY=LOW:HIGH, KEY one of {}", RANDOMIZABLE.join(", "));
        let (key, range) = part.split_once('=').ok_or_else(bad)?;
        let key = key.trim();
        if !RANDOMIZABLE.contains(&key) {
            return Err(bad());
        }
        let (lo, hi) = range.split_once(':').ok_or_else(bad)?;
        let (lo, hi): (f64, f64) = (lo.trim().parse().map_err(|_| bad())?, hi.trim().parse().map_err(|_| bad())?);
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(format!("--randomize {part:?}: LOW must be a number at most HIGH"));
        }
        o.insert(key.to_owned(), Value::Number((lo + hi) / 2.0));
        o.insert(format!("randomize_{key}"), Value::Number((hi - lo) / 2.0));
    }
    Ok(o)
}
