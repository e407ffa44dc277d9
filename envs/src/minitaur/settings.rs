//! The `minitaur` env's typed settings, parsed once from a resolved config
//! (no config lookups by name after creation), with the cross-key checks
//! that name the key they refuse.

use pmtg_core::config::Config;
use pmtg_core::env::EnvKind;
use pmtg_core::error::EnvError;

use super::motor::Motor;
use super::randomize::{RandomKey, Randomized, randomization};
use super::robot::{ChainLayout, FootShape, ModelOptions, RailStickTrigger, RobotConfig, SelfCollisionPairs};
use super::schema::MinitaurKind;
use super::task::Task;

/// A config value refused for a reason beyond its own bounds.
pub(crate) fn invalid(key: &str, reason: String) -> EnvError {
    EnvError::ConfigInvalid { key: key.to_owned(), reason }
}

/// Everything the env reads from its config, typed.
#[derive(Debug, Clone)]
pub(crate) struct Settings {
    /// `controller = pmtg` (else reactive).
    pub pmtg: bool,
    /// The speed profile, reward and pushes.
    pub task: Task,
    /// Physics steps per control step.
    pub substeps: usize,
    /// Control step (s).
    pub control_dt: f64,
    /// IMU noise std (rad, rad/s) unless randomised.
    pub imu_noise: f64,
    /// Observation latency (s) unless randomised.
    pub latency: f64,
    /// Chassis disturbance RMS unless randomised: the shake torque (N m)
    /// about roll and pitch, and the surge force (N) along world x.
    pub shake: [f64; 3],
    /// Constant yaw torque (N m, chassis z) unless randomised.
    pub yaw_torque: f64,
    /// Stride asymmetry `k` (left swing times `1 + k`, right `1 - k`)
    /// unless randomised.
    pub stride_asymmetry: f64,
    /// Time constant (s) of the observed forward speed's low-pass; 0: the
    /// speed is not observed.
    pub speed_tau: f64,
    /// Bound (m) of the observed speed-error integral; 0: not observed.
    pub speed_integral_limit: f64,
    /// The chassis' heading is observed (last).
    pub yaw_observation: bool,
    /// Fallen below this chassis height (m).
    pub fall_height: f64,
    /// Settling time at the neutral pose before each episode (s).
    pub settle: f64,
    /// Body poses in the info row.
    pub poses: bool,
    /// Corrupt the physics at this step (tests of the blow-up path; 0: never).
    pub blowup_at: u32,
    /// The robot's simulation settings.
    pub robot: RobotConfig,
    /// The randomised keys and their ranges.
    pub randomize: Vec<Randomized>,
}

impl Settings {
    /// Parses and checks a resolved config.
    pub fn from_config(c: &Config) -> Result<Self, EnvError> {
        let physics_dt = c.number("physics_dt");
        let control_dt = c.number("control_dt");
        let ratio = control_dt / physics_dt;
        let substeps = ratio.round();
        if (ratio - substeps).abs() > 1e-6 || substeps < 1.0 {
            return Err(invalid(
                "control_dt",
                format!("{control_dt} s is not a whole multiple of physics_dt = {physics_dt} s"),
            ));
        }
        let task = Task::from_config(c)?;
        let robot = robot_config(c)?;
        let s = Settings {
            pmtg: c.choice("controller") == "pmtg",
            task,
            substeps: substeps as usize,
            control_dt,
            imu_noise: c.number("imu_noise"),
            latency: c.number("latency"),
            shake: [c.number("shake_roll_torque"), c.number("shake_pitch_torque"), c.number("surge_force")],
            yaw_torque: c.number("yaw_torque"),
            stride_asymmetry: c.number("stride_asymmetry"),
            speed_tau: c.number("speed_observation_tau"),
            speed_integral_limit: c.number("speed_integral_limit"),
            yaw_observation: c.flag("yaw_observation"),
            fall_height: c.number("fall_height"),
            settle: c.number("settle_seconds"),
            poses: c.flag("info_body_poses"),
            blowup_at: c.integer("debug_blowup_at_step") as u32,
            robot,
            randomize: randomization(MinitaurKind::shared().schema(), c)?,
        };
        if let Some(r) = s.randomize.iter().find(|r| r.key == RandomKey::MassScale) {
            // The lightest robot of the range must keep the explicit PD stable.
            let ratio = super::robot::pd_stability_ratio(&s.robot.motor, physics_dt) / r.low;
            if ratio >= 2.0 {
                return Err(invalid(
                    "randomize_mass_scale",
                    format!("a mass scale of {} makes the explicit motor PD unstable (ratio {ratio:.2} >= 2)", r.low),
                ));
            }
        }
        Ok(s)
    }

    /// The number of control steps in an episode.
    pub fn max_steps(&self) -> u32 {
        (self.task.episode / self.control_dt).round().max(1.0) as u32
    }
}

/// The robot's simulation settings from a resolved `minitaur` config; refuses
/// a `kd` that makes the explicit motor PD unstable at `physics_dt`.
pub fn robot_config(c: &Config) -> Result<RobotConfig, EnvError> {
    let physics_dt = c.number("physics_dt");
    let motor = Motor { kp: c.number("kp"), kd: c.number("kd"), ..Motor::default() };
    let ratio = super::robot::pd_stability_ratio(&motor, physics_dt);
    if ratio >= 2.0 {
        // The largest stable kd at this physics_dt, from damping * dt / I < 2.
        let kd_max = ((2.0 * super::robot::UPPER_AXIS_INERTIA / physics_dt) * super::motor::RESISTANCE / 0.1
            - super::motor::TORQUE_CONSTANT)
            / super::motor::VOLTAGE;
        return Err(invalid(
            "kd",
            format!(
                "{} makes the explicit motor PD unstable at physics_dt = {physics_dt} s (damping x dt / inertia = {ratio:.2} >= 2); use kd < {kd_max:.4} or a smaller physics_dt",
                motor.kd
            ),
        ));
    }
    if c.choice("rail_stick_trigger") == "stale" && c.choice("rail_manifold") != "bullet" {
        return Err(invalid(
            "rail_stick_trigger",
            "stale engages where the rail contact's persistent points have turned stale; set rail_manifold=bullet with it".to_owned(),
        ));
    }
    if c.choice("rail_stale_test") == "in_step" && c.choice("rail_stick_trigger") != "stale" {
        return Err(invalid(
            "rail_stale_test",
            "in_step chooses when the stale trigger tests the rail points; set rail_stick_trigger=stale with it"
                .to_owned(),
        ));
    }
    if (c.number("rail_stale_lead") > 0.0 || c.number("randomize_rail_stale_lead") > 0.0)
        && c.choice("rail_stale_test") != "in_step"
    {
        return Err(invalid(
            "rail_stale_lead",
            "runs the in-step stale test ahead of the step's poses; set rail_stale_test=in_step with it".to_owned(),
        ));
    }
    if c.choice("rail_point_source") == "bullet" && c.choice("rail_manifold") != "bullet" {
        return Err(invalid(
            "rail_point_source",
            "bullet chooses the fresh points of the rail contact's persistent manifold; set rail_manifold=bullet with it"
                .to_owned(),
        ));
    }
    if c.choice("rail_manifold") == "bullet" && c.flag("contact_recycling") {
        return Err(invalid(
            "rail_manifold",
            "bullet keeps the rail contact's points in a hook that runs where rapier recomputes a contact pair; set contact_recycling=false with it".to_owned(),
        ));
    }
    Ok(RobotConfig {
        physics_dt,
        solver_iterations: c.integer("solver_iterations") as usize,
        pgs_iterations: c.integer("solver_pgs_iterations") as usize,
        friction: c.number("friction"),
        mass_scale: c.number("mass_scale"),
        motor: Motor { strength: c.number("motor_strength"), ..motor },
        model: ModelOptions {
            self_collision: c.flag("self_collision"),
            self_collision_pairs: if c.choice("self_collision_pairs") == "rails" {
                SelfCollisionPairs::RailsAndUpperLinks
            } else {
                SelfCollisionPairs::All
            },
            foot: if c.choice("foot_shape") == "box" { FootShape::Box } else { FootShape::Capsule },
            chains: if c.choice("chain_layout") == "reference" {
                ChainLayout::Reference
            } else {
                ChainLayout::Mirrored
            },
            rotor_inertia_quirk: c.flag("rotor_inertia_quirk"),
            ground_contact_frequency: c.number("ground_contact_frequency"),
            ground_contact_damping_ratio: c.number("ground_contact_damping_ratio"),
            coulomb_friction: c.choice("friction_model") == "coulomb",
            contact_recycling: c.flag("contact_recycling"),
            self_contact_frequency: c.number("self_contact_frequency"),
            contact_prediction_distance: c.number("contact_prediction_distance"),
            rail_clearance: c.number("rail_clearance"),
            foot_spring_stiffness: c.number("foot_spring_stiffness"),
            foot_spring_damping: c.number("foot_spring_damping"),
            rail_stick: c.number("rail_stick"),
            rail_stick_trigger: match c.choice("rail_stick_trigger") {
                "touch" => RailStickTrigger::Touch,
                "stale" => RailStickTrigger::Stale,
                _ => RailStickTrigger::Push,
            },
            link_friction: c.number("link_friction"),
            persistent_rail_contacts: c.choice("rail_manifold") == "bullet",
            rail_brake_torque: c.number("rail_brake_torque"),
            rail_stale_depth: c.number("rail_stale_depth"),
            // The schema admits only the choice's names.
            rail_point_source: super::manifold::PointSource::from_name(c.choice("rail_point_source"))
                .unwrap_or_default(),
            rail_stale_in_step: c.choice("rail_stale_test") == "in_step",
            rail_stale_lead: c.number("rail_stale_lead"),
        },
        ..RobotConfig::default()
    })
}
