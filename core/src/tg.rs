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
