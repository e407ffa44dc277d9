//! The leg model: each leg is a planar five-bar linkage of two coaxial hip
//! motors, two upper links (0.115 m) and two lower links (0.2 m) meeting at
//! the foot. A leg pose is `(swing s, extension e)` in radians; the motor
//! angles follow the PMTG variant of the Minitaur leg model:
//!
//! ```text
//! left legs (0, 1):  m0 = pi/2 + s + e,  m1 = pi/2 - s + e
//! right legs (2, 3): m0 = pi/2 - s + e,  m1 = pi/2 + s + e
//! ```
//!
//! with `m0, m1` the leg's first and second motor (L, R) and the motor angle
//! convention "pi/2 = upper link horizontal, larger = foot lower". On every
//! leg the backward-pointing upper link (L on the left, R on the right) gets
//! `pi/2 + s + e` and the forward-pointing one `pi/2 - s + e`, so `s > 0`
//! rotates the whole leg about the hip moving the foot forward and `e > 0`
//! closes the links downwards (a longer leg). The motor gap is `pi - 2e`.
//!
//! Deviation: the reference clips swing to `[-pi/2 + 0.1, 3 pi/2 - 0.1]` for
//! front legs and the negated range for back legs (its back legs use the
//! opposite sign); with one sign convention for all legs this model clips
//! swing to `[-pi/2 + 0.1, pi/2 - 0.1]` on every leg.

use std::f64::consts::FRAC_PI_2;

/// Upper link, motor axis to knee (m).
pub const UPPER_LINK: f64 = 0.115;
/// Lower link, knee to foot (m).
pub const LOWER_LINK: f64 = 0.2;
/// Swing limits (rad).
pub const SWING_LIMIT: f64 = FRAC_PI_2 - 0.1;
/// Extension limits (rad): the motor gap `pi - 2e` stays in `[0.1, 2 pi - 0.1]`.
pub const EXTENSION_LIMIT: f64 = FRAC_PI_2 - 0.05;

/// Leg order: front-left, back-left, front-right, back-right.
pub const LEG_NAMES: [&str; 4] = ["front_left", "back_left", "front_right", "back_right"];

/// Whether leg `leg` (0..4) is on the left side.
pub fn is_left(leg: usize) -> bool {
    leg < 2
}

/// Whether leg `leg` is a front leg.
pub fn is_front(leg: usize) -> bool {
    leg.is_multiple_of(2)
}

/// Clips a leg pose to the model's limits.
pub fn clip_pose(swing: f64, extension: f64) -> (f64, f64) {
    (swing.clamp(-SWING_LIMIT, SWING_LIMIT), extension.clamp(-EXTENSION_LIMIT, EXTENSION_LIMIT))
}

/// `(forward link angle, backward link angle)` for a (clipped) leg pose.
pub fn link_angles(swing: f64, extension: f64) -> (f64, f64) {
    let (s, e) = clip_pose(swing, extension);
    (FRAC_PI_2 - s + e, FRAC_PI_2 + s + e)
}

/// Motor angles `[m0, m1]` (L, R) of leg `leg` for a leg pose.
pub fn motor_angles(leg: usize, swing: f64, extension: f64) -> [f64; 2] {
    let (front, back) = link_angles(swing, extension);
    if is_left(leg) { [back, front] } else { [front, back] }
}

/// The eight motor targets (motor order) of four leg poses
/// `[s0, e0, s1, e1, ...]`.
pub fn motor_targets(poses: &[f64; 8]) -> [f64; 8] {
    let mut t = [0.0; 8];
    for l in 0..4 {
        let m = motor_angles(l, poses[2 * l], poses[2 * l + 1]);
        t[2 * l] = m[0];
        t[2 * l + 1] = m[1];
    }
    t
}

/// The leg pose `(s, e)` of motor angles `[m0, m1]` (inverse of [`motor_angles`]
/// within the limits).
pub fn leg_pose(leg: usize, m: [f64; 2]) -> (f64, f64) {
    let (front, back) = if is_left(leg) { (m[1], m[0]) } else { (m[0], m[1]) };
    ((back - front) / 2.0, (back + front) / 2.0 - FRAC_PI_2)
}

/// Knee positions `(x, z)` relative to the hip (x forward, z up) of the
/// forward and backward chain for link angles `(front, back)`.
pub fn knees(front: f64, back: f64) -> ([f64; 2], [f64; 2]) {
    ([UPPER_LINK * front.sin(), UPPER_LINK * front.cos()], [-UPPER_LINK * back.sin(), UPPER_LINK * back.cos()])
}

/// The foot `(x, z)` relative to the hip for link angles `(front, back)`:
/// the lower intersection of the two lower-link circles around the knees.
pub fn foot(front: f64, back: f64) -> Option<[f64; 2]> {
    let (a, b) = knees(front, back);
    let (dx, dz) = (b[0] - a[0], b[1] - a[1]);
    let d = dx.hypot(dz);
    if !(1e-12..=2.0 * LOWER_LINK).contains(&d) {
        return None;
    }
    let h = (LOWER_LINK * LOWER_LINK - d * d / 4.0).sqrt();
    let (mx, mz) = ((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0);
    // The two intersections are mid +- h * perp; take the lower one.
    let (px, pz) = (-dz / d, dx / d);
    let p1 = [mx + h * px, mz + h * pz];
    let p2 = [mx - h * px, mz - h * pz];
    Some(if p1[1] < p2[1] { p1 } else { p2 })
}

/// The foot `(x, z)` relative to the hip for a leg pose.
pub fn foot_of_pose(swing: f64, extension: f64) -> Option<[f64; 2]> {
    let (f, b) = link_angles(swing, extension);
    foot(f, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neutral_pose_is_all_motors_at_half_pi_foot_0_164_below() {
        for leg in 0..4 {
            assert_eq!(motor_angles(leg, 0.0, 0.0), [FRAC_PI_2, FRAC_PI_2]);
        }
        let f = foot_of_pose(0.0, 0.0).unwrap();
        assert!(f[0].abs() < 1e-12);
        assert!((f[1] + 0.1636).abs() < 1e-4, "{f:?}"); // the facts: 0.164 m straight below
        // The knee angle 2.1834 rad of the facts: between the hip-to-knee and
        // knee-to-foot directions at this pose.
        let (k, _) = knees(FRAC_PI_2, FRAC_PI_2);
        let upper = [k[0], k[1]];
        let lower = [f[0] - k[0], f[1] - k[1]];
        let cos = (upper[0] * lower[0] + upper[1] * lower[1]) / (UPPER_LINK * LOWER_LINK);
        assert!((cos.acos() - 2.1834).abs() < 2e-3, "{}", cos.acos());
    }

    #[test]
    fn facts_formula_left_and_right() {
        let (s, e) = (0.3, 0.2);
        assert_eq!(motor_angles(0, s, e), [FRAC_PI_2 + s + e, FRAC_PI_2 - s + e]);
        assert_eq!(motor_angles(3, s, e), [FRAC_PI_2 - s + e, FRAC_PI_2 + s + e]);
    }

    #[test]
    fn conversion_round_trips() {
        for leg in 0..4 {
            for &s in &[-1.2, -0.4, 0.0, 0.25, 1.3] {
                for &e in &[-1.0, -0.2, 0.0, 0.5, 1.4] {
                    let (s2, e2) = leg_pose(leg, motor_angles(leg, s, e));
                    assert!((s2 - s).abs() < 1e-12 && (e2 - e).abs() < 1e-12, "leg {leg}: {s},{e} -> {s2},{e2}");
                }
            }
        }
        // Outside the limits the pose is clipped first.
        let (s, e) = leg_pose(1, motor_angles(1, 9.0, -9.0));
        assert!((s - SWING_LIMIT).abs() < 1e-12 && (e + EXTENSION_LIMIT).abs() < 1e-12);
    }

    #[test]
    fn swing_moves_the_foot_forward_and_extension_lowers_it() {
        let f0 = foot_of_pose(0.0, 0.0).unwrap();
        let fs = foot_of_pose(0.3, 0.0).unwrap();
        let fe = foot_of_pose(0.0, 0.3).unwrap();
        // A pure swing rotates the leg about the hip: same length, foot forward.
        assert!(fs[0] > 0.04 && (fs[0].hypot(fs[1]) - f0[0].hypot(f0[1])).abs() < 1e-9);
        assert!((fs[0].atan2(-fs[1]) - 0.3).abs() < 1e-9);
        assert!(fe[1] < f0[1] - 0.03 && fe[0].abs() < 1e-12);
    }
}
