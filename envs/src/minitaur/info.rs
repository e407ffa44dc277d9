//! The `minitaur` info row: its layout (the spec's `info_keys`) and how one
//! control step fills it. Every value is finite (a non-finite reading is
//! written as 0 and the step is flagged by `physics_error`).

use super::randomize::Randomized;
use super::robot::{Robot, body_names};

/// The info keys every `minitaur` env has, in order; body poses and the
/// episode's randomised values follow when configured.
pub const INFO_KEYS: [&str; 22] = [
    "forward_speed",
    "target_speed",
    "tg_frequency",
    "tg_amplitude",
    "tg_height",
    "tg_phase",
    "swing_0",
    "swing_1",
    "swing_2",
    "swing_3",
    "extension_0",
    "extension_1",
    "extension_2",
    "extension_3",
    "body_height",
    "push_force",
    "fell",
    "physics_error",
    "loop_gap_max",
    "distance",
    "yaw",
    "self_contact_force",
];

/// What one control step did, for the info row.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct StepRecord {
    /// The leg poses commanded (swing, extension per leg).
    pub u: [f64; 8],
    /// The TG parameters applied (frequency, amplitude, height).
    pub params: [f64; 3],
    /// Forward speed over the step (m/s).
    pub speed: f64,
    /// The push force at the step's last physics step (N).
    pub push: [f64; 3],
    /// The robot fell.
    pub fell: bool,
    /// The physics state stopped being finite.
    pub error: bool,
}

/// What the row needs from the env beside the robot and the step.
#[derive(Debug)]
pub(crate) struct Moment<'a> {
    /// The target speed now.
    pub target_speed: f64,
    /// The TG's phase now.
    pub tg_phase: f64,
    /// This episode's randomised values, written last.
    pub drawn: &'a [f64],
    /// Body poses, foot positions and the push vector are in the row.
    pub poses: bool,
}

/// The info keys of an env with body poses on or off and these randomised keys.
pub fn info_keys(poses: bool, randomized: &[Randomized]) -> Vec<String> {
    let mut keys: Vec<String> = INFO_KEYS.iter().map(|k| (*k).to_owned()).collect();
    if poses {
        for body in body_names() {
            for f in ["px", "py", "pz", "qx", "qy", "qz", "qw"] {
                keys.push(format!("pose_{body}_{f}"));
            }
        }
        for l in 0..4 {
            for f in ["x", "y", "z"] {
                keys.push(format!("foot_{l}_{f}"));
            }
        }
        keys.extend(["push_x", "push_y", "push_z"].map(String::from));
    }
    for r in randomized {
        keys.push(format!("episode_{}", r.key.name()));
    }
    keys
}

/// Fills one info row (as long as the spec's `info_keys`).
pub(crate) fn write(info: &mut [f32], robot: &Robot, r: &StepRecord, at: &Moment<'_>) {
    let base = robot.base_position();
    let gaps = robot.foot_gaps();
    let (u, params) = (&r.u, &r.params);
    let head = [
        r.speed,
        at.target_speed,
        params[0],
        params[1],
        params[2],
        at.tg_phase,
        u[0],
        u[2],
        u[4],
        u[6],
        u[1],
        u[3],
        u[5],
        u[7],
        base[2],
        r.push.iter().map(|f| f * f).sum::<f64>().sqrt(),
        f64::from(u8::from(r.fell)),
        f64::from(u8::from(r.error)),
        gaps.iter().copied().fold(0.0, f64::max),
        base[0],
        robot.yaw(),
        if r.error { 0.0 } else { robot.self_contact_force() },
    ];
    for (slot, v) in info.iter_mut().zip(head) {
        *slot = if v.is_finite() { v as f32 } else { 0.0 };
    }
    let extra = info.len() - at.drawn.len();
    for (slot, v) in info[extra..].iter_mut().zip(at.drawn) {
        *slot = *v as f32;
    }
    if at.poses && !r.error {
        let poses = robot.body_poses();
        let feet = robot.foot_positions();
        let values = poses.iter().flatten().chain(feet.iter().flatten()).chain(r.push.iter());
        for (slot, v) in info[INFO_KEYS.len()..].iter_mut().zip(values) {
            *slot = *v as f32;
        }
    }
}
