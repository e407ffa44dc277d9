//! The Minitaur's DC-motor model with its PD law (the reference's "accurate
//! motor model"): PWM from kp/kd, back-EMF, and a current-to-torque table.

/// Supply voltage (V).
pub const VOLTAGE: f64 = 16.0;
/// Winding resistance (ohm).
pub const RESISTANCE: f64 = 0.186;
/// Torque constant, also the back-EMF constant (N m / A).
pub const TORQUE_CONSTANT: f64 = 0.0954;
/// Net voltage clip (V).
pub const VOLTAGE_CLIP: f64 = 50.0;
/// Current (A) to torque (N m) table, linearly interpolated, flat past 60 A.
pub const CURRENT_TABLE: [f64; 7] = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0];
/// Torques of [`CURRENT_TABLE`].
pub const TORQUE_TABLE: [f64; 7] = [0.0, 1.0, 1.9, 2.45, 3.0, 3.25, 3.5];

/// The torque of a current magnitude (A), from the table.
pub fn table_torque(current: f64) -> f64 {
    let c = current.abs();
    if c >= CURRENT_TABLE[6] {
        return TORQUE_TABLE[6];
    }
    let i = CURRENT_TABLE.iter().rposition(|&x| x <= c).unwrap_or(0);
    let t = (c - CURRENT_TABLE[i]) / (CURRENT_TABLE[i + 1] - CURRENT_TABLE[i]);
    TORQUE_TABLE[i] + t * (TORQUE_TABLE[i + 1] - TORQUE_TABLE[i])
}

/// Motor parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motor {
    /// Proportional gain (PWM per rad).
    pub kp: f64,
    /// Derivative gain (PWM s per rad).
    pub kd: f64,
    /// Viscous damping (N m s / rad), 0 on the Minitaur.
    pub viscous_damping: f64,
    /// Torque multiplier (1.0 = nominal).
    pub strength: f64,
}

impl Default for Motor {
    fn default() -> Self {
        Self { kp: 1.0, kd: 0.02, viscous_damping: 0.0, strength: 1.0 }
    }
}

impl Motor {
    /// The applied torque (N m) for desired angle `target`, angle `angle`,
    /// the velocity the PD loop observes and the true velocity (back-EMF):
    /// `pwm = clip(-kp (angle - target) - kd vel_obs, -1, 1)`,
    /// `v = clip(pwm V - (Kt + b) vel, +-50)`, `i = v / R`,
    /// `torque = sign(i) table(|i|) strength`.
    pub fn torque(&self, target: f64, angle: f64, observed_velocity: f64, velocity: f64) -> f64 {
        let pwm = (-self.kp * (angle - target) - self.kd * observed_velocity).clamp(-1.0, 1.0);
        let voltage =
            (pwm * VOLTAGE - (TORQUE_CONSTANT + self.viscous_damping) * velocity).clamp(-VOLTAGE_CLIP, VOLTAGE_CLIP);
        let current = voltage / RESISTANCE;
        current.signum() * table_torque(current) * self.strength
    }

    /// Small-signal damping (N m s / rad) of the PD law around zero current:
    /// `(kd V + Kt + b) / R` times the table's slope near 0 (0.1 N m / A).
    pub fn small_signal_damping(&self) -> f64 {
        (self.kd * VOLTAGE + TORQUE_CONSTANT + self.viscous_damping) / RESISTANCE * (TORQUE_TABLE[1] / CURRENT_TABLE[1])
    }

    /// Small-signal stiffness (N m / rad): `kp V / R` times the table slope near 0.
    pub fn small_signal_stiffness(&self) -> f64 {
        self.kp * VOLTAGE / RESISTANCE * (TORQUE_TABLE[1] / CURRENT_TABLE[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_interpolates_and_saturates() {
        assert_eq!(table_torque(0.0), 0.0);
        assert!((table_torque(5.0) - 0.5).abs() < 1e-12);
        assert!((table_torque(25.0) - 2.175).abs() < 1e-12);
        assert_eq!(table_torque(60.0), 3.5);
        assert_eq!(table_torque(1e6), 3.5);
        assert_eq!(table_torque(-15.0), table_torque(15.0));
    }

    #[test]
    fn pd_law_by_hand() {
        let m = Motor::default();
        // 0.01 rad error at rest: pwm 0.01, v = 0.16 V, i = 0.86 A, torque 0.086 N m (restoring).
        let t = m.torque(0.01, 0.0, 0.0, 0.0);
        assert!((t - 0.16 / RESISTANCE * 0.1).abs() < 1e-12, "{t}");
        // Saturated PWM: 16 V / 0.186 = 86 A > 60 A: 3.5 N m.
        assert_eq!(m.torque(2.0, 0.0, 0.0, 0.0), 3.5);
        // Back-EMF opposes motion: at 100 rad/s with zero PWM the torque brakes.
        let brake = Motor { kd: 0.0, ..m }.torque(0.0, 0.0, 0.0, 100.0);
        assert!(brake < 0.0 && (brake + table_torque(9.54 / RESISTANCE)).abs() < 1e-12);
    }

    #[test]
    fn small_signal_gains_match_the_facts() {
        let m = Motor::default();
        assert!((m.small_signal_stiffness() - 8.6).abs() < 0.05, "{}", m.small_signal_stiffness());
        assert!((m.small_signal_damping() - 0.22).abs() < 0.01, "{}", m.small_signal_damping());
    }
}
