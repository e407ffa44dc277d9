//! Trajectory generators (TGs): stateful open-loop modules whose parameters
//! the policy sets every control step (the paper's Fig. 1).
//!
//! The phase follows the paper's appendix, equation (1):
//! `phi_t = phi_{t-1} + 2 pi f dt  mod 2 pi`.

use std::f64::consts::TAU;

/// One parameter a policy modulates, with its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct TgParam {
    /// Name used in the action spec, e.g. "tg_amplitude_x".
    pub name: &'static str,
    /// Lower bound.
    pub low: f32,
    /// Upper bound.
    pub high: f32,
}

/// A stateful trajectory generator.
pub trait TrajectoryGenerator: Send + std::fmt::Debug {
    /// The parameters the policy sets every step, in action order.
    fn params(&self) -> &[TgParam];
    /// Number of output values (`u_tg`'s length).
    fn output_dim(&self) -> usize;
    /// Returns the internal state to its start (phase 0).
    fn reset(&mut self);
    /// Advances the internal state by one control step of `dt` seconds using
    /// `params` (already within bounds) and writes `u_tg` into `out`.
    fn step(&mut self, params: &[f64], dt: f64, out: &mut [f64]);
    /// The current phase in `[0, 2 pi)`.
    fn phase(&self) -> f64;
    /// Writes the state a step changes (for snapshots).
    fn save(&self, w: &mut crate::snapshot::Writer);
    /// Reads what [`TrajectoryGenerator::save`] wrote.
    fn load(&mut self, r: &mut crate::snapshot::Reader<'_>) -> Result<(), crate::error::EnvError>;
}

/// A phase read from a snapshot: finite and in `[0, 2 pi)`.
fn phase_from(r: &mut crate::snapshot::Reader<'_>) -> Result<f64, crate::error::EnvError> {
    let p = r.f64()?;
    if !(0.0..TAU).contains(&p) {
        return Err(crate::snapshot::bad(format!("TG phase {p} is outside [0, 2 pi)")));
    }
    Ok(p)
}

/// Appendix equation (1): the next phase for frequency `f` (Hz) over `dt` seconds.
pub fn advance_phase(phase: f64, frequency: f64, dt: f64) -> f64 {
    let next = (phase + TAU * frequency * dt).rem_euclid(TAU);
    // rem_euclid can round up to exactly TAU for tiny negative inputs.
    if next >= TAU { 0.0 } else { next }
}

/// The figure-eight TG of the paper's synthetic problem:
/// `u_tg = [a_x sin(phi), (a_y / 2) sin(phi) cos(phi)]`, with `phi = 2 pi t`
/// advancing at a fixed frequency (the paper does not let the policy change it).
/// Parameters: `a_x`, `a_y`.
#[derive(Debug, Clone)]
pub struct FigureEightTg {
    frequency: f64,
    phase: f64,
    params: [TgParam; 2],
}

impl FigureEightTg {
    /// A TG whose phase turns once per `1 / frequency` seconds, amplitudes in
    /// `[-max_amplitude, max_amplitude]`.
    pub fn new(frequency: f64, max_amplitude: f32) -> Self {
        Self {
            frequency,
            phase: 0.0,
            params: [
                TgParam { name: "tg_amplitude_x", low: -max_amplitude, high: max_amplitude },
                TgParam { name: "tg_amplitude_y", low: -max_amplitude, high: max_amplitude },
            ],
        }
    }

    /// The curve at phase `phi` for amplitudes `(a_x, a_y)`.
    pub fn curve(phi: f64, a_x: f64, a_y: f64) -> [f64; 2] {
        [a_x * phi.sin(), 0.5 * a_y * phi.sin() * phi.cos()]
    }
}

impl TrajectoryGenerator for FigureEightTg {
    fn params(&self) -> &[TgParam] {
        &self.params
    }
    fn output_dim(&self) -> usize {
        2
    }
    fn reset(&mut self) {
        self.phase = 0.0;
    }
    fn step(&mut self, params: &[f64], dt: f64, out: &mut [f64]) {
        self.phase = advance_phase(self.phase, self.frequency, dt);
        out.copy_from_slice(&Self::curve(self.phase, params[0], params[1]));
    }
    fn phase(&self) -> f64 {
        self.phase
    }
    fn save(&self, w: &mut crate::snapshot::Writer) {
        w.f64(self.phase);
    }
    fn load(&mut self, r: &mut crate::snapshot::Reader<'_>) -> Result<(), crate::error::EnvError> {
        self.phase = phase_from(r)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn phase_wraps_into_zero_two_pi() {
        assert!((advance_phase(0.0, 1.0, 0.25) - PI / 2.0).abs() < 1e-15);
        assert!((advance_phase(1.5 * PI, 1.0, 0.75) - PI).abs() < 1e-12); // 3 pi = pi (mod 2 pi)
        assert_eq!(advance_phase(0.0, 0.0, 0.01), 0.0);
        assert!(advance_phase(-1e-18, 0.0, 0.01) < TAU);
    }

    #[test]
    fn figure_eight_matches_the_paper_at_hand_computed_points() {
        // f = 1 Hz, dt = 0.125 s: one eighth of a turn per step.
        let mut tg = FigureEightTg::new(1.0, 1.0);
        let mut out = [0.0; 2];
        tg.step(&[0.8, 0.6], 0.125, &mut out); // phi = pi/4
        assert!((out[0] - 0.8 * (PI / 4.0).sin()).abs() < 1e-12);
        assert!((out[1] - 0.3 * 0.5).abs() < 1e-12); // (a_y/2) sin cos = 0.3 * 0.5
        tg.step(&[0.8, 0.6], 0.125, &mut out); // phi = pi/2
        assert!((out[0] - 0.8).abs() < 1e-12 && out[1].abs() < 1e-12);
        for _ in 0..6 {
            tg.step(&[0.8, 0.6], 0.125, &mut out);
        }
        assert!(tg.phase() < 1e-9 || (TAU - tg.phase()) < 1e-9, "full turn, phase {}", tg.phase());
        tg.reset();
        assert_eq!(tg.phase(), 0.0);
    }
}

/// Per-leg phase offsets (fractions of a cycle) in the leg order
/// front-left, back-left, front-right, back-right.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gait {
    /// Name, e.g. "walk".
    pub name: &'static str,
    /// `delta_phi_leg / 2 pi` per leg.
    pub offsets: [f64; 4],
}

/// The gaits the leg TG knows: `walk` (the paper's walking/running phases,
/// one leg a quarter period after the other), `trot`, `bound` (front pair in
/// phase, back pair half a period later), `pace`, `pronk`.
pub const GAITS: [Gait; 5] = [
    Gait { name: "walk", offsets: [0.0, 0.25, 0.5, 0.75] },
    Gait { name: "trot", offsets: [0.0, 0.5, 0.5, 0.0] },
    Gait { name: "bound", offsets: [0.0, 0.5, 0.0, 0.5] },
    Gait { name: "pace", offsets: [0.0, 0.0, 0.5, 0.5] },
    Gait { name: "pronk", offsets: [0.0, 0.0, 0.0, 0.0] },
];

/// The gait called `name`.
pub fn gait(name: &str) -> Option<Gait> {
    GAITS.iter().copied().find(|g| g.name == name)
}

/// The constants of the leg TG (appendix eq. 2): swing centre `C_s`,
/// extension amplitude `A_e`, extension difference `theta`, swing fraction `beta`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegTgConstants {
    /// `C_s`, the swing centre (rad).
    pub swing_center: f64,
    /// `A_e`, the extension amplitude (rad): ground clearance in swing.
    pub extension_amplitude: f64,
    /// `theta`, the extension difference between the ends of swing and stance (rad).
    pub extension_difference: f64,
    /// `beta`, the fraction of a cycle spent in swing, in (0, 1).
    pub swing_fraction: f64,
}

/// The warped leg time `t'` of appendix eq. 3 for a leg phase in `[0, 2 pi)`.
///
/// As printed, the first branch is taken for `phi < 2 pi beta`; then `t'` is
/// continuous only for `beta = 1/2`. With the branch point at
/// `2 pi (1 - beta)` (used here) both branches meet at `t' = pi`: stance is
/// `t'` in `[0, pi)` and lasts `1 - beta` of the cycle, swing is `t'` in
/// `[pi, 2 pi)` and lasts `beta`, matching "beta defines the proportion of
/// the duration of the swing phase". The two readings agree at `beta = 1/2`.
pub fn warped_leg_time(phi_leg: f64, beta: f64) -> f64 {
    if phi_leg < TAU * (1.0 - beta) { phi_leg / (2.0 * (1.0 - beta)) } else { TAU - (TAU - phi_leg) / (2.0 * beta) }
}

/// The paper's leg trajectory generator (appendix): one phase
/// `phi_t = phi_{t-1} + 2 pi f dt mod 2 pi`, per-leg phases
/// `phi_leg = phi + delta_phi_leg mod 2 pi` from the gait, and per leg
/// `S = C_s + alpha cos t'`, `E = h + A_e sin t' + theta cos t'`.
/// Parameters: the policy sets `f` (Hz), `alpha` (rad), `h` (rad) every
/// step as deltas from a nominal `(f0, alpha0, h0)` (the pre-optimised
/// open-loop gait), so a policy that outputs zero runs the nominal gait; the
/// sums are clamped to `f` in `[0, f_max]`, `alpha` in `[0, min(alpha_max, alpha_cap)]`, `h`
/// in `h_range` and within `h_band` of `h0`.
/// Output: `[S_0, E_0, S_1, E_1, S_2, E_2, S_3, E_3]` in leg order FL, BL, FR, BR.
#[derive(Debug, Clone)]
pub struct LegTg {
    constants: LegTgConstants,
    gait: Gait,
    phase: f64,
    params: [TgParam; 3],
    nominal: [f64; 3],
    limits: [(f64, f64); 3],
    applied: [f64; 3],
}

/// The nominal TG parameters and their ranges (see [`LegTg`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegTgParams {
    /// Nominal `(f0, alpha0, h0)`.
    pub nominal: [f64; 3],
    /// Largest frequency (Hz).
    pub f_max: f32,
    /// Largest amplitude (rad).
    pub alpha_max: f32,
    /// Walking-height range (rad).
    pub h_range: (f32, f32),
    /// The applied amplitude is clamped to at most this (rad; `alpha_max`
    /// for no cap below the range); the deltas' bounds stay half the range.
    pub alpha_cap: f32,
    /// The applied height is clamped to within this of the nominal `h0`
    /// (rad; at least the range's width for no band); the deltas' bounds
    /// stay half the range.
    pub h_band: f64,
}

impl LegTg {
    /// A TG with the given constants, gait and nominal parameters. The
    /// policy's deltas are bounded by half of each parameter's range.
    pub fn new(constants: LegTgConstants, gait: Gait, p: LegTgParams) -> Self {
        let half = [p.f_max / 2.0, p.alpha_max / 2.0, (p.h_range.1 - p.h_range.0) / 2.0];
        let mut limits = [
            (0.0, f64::from(p.f_max)),
            (0.0, f64::from(p.alpha_max.min(p.alpha_cap))),
            (f64::from(p.h_range.0), f64::from(p.h_range.1)),
        ];
        let nominal: [f64; 3] = std::array::from_fn(|i| p.nominal[i].clamp(limits[i].0, limits[i].1));
        // The height band narrows the range around the (clamped) nominal; a
        // band at least the range's width leaves it as it is.
        limits[2] = (limits[2].0.max(nominal[2] - p.h_band), limits[2].1.min(nominal[2] + p.h_band));
        Self {
            constants,
            gait,
            phase: 0.0,
            params: [
                TgParam { name: "tg_frequency_delta", low: -half[0], high: half[0] },
                TgParam { name: "tg_amplitude_delta", low: -half[1], high: half[1] },
                TgParam { name: "tg_height_delta", low: -half[2], high: half[2] },
            ],
            nominal,
            limits,
            applied: nominal,
        }
    }

    /// The `(f, alpha, h)` used by the last step (nominal after a reset).
    pub fn applied(&self) -> [f64; 3] {
        self.applied
    }

    /// The nominal `(f0, alpha0, h0)`.
    pub fn nominal(&self) -> [f64; 3] {
        self.nominal
    }

    /// The constants.
    pub fn constants(&self) -> &LegTgConstants {
        &self.constants
    }

    /// The gait.
    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// Appendix eq. 2 for one leg phase: `(S, E)`.
    pub fn leg_output(&self, phi_leg: f64, alpha: f64, h: f64) -> (f64, f64) {
        let c = &self.constants;
        let t = warped_leg_time(phi_leg, c.swing_fraction);
        (c.swing_center + alpha * t.cos(), h + c.extension_amplitude * t.sin() + c.extension_difference * t.cos())
    }
}

impl TrajectoryGenerator for LegTg {
    fn params(&self) -> &[TgParam] {
        &self.params
    }
    fn output_dim(&self) -> usize {
        8
    }
    fn reset(&mut self) {
        self.phase = 0.0;
        self.applied = self.nominal;
    }
    fn step(&mut self, params: &[f64], dt: f64, out: &mut [f64]) {
        self.applied = std::array::from_fn(|i| (self.nominal[i] + params[i]).clamp(self.limits[i].0, self.limits[i].1));
        let [f, alpha, h] = self.applied;
        self.phase = advance_phase(self.phase, f, dt);
        for leg in 0..4 {
            let phi_leg = (self.phase + TAU * self.gait.offsets[leg]).rem_euclid(TAU);
            let (s, e) = self.leg_output(phi_leg, alpha, h);
            out[2 * leg] = s;
            out[2 * leg + 1] = e;
        }
    }
    fn phase(&self) -> f64 {
        self.phase
    }
    fn save(&self, w: &mut crate::snapshot::Writer) {
        w.f64(self.phase);
        w.f64s(&self.applied);
    }
    fn load(&mut self, r: &mut crate::snapshot::Reader<'_>) -> Result<(), crate::error::EnvError> {
        self.phase = phase_from(r)?;
        let a = r.f64s_exact(3, "TG parameters")?;
        self.applied = [a[0], a[1], a[2]];
        Ok(())
    }
}

#[cfg(test)]
mod leg_tg_tests {
    use super::*;
    use std::f64::consts::PI;

    const C: LegTgConstants =
        LegTgConstants { swing_center: 0.1, extension_amplitude: 0.3, extension_difference: 0.05, swing_fraction: 0.5 };
    const P0: LegTgParams = LegTgParams {
        nominal: [0.0; 3],
        f_max: 3.0,
        alpha_max: 1.0,
        h_range: (-0.5, 1.0),
        alpha_cap: 1.0,
        h_band: 1.5,
    };

    #[test]
    fn warped_time_matches_the_appendix_at_beta_one_half_and_is_continuous() {
        // beta = 1/2: t' = phi in both readings.
        for phi in [0.0, 0.3, PI, 4.0, 6.2] {
            assert!((warped_leg_time(phi, 0.5) - phi).abs() < 1e-12);
        }
        // beta = 0.25: stance (t' < pi) lasts 3/4 of the cycle, swing 1/4.
        assert!((warped_leg_time(1.5 * PI, 0.25) - PI).abs() < 1e-12);
        assert!((warped_leg_time(0.75 * PI, 0.25) - PI / 2.0).abs() < 1e-12);
        assert!((warped_leg_time(1.75 * PI, 0.25) - 1.5 * PI).abs() < 1e-12);
        for beta in [0.1, 0.25, 0.5, 0.7, 0.9] {
            let knot = TAU * (1.0 - beta);
            let (l, r) = (warped_leg_time(knot - 1e-9, beta), warped_leg_time(knot, beta));
            assert!((l - r).abs() < 1e-6 && (r - PI).abs() < 1e-12, "beta {beta}: {l} vs {r}");
            let mut prev = -1.0;
            for k in 0..1000 {
                let t = warped_leg_time(TAU * k as f64 / 1000.0, beta);
                assert!(t > prev, "t' is increasing");
                prev = t;
            }
        }
    }

    #[test]
    fn leg_tg_matches_hand_computed_points() {
        let mut tg = LegTg::new(C, gait("walk").unwrap(), P0);
        let mut out = [0.0; 8];
        // f = 1 Hz, dt = 0.125 s: phi = pi/4.
        tg.step(&[1.0, 0.4, 0.2], 0.125, &mut out);
        let s0 = 0.1 + 0.4 * (PI / 4.0).cos();
        let e0 = 0.2 + 0.3 * (PI / 4.0).sin() + 0.05 * (PI / 4.0).cos();
        assert!((out[0] - s0).abs() < 1e-12 && (out[1] - e0).abs() < 1e-12, "{out:?}");
        // Back-left leg: phi + pi/2 = 3 pi/4.
        let s1 = 0.1 + 0.4 * (0.75 * PI).cos();
        let e1 = 0.2 + 0.3 * (0.75 * PI).sin() + 0.05 * (0.75 * PI).cos();
        assert!((out[2] - s1).abs() < 1e-12 && (out[3] - e1).abs() < 1e-12);
        // Back-right leg: phi + 3 pi / 2 = 7 pi / 4.
        assert!((out[6] - (0.1 + 0.4 * (1.75 * PI).cos())).abs() < 1e-12);
        assert!((tg.phase() - PI / 4.0).abs() < 1e-12);
    }

    #[test]
    fn zero_frequency_and_amplitude_hold_the_stance() {
        let mut tg = LegTg::new(C, gait("bound").unwrap(), P0);
        let mut out = [0.0; 8];
        for _ in 0..10 {
            tg.step(&[0.0, 0.0, 0.2], 0.01, &mut out);
        }
        // phi stays 0: t' = 0 on legs 0 and 2, t' = pi on legs 1 and 3 (bound offsets 0, .5, 0, .5).
        assert_eq!(tg.phase(), 0.0);
        assert!((out[1] - (0.2 + 0.05)).abs() < 1e-12 && (out[3] - (0.2 - 0.05)).abs() < 1e-12, "{out:?}");
        assert!(out.iter().step_by(2).all(|s| (s - 0.1).abs() < 1e-12));
    }

    #[test]
    fn the_amplitude_cap_clamps_the_sum_and_keeps_the_deltas_bounds() {
        let p = LegTgParams { nominal: [1.5, 0.3, 0.1], alpha_cap: 0.35, ..P0 };
        let mut tg = LegTg::new(C, gait("walk").unwrap(), p);
        assert_eq!(tg.params()[1].high, 0.5, "the delta's bound is still half the range");
        let mut out = [0.0; 8];
        tg.step(&[0.0, 0.5, 0.0], 0.01, &mut out);
        assert!((tg.applied()[1] - f64::from(0.35f32)).abs() < 1e-12, "{:?}", tg.applied());
        tg.step(&[0.0, -0.5, 0.0], 0.01, &mut out);
        assert_eq!(tg.applied()[1], 0.0, "down to 0 as without a cap");
        // A cap above alpha_max changes nothing.
        let wide = LegTg::new(C, gait("walk").unwrap(), LegTgParams { alpha_cap: 9.0, ..P0 });
        assert_eq!(wide.limits, LegTg::new(C, gait("walk").unwrap(), P0).limits);
    }

    #[test]
    fn the_height_band_clamps_the_height_around_the_nominal_and_keeps_the_deltas_bounds() {
        let p = LegTgParams { nominal: [1.5, 0.3, 0.1], h_band: 0.05, ..P0 };
        let mut tg = LegTg::new(C, gait("walk").unwrap(), p);
        assert_eq!(tg.params()[2].high, 0.75, "the delta's bound is still half the range");
        let mut out = [0.0; 8];
        tg.step(&[0.0, 0.0, 0.3], 0.01, &mut out);
        assert!((tg.applied()[2] - 0.15).abs() < 1e-12, "{:?}", tg.applied());
        tg.step(&[0.0, 0.0, -0.75], 0.01, &mut out);
        assert!((tg.applied()[2] - 0.05).abs() < 1e-12, "{:?}", tg.applied());
        tg.step(&[0.0, 0.0, 0.02], 0.01, &mut out);
        assert!((tg.applied()[2] - 0.12).abs() < 1e-12, "inside the band the delta is applied as it is");
        // The band never reaches past the range: a nominal at the range's edge keeps it.
        let edge = LegTg::new(C, gait("walk").unwrap(), LegTgParams { nominal: [1.5, 0.3, 0.98], h_band: 0.05, ..P0 });
        assert_eq!(edge.limits[2].1, 1.0);
        // A band of the range's width changes nothing.
        let wide = LegTg::new(C, gait("walk").unwrap(), LegTgParams { nominal: [1.5, 0.3, -0.5], ..P0 });
        assert_eq!(
            wide.limits,
            LegTg::new(C, gait("walk").unwrap(), LegTgParams { nominal: [1.5, 0.3, -0.5], h_band: 9.0, ..P0 }).limits
        );
        assert_eq!(wide.limits[2], (-0.5, 1.0));
    }

    #[test]
    fn the_policy_sets_deltas_from_the_nominal_clamped_to_the_ranges() {
        let p = LegTgParams { nominal: [1.5, 0.3, 0.1], ..P0 };
        let mut tg = LegTg::new(C, gait("walk").unwrap(), p);
        assert_eq!(tg.applied(), [1.5, 0.3, 0.1]);
        let names: Vec<_> = tg.params().iter().map(|p| (p.name, p.low, p.high)).collect();
        assert_eq!(
            names,
            [("tg_frequency_delta", -1.5, 1.5), ("tg_amplitude_delta", -0.5, 0.5), ("tg_height_delta", -0.75, 0.75)]
        );
        let mut out = [0.0; 8];
        tg.step(&[0.5, -0.1, 0.2], 0.01, &mut out);
        let a = tg.applied();
        assert!((a[0] - 2.0).abs() < 1e-12 && (a[1] - 0.2).abs() < 1e-12 && (a[2] - 0.3).abs() < 1e-12, "{a:?}");
        assert!((tg.phase() - TAU * 2.0 * 0.01).abs() < 1e-12);
        tg.step(&[-1.5, -0.5, -0.75], 0.01, &mut out);
        assert_eq!(tg.applied(), [0.0, 0.0, -0.5], "sums are clamped to [0, f_max], [0, alpha_max], h_range");
        tg.reset();
        assert_eq!(tg.applied(), [1.5, 0.3, 0.1]);
    }

    #[test]
    fn gaits_have_the_documented_phases() {
        assert_eq!(gait("bound").unwrap().offsets, [0.0, 0.5, 0.0, 0.5]);
        assert_eq!(gait("trot").unwrap().offsets, [0.0, 0.5, 0.5, 0.0]);
        assert!(gait("gallop").is_none());
    }
}
