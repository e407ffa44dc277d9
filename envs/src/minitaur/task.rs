//! The paper's task (section 4, "Training"): the target-speed profile, the
//! reward, and the random pushes, parsed once from the config. No physics:
//! the env asks it what the target is at a time, what a speed earns, and
//! which force acts on the chassis.

use std::f64::consts::TAU;

use pmtg_core::config::Config;
use pmtg_core::error::EnvError;
use pmtg_core::rng::Rng;

use super::settings::invalid;

/// The speed profile, the reward's width and the push distribution.
#[derive(Debug, Clone)]
pub struct Task {
    /// Largest target speed (m/s).
    pub v_max: f64,
    /// The reward's width (m/s): `sigma_ratio * v_max`.
    pub sigma: f64,
    /// Episode length (s).
    pub episode: f64,
    /// `ramp_up_start`, `ramp_up_end`, `ramp_down_start`, `ramp_down_end` (fractions of the episode).
    pub knots: [f64; 4],
    /// Random pushes on or off.
    pub pushes: bool,
    /// Pushes per episode.
    pub push_count: usize,
    /// Largest vertical push force (N, either sign).
    pub push_vertical: f64,
    /// Largest horizontal push force (N, random direction).
    pub push_horizontal: f64,
    /// Push duration range (s).
    pub push_duration: (f64, f64),
    /// `self_contact_cost`: reward per newton of link-link contact force
    /// taken off each step (0: the paper's reward).
    pub contact_cost: f64,
    /// `heading_cost`: reward per radian of |yaw| taken off each step (0: the
    /// paper's reward).
    pub heading_cost: f64,
}

/// One push: a constant force on the chassis over `[start, end)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Push {
    /// Start time (s).
    pub start: f64,
    /// End time (s).
    pub end: f64,
    /// World-frame force (N).
    pub force: [f64; 3],
}

impl Task {
    /// The task of a resolved `minitaur` config; refuses decreasing knots and
    /// a push duration range that is upside down, naming the key.
    pub fn from_config(c: &Config) -> Result<Self, EnvError> {
        let knots = [
            c.number("ramp_up_start"),
            c.number("ramp_up_end"),
            c.number("ramp_down_start"),
            c.number("ramp_down_end"),
        ];
        let names = ["ramp_up_start", "ramp_up_end", "ramp_down_start", "ramp_down_end"];
        for k in 1..4 {
            if knots[k] < knots[k - 1] {
                return Err(invalid(
                    names[k],
                    format!("{} is before {} = {}; the knots must not decrease", knots[k], names[k - 1], knots[k - 1]),
                ));
            }
        }
        let (dmin, dmax) = (c.number("push_duration_min"), c.number("push_duration_max"));
        if dmax < dmin {
            return Err(invalid("push_duration_max", format!("{dmax} is below push_duration_min = {dmin}")));
        }
        let v_max = c.number("v_max");
        Ok(Self {
            v_max,
            sigma: c.number("sigma_ratio") * v_max,
            episode: c.number("episode_seconds"),
            knots,
            pushes: c.flag("pushes"),
            push_count: c.integer("push_count") as usize,
            push_vertical: c.number("push_vertical_max"),
            push_horizontal: c.number("push_horizontal_max"),
            push_duration: (dmin, dmax),
            contact_cost: c.number("self_contact_cost"),
            heading_cost: c.number("heading_cost"),
        })
    }

    /// The target speed at episode time `t`: 0, a linear ramp to `v_max`, a
    /// hold, a linear ramp back to 0.
    pub fn target_speed(&self, t: f64) -> f64 {
        let k = self.knots.map(|f| f * self.episode);
        let ramp = |a: f64, b: f64| {
            if b > a {
                ((t - a) / (b - a)).clamp(0.0, 1.0)
            } else if t >= a {
                1.0
            } else {
                0.0
            }
        };
        self.v_max * (ramp(k[0], k[1]) - ramp(k[2], k[3]))
    }

    /// The reward for forward speed `v` at target `v_t`: `v_max exp(-(v - v_t)^2 / (2 sigma^2))`.
    pub fn reward(&self, v: f64, v_t: f64) -> f64 {
        self.v_max * (-(v - v_t).powi(2) / (2.0 * self.sigma * self.sigma)).exp()
    }

    /// The training term `self_contact_cost` takes off a step's reward for a
    /// link-link contact force of `force` N.
    pub fn contact_penalty(&self, force: f64) -> f64 {
        self.contact_cost * force
    }

    /// The training term `heading_cost` takes off a step's reward for a
    /// chassis heading of `yaw` rad (0 facing +x, the way the speed counts).
    pub fn heading_penalty(&self, yaw: f64) -> f64 {
        self.heading_cost * yaw.abs()
    }

    /// This episode's pushes into `out` (cleared first), sorted by start; five
    /// draws per push from `rng` (start, duration, direction, horizontal and
    /// vertical force), none when pushes are off.
    pub fn sample_pushes(&self, rng: &mut Rng, out: &mut Vec<Push>) {
        out.clear();
        if !self.pushes {
            return;
        }
        for _ in 0..self.push_count {
            let start = rng.range(0.0, self.episode);
            let duration = rng.range(self.push_duration.0, self.push_duration.1);
            let angle = rng.range(0.0, TAU);
            let horizontal = rng.range(0.0, self.push_horizontal);
            let vertical = rng.range(-self.push_vertical, self.push_vertical);
            let force = [horizontal * angle.cos(), horizontal * angle.sin(), vertical];
            out.push(Push { start, end: start + duration, force });
        }
        out.sort_by(|a, b| a.start.total_cmp(&b.start));
    }
}

/// Frequency band (Hz) of the chassis shake's tones.
pub const SHAKE_BAND: (f64, f64) = (1.5, 8.0);
/// Frequency band (Hz) of the fore-aft surge's tones: about the 1 Hz the
/// reference's chassis surges at in its shipped 2 ms step (docs/fidelity.md,
/// session 15: spectral peaks at 0.9-1.2 Hz).
pub const SURGE_BAND: (f64, f64) = (0.6, 1.6);
/// Tones per axis of the chassis shake (and of the surge).
pub const SHAKE_TONES: usize = 3;
/// [`Tone::axis`] of the surge: a world-x force, not a torque.
pub const SURGE_AXIS: usize = 2;

/// One tone of the chassis shake: a unit sinusoid about one chassis axis,
/// or along world x for the surge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tone {
    /// 0: roll torque (chassis x), 1: pitch torque (chassis y), 2
    /// ([`SURGE_AXIS`]): surge force (world x).
    pub axis: usize,
    /// Frequency (Hz).
    pub frequency: f64,
    /// Phase (rad).
    pub phase: f64,
}

/// This episode's shake tones into `out` (cleared first): [`SHAKE_TONES`]
/// per disturbed axis (`rms` > 0; roll torque, pitch torque, then the
/// surge force), two draws each (frequency in [`SHAKE_BAND`], or
/// [`SURGE_BAND`] for the surge, then phase), so an undisturbed episode
/// draws nothing and a surge-free one draws what it drew before the surge
/// existed.
pub fn sample_shake(rng: &mut Rng, rms: [f64; 3], out: &mut Vec<Tone>) {
    out.clear();
    for axis in (0..3).filter(|&a| rms[a] > 0.0) {
        let band = if axis == SURGE_AXIS { SURGE_BAND } else { SHAKE_BAND };
        for _ in 0..SHAKE_TONES {
            let frequency = rng.range(band.0, band.1);
            let phase = rng.range(0.0, TAU);
            out.push(Tone { axis, frequency, phase });
        }
    }
}

/// One axis' tones at time `t`, scaled so that the axis' RMS is `rms`.
fn tones_at(tones: &[Tone], axis: usize, rms: f64, t: f64) -> f64 {
    // A sum of n unit sinusoids of distinct frequencies has RMS sqrt(n / 2).
    let unit = (2.0 / SHAKE_TONES as f64).sqrt();
    // Accumulated from +0.0 in tone order, exactly as the shake was summed
    // before the surge existed, so a shake-only episode keeps its bits.
    tones
        .iter()
        .filter(|tone| tone.axis == axis)
        .fold(0.0, |acc, tone| acc + rms * unit * (TAU * tone.frequency * t + tone.phase).sin())
}

/// The shake torque (N m, chassis frame) at time `t`: the roll and pitch
/// tones summed and scaled so that each axis' RMS is its `rms`.
pub fn shake_at(tones: &[Tone], rms: [f64; 3], t: f64) -> [f64; 3] {
    [tones_at(tones, 0, rms[0], t), tones_at(tones, 1, rms[1], t), 0.0]
}

/// The surge force (N, world frame: along x only) at time `t`, of RMS
/// `rms[SURGE_AXIS]`.
pub fn surge_at(tones: &[Tone], rms: [f64; 3], t: f64) -> [f64; 3] {
    [tones_at(tones, SURGE_AXIS, rms[SURGE_AXIS], t), 0.0, 0.0]
}

/// The sum of the pushes acting at time `t`.
pub fn push_at(pushes: &[Push], t: f64) -> [f64; 3] {
    let mut f = [0.0; 3];
    for p in pushes.iter().filter(|p| t >= p.start && t < p.end) {
        for (a, b) in f.iter_mut().zip(p.force) {
            *a += b;
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shake_has_its_rms_on_its_axes_and_draws_nothing_when_off() {
        let mut tones = Vec::new();
        let mut rng = Rng::new(9);
        sample_shake(&mut rng, [0.0, 0.0, 0.0], &mut tones);
        assert!(tones.is_empty());
        assert_eq!(rng.next_u64(), Rng::new(9).next_u64(), "no shake, no draws");
        sample_shake(&mut rng, [0.0, 2.0, 0.0], &mut tones);
        assert_eq!(tones.len(), SHAKE_TONES);
        assert!(tones.iter().all(|t| t.axis == 1 && (SHAKE_BAND.0..=SHAKE_BAND.1).contains(&t.frequency)));
        let n = 200_000;
        let (mut sq, mut other) = (0.0, 0.0f64);
        for k in 0..n {
            let tau = shake_at(&tones, [0.0, 2.0, 0.0], k as f64 * 0.002);
            sq += tau[1] * tau[1];
            other = other.max(tau[0].abs()).max(tau[2].abs());
        }
        let rms = (sq / f64::from(n)).sqrt();
        assert!((rms - 2.0).abs() < 0.1, "rms {rms}");
        assert_eq!(other, 0.0);
    }

    #[test]
    fn the_surge_is_a_world_x_force_of_its_rms_in_its_band_and_leaves_the_shake_draws_alone() {
        let (mut shake_only, mut both) = (Vec::new(), Vec::new());
        let (mut a, mut b) = (Rng::new(4), Rng::new(4));
        sample_shake(&mut a, [1.0, 2.0, 0.0], &mut shake_only);
        sample_shake(&mut b, [1.0, 2.0, 5.0], &mut both);
        assert_eq!(both[..2 * SHAKE_TONES], shake_only[..], "the roll and pitch tones are drawn first, as before");
        let surge = &both[2 * SHAKE_TONES..];
        assert_eq!(surge.len(), SHAKE_TONES);
        assert!(surge.iter().all(|t| t.axis == SURGE_AXIS && (SURGE_BAND.0..=SURGE_BAND.1).contains(&t.frequency)));
        let n = 400_000;
        let mut sq = 0.0;
        for k in 0..n {
            let t = k as f64 * 0.002;
            let f = surge_at(&both, [1.0, 2.0, 5.0], t);
            sq += f[0] * f[0];
            assert_eq!((f[1], f[2]), (0.0, 0.0));
            assert_eq!(
                shake_at(&both, [1.0, 2.0, 5.0], t),
                shake_at(&shake_only, [1.0, 2.0, 0.0], t),
                "the surge adds no torque"
            );
        }
        let rms = (sq / f64::from(n)).sqrt();
        assert!((rms - 5.0).abs() < 0.3, "rms {rms}");
        assert_eq!(surge_at(&shake_only, [1.0, 2.0, 0.0], 1.0), [0.0; 3]);
    }
}
