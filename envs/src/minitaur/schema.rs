//! The `minitaur` env family: its id, description and config schema (every
//! key with its default and bounds), and its constructor.

use pmtg_core::config::{Config, ConfigKey, ConfigSchema};
use pmtg_core::env::{Env, EnvKind};
use pmtg_core::error::EnvError;
use pmtg_core::spec::EnvSpec;

use super::env::{ID, Minitaur, TG_AMPLITUDE_MAX, TG_FREQUENCY_MAX, TG_HEIGHT_RANGE};
use super::randomize::RANDOMIZE_DOC;

/// The minitaur env family.
#[derive(Debug)]
pub struct MinitaurKind {
    schema: ConfigSchema,
}

impl Default for MinitaurKind {
    fn default() -> Self {
        Self::new()
    }
}

impl MinitaurKind {
    /// One family for the whole process (its schema is a pure function of
    /// nothing, built once): what the env's own checks read bounds from.
    pub fn shared() -> &'static MinitaurKind {
        static KIND: std::sync::LazyLock<MinitaurKind> = std::sync::LazyLock::new(MinitaurKind::new);
        &KIND
    }

    /// The family with its config schema.
    pub fn new() -> Self {
        use ConfigKey as K;
        Self {
            schema: ConfigSchema {
                env: ID,
                keys: vec![
                    K::choice(
                        "controller",
                        "pmtg: TG + residual, TG phase observed; reactive: no TG (vanilla)",
                        "pmtg",
                        &["pmtg", "reactive"],
                    ),
                    K::choice("gait", "TG leg phases", "walk", &["walk", "trot", "bound", "pace", "pronk"]),
                    K::number("v_max", "top of the target speed profile (m/s)", 0.4, 0.05, 2.0).per_episode(),
                    K::number(
                        "sigma_ratio",
                        "reward width sigma as a fraction of v_max (the paper: 1.0; its '20% of top speed' remark fits 0.2)",
                        1.0,
                        0.01,
                        10.0,
                    ),
                    K::number("episode_seconds", "episode length (s); truncated there", 25.0, 0.05, 600.0),
                    K::number("ramp_up_start", "target speed leaves 0 at this fraction of the episode", 0.08, 0.0, 1.0),
                    K::number("ramp_up_end", "target speed reaches v_max at this fraction", 0.32, 0.0, 1.0),
                    K::number("ramp_down_start", "target speed leaves v_max at this fraction", 0.68, 0.0, 1.0),
                    K::number("ramp_down_end", "target speed is back at 0 at this fraction", 0.92, 0.0, 1.0),
                    K::flag("pushes", "random pushes on the chassis", true),
                    K::integer("push_count", "pushes per episode", 4, 0, 100),
                    K::number("push_vertical_max", "largest vertical push component (N)", 60.0, 0.0, 1e4).per_episode(),
                    K::number("push_horizontal_max", "largest horizontal push component (N)", 10.0, 0.0, 1e4)
                        .per_episode(),
                    K::number("push_duration_min", "shortest push (s)", 0.05, 0.002, 5.0),
                    K::number("push_duration_max", "longest push (s)", 0.2, 0.002, 5.0),
                    K::number("physics_dt", "physics step (s), at most 2 ms", 0.002, 0.0002, 0.002),
                    K::number("control_dt", "control period (s), a multiple of physics_dt", 0.01, 0.001, 0.1),
                    K::integer("solver_iterations", "rapier solver iterations per physics step", 4, 1, 64),
                    K::integer(
                        "solver_pgs_iterations",
                        "rapier internal PGS iterations per solver iteration",
                        2,
                        1,
                        16,
                    ),
                    K::number("friction", "friction coefficient of feet and ground", 1.0, 0.05, 3.0).per_episode(),
                    K::flag(
                        "self_collision",
                        "robot links collide with each other (chassis, side rails, upper and lower links), as the reference loads the robot",
                        true,
                    ),
                    K::choice(
                        "self_collision_pairs",
                        "with self_collision: all (every pair but parent and child, as the reference) or rails (only the side rails and the upper links)",
                        "all",
                        &["all", "rails"],
                    ),
                    K::choice(
                        "foot_shape",
                        "lower-link collision shape: box (the reference's 0.01 m boxes) or capsule (7.5 mm, the pre-suite model)",
                        "box",
                        &["box", "capsule"],
                    ),
                    K::number(
                        "foot_spring_stiffness",
                        "sprung feet: stiffness (N/m) of a spring along each lower link between it and a 5 g shoe that meets the ground (the reference's soft contact is a 1e4 N/m spring-damper); 0: rigid feet",
                        0.0,
                        0.0,
                        1.0e6,
                    ),
                    K::number(
                        "foot_spring_damping",
                        "sprung feet: damping (N s/m) of the spring of foot_spring_stiffness (the reference's contact damping: 10)",
                        10.0,
                        0.0,
                        1.0e4,
                    ),
                    K::choice(
                        "chain_layout",
                        "which chain of a leg runs inboard: reference (the forward-pointing one) or mirrored (the pre-suite model)",
                        "reference",
                        &["reference", "mirrored"],
                    ),
                    K::flag(
                        "rotor_inertia_quirk",
                        "the front-left R rotor has PyBullet's 1.67e-7 kg m^2 inertia (it has no collision shape there)",
                        true,
                    ),
                    K::choice(
                        "friction_model",
                        "rapier friction: coulomb (per contact point, as the reference) or simplified (per manifold plus a twist constraint, the pre-suite model)",
                        "coulomb",
                        &["coulomb", "simplified"],
                    ),
                    K::flag(
                        "contact_recycling",
                        "rapier's contact recycling: a contact pair that moved less than 5 cm since its last full update keeps its points and normal instead of being recomputed (Bullet runs its narrow phase on every pair every step); with it, an upper link that met a rail plate's edge is held there as it swings on, in the air too (docs/fidelity.md, session 23)",
                        true,
                    ),
                    K::number(
                        "ground_contact_frequency",
                        "natural frequency of the soft foot-ground contact (Hz; rapier's static contact softness)",
                        80.0,
                        1.0,
                        1000.0,
                    )
                    .per_episode(),
                    K::number(
                        "self_contact_frequency",
                        "natural frequency of the soft contact between robot links (Hz; rapier's contact softness)",
                        30.0,
                        1.0,
                        10000.0,
                    )
                    .per_episode(),
                    K::number(
                        "contact_prediction_distance",
                        "rapier's contact prediction distance (m): colliders closer than this (or closing it within a step) are solved as speculative contacts; rapier's 0.02 let lower links push on the chassis across 12-19 mm gaps",
                        0.002,
                        0.0001,
                        0.1,
                    ),
                    K::number(
                        "rail_clearance",
                        "a gap (m) between each side rail's inner plate and the inboard upper links (the plates moved inboard): the reference's are coplanar, and its rigid chains turn sub-mm overlaps into intermittent impacts where this model's joints give a steady rub (docs/fidelity.md, session 21); 0 overlaps them by 0.030 mm (rounded box centres), 0.000030 makes them coplanar, 0.000038 (the fixed rail contact of session 23) leaves them 8 um apart (session 24)",
                        0.0,
                        0.0,
                        0.005,
                    )
                    .per_episode(),
                    K::number(
                        "link_friction",
                        "friction coefficient of the chassis and upper-link colliders (multiplied: the reference's 0.5 gives 0.25 between two links)",
                        0.5,
                        0.0,
                        5.0,
                    )
                    .per_episode(),
                    K::number(
                        "rail_stick",
                        "after a physics step in which an upper link pushed on (or, with rail_stick_trigger=touch, touched) the chassis (the side rails), this fraction of its hip's relative velocity is removed by an equal and opposite impulse on it and the chassis: the stiction the reference's rigid chains give its rail contact, where this model's joints give a steady rub (docs/fidelity.md, session 22); 0: off",
                        0.0,
                        0.0,
                        1.0,
                    )
                    .per_episode(),
                    K::number(
                        "rail_brake_torque",
                        "in a physics step after one in which an upper link engaged the rails (by rail_stick_trigger), its hip joint brakes with up to this torque (N m; a velocity motor at zero inside the solver), so the hip holds against its motor within the step, as the reference's do where Bullet's stale rail points push (docs/fidelity.md, session 24); 0: off",
                        0.0,
                        0.0,
                        20.0,
                    )
                    .per_episode(),
                    K::choice(
                        "rail_stick_trigger",
                        "what engages rail_stick: push, a step in which an upper link pushed on the chassis; touch, a step in which it came within 0.01 mm of it, with or without force (the reference's braking comes where its links touch the plates, docs/fidelity.md, session 23); stale, a step in which one of its rail contact's persistent points (rail_manifold=bullet) has come closer along its stored normal than when found, where the reference's solver pushes and its hip sticks (session 24)",
                        "push",
                        &["push", "touch", "stale"],
                    ),
                    K::number(
                        "rail_stale_depth",
                        "with rail_stick_trigger=stale, how much closer (m) than when found, along its stored normal, a persistent rail point must be to engage its hip: the reference's kept points carry force from 5-10 um deep and never above 5 um (docs/fidelity.md, session 25)",
                        super::manifold::STALE_DEPTH,
                        0.0,
                        1e-4,
                    )
                    .per_episode(),
                    K::choice(
                        "rail_manifold",
                        "how the rail contact (upper links against the side rails' plates) keeps its points: fresh, rapier's contacts as found each step; bullet, as Bullet's persistent manifold keeps them (points that last from step to step with their world-frame normals as found, so a chassis that rolls turns a link's slide along its plate into a penetration): the reference's rail braking on the ground (docs/fidelity.md, session 24); bullet needs contact_recycling=false",
                        "fresh",
                        &["fresh", "bullet"],
                    ),
                    K::choice(
                        "rail_point_source",
                        "with rail_manifold=bullet, where each step's fresh rail points come from: solver, rapier's solver contacts (its contact polygon reduced to four points, separated ones included; session 24); bullet, every overlapping point of the full polygon, culled to four as Bullet's box-box detector does and merged into a full manifold as Bullet merges them: replayed on the reference's own motion, solver misses the walk TG's stale points where a link's edge crosses the plate's (docs/fidelity.md, session 26)",
                        "solver",
                        &["solver", "bullet"],
                    ),
                    K::choice(
                        "rail_stale_test",
                        "with rail_stick_trigger=stale, at which poses a kept rail point is tested: after_step, the bodies' poses after the physics step, which adds the step's own motion along each stored normal (sessions 24-25); in_step, the poses the step's narrow phase saw, after its update, where Bullet's solver pushes: on the same motion, after_step engages 2-10 times as often (docs/fidelity.md, session 26)",
                        "after_step",
                        &["after_step", "in_step"],
                    ),
                    K::number(
                        "rail_stale_lead",
                        "with rail_stale_test=in_step, how far ahead of the step's own poses (a fraction of a physics step) the stale test looks: each rail pair's deepest kept point's distance is blended from the step's poses (1 - lead) to the bodies' poses after the step (lead); 0: in_step, 1: after_step. With the 8 N m brake the reference's walk-s2 share of forced steps lies between the two tests' (docs/fidelity.md, session 27)",
                        0.0,
                        0.0,
                        1.0,
                    )
                    .per_episode(),
                    K::number(
                        "ground_contact_damping_ratio",
                        "damping ratio of the soft foot-ground contact",
                        10.0,
                        0.0,
                        100.0,
                    ),
                    K::number("mass_scale", "every body's mass and inertia times this", 1.0, 0.5, 2.0).per_episode(),
                    K::number("motor_strength", "every motor's torque times this", 1.0, 0.3, 2.0).per_episode(),
                    K::number("kp", "motor PD proportional gain (PWM per rad)", 1.0, 0.0, 10.0),
                    K::number("kd", "motor PD derivative gain (PWM s per rad)", 0.02, 0.0, 1.0),
                    K::number(
                        "imu_noise",
                        "std of Gaussian noise on roll, pitch (rad) and their rates (rad/s)",
                        0.0,
                        0.0,
                        1.0,
                    )
                    .per_episode(),
                    K::number("latency", "age of the IMU reading the policy sees (s)", 0.0, 0.0, 0.1).per_episode(),
                    K::number(
                        "shake_roll_torque",
                        "RMS (N m) of a random torque on the chassis about its roll (x) axis, a sum of three tones of seeded random frequency (1.5-8 Hz) and phase: a training disturbance for body motion this model under-predicts (docs/fidelity.md); 0: none",
                        0.0,
                        0.0,
                        20.0,
                    )
                    .per_episode(),
                    K::number(
                        "shake_pitch_torque",
                        "RMS (N m) of the same random torque about the chassis' pitch (y) axis, its own tones; 0: none",
                        0.0,
                        0.0,
                        20.0,
                    )
                    .per_episode(),
                    K::number(
                        "surge_force",
                        "RMS (N) of a random fore-aft force on the chassis along world x, a sum of three tones of seeded random frequency (0.6-1.6 Hz) and phase: a training disturbance for the ~1 Hz surge the reference shows at its 2 ms step and this model does not (docs/fidelity.md, sessions 15 and 20); 0: none",
                        0.0,
                        0.0,
                        50.0,
                    )
                    .per_episode(),
                    K::number(
                        "yaw_torque",
                        "a constant torque (N m) on the chassis about its own z (yaw) axis for the whole episode, > 0 turning it left (counter-clockwise seen from above): a training disturbance for the heading drift each simulator has of its own sign (docs/fidelity.md, session 30), meant to be randomised over both signs; 0: none",
                        0.0,
                        -5.0,
                        5.0,
                    )
                    .per_episode(),
                    K::number(
                        "stride_asymmetry",
                        "an asymmetry k of the commanded stride for the whole episode: each left leg's swing times 1 + k, each right leg's times 1 - k, before the leg poses are clipped; > 0 lengthens the left strides and turns the walk right (clockwise seen from above). A training disturbance for the heading drift each simulator has of its own sign, through the legs, where both simulators steer alike (docs/fidelity.md, sessions 29 and 32), meant to be randomised over both signs; 0: none",
                        0.0,
                        -0.5,
                        0.5,
                    )
                    .per_episode(),
                    K::number(
                        "speed_observation_tau",
                        "observe the forward speed: > 0 appends measured_speed, the control step's world-x speed (the reward's v) through a first-order low-pass of this time constant (s), as a motion-capture or odometry estimate would give it; 0: not observed (the paper's 4-D IMU observation)",
                        0.0,
                        0.0,
                        10.0,
                    ),
                    K::number(
                        "speed_integral_limit",
                        "observe the speed error's integral: > 0 appends speed_error_integral, the sum over control steps of (target speed - the reward's v) x control_dt (m: how far the robot is behind the target's distance), clamped to +-this bound (m) against wind-up, 0 at reset; with it a linear policy is a PI speed controller; 0: not observed (the paper's observation)",
                        0.0,
                        0.0,
                        10.0,
                    ),
                    K::flag(
                        "yaw_observation",
                        "observe the heading: appends yaw, the chassis' heading about world z (rad, 0 at +x, the way the reward's speed is measured; -pi..pi), after every other element, undelayed and noise-free; a policy that sees it can hold its course, where the paper's observation leaves a turning robot blind to it (docs/fidelity.md, session 25); off: the paper's observation",
                        false,
                    ),
                    K::number(
                        "self_contact_cost",
                        "a training term: the reward minus this many per newton of the link-link contact force at the control step's last physics step (the info's self_contact_force), so a gait that leans on the side rails pays for it; 0: the paper's reward",
                        0.0,
                        0.0,
                        0.01,
                    )
                    .per_episode(),
                    K::number(
                        "heading_cost",
                        "a training term: the reward minus this many per radian of |yaw| (the chassis' heading about world z after the step, 0 facing +x, the axis the reward's speed is measured along), so a policy is paid to hold its course where the speed loop would hide a turn by walking faster along it (docs/fidelity.md, session 29); pair it with yaw_observation, or the policy cannot see what it pays for; 0: the paper's reward",
                        0.0,
                        0.0,
                        1.0,
                    )
                    .per_episode(),
                    K::number("fall_height", "fallen when the chassis is below this height (m)", 0.10, 0.0, 0.3),
                    K::number("residual_limit", "bound of the PMTG residuals (rad)", 0.3, 0.0, 1.5),
                    K::number(
                        "tg_amplitude_cap",
                        "largest TG swing amplitude (rad) the policy's tg_amplitude_delta can reach (the range's top, 0.8: no cap)",
                        // 0.8 as written (TG_AMPLITUDE_MAX is its f32).
                        0.8,
                        0.0,
                        0.8,
                    ),
                    K::number(
                        "tg_height_band",
                        "the TG height the policy's tg_height_delta can reach lies within this of tg_nominal_height (rad; 1, the range's width: no band)",
                        1.0,
                        0.0,
                        1.0,
                    ),
                    K::number(
                        "tg_nominal_frequency",
                        "TG frequency f0 (Hz) when the policy's tg_frequency_delta is 0",
                        2.690551,
                        0.0,
                        f64::from(TG_FREQUENCY_MAX),
                    ),
                    K::number(
                        "tg_nominal_amplitude",
                        "TG swing amplitude alpha0 (rad) when tg_amplitude_delta is 0",
                        0.325257,
                        0.0,
                        f64::from(TG_AMPLITUDE_MAX),
                    ),
                    K::number(
                        "tg_nominal_height",
                        "TG walking height h0 (rad of extension) when tg_height_delta is 0",
                        -0.070604,
                        f64::from(TG_HEIGHT_RANGE.0),
                        f64::from(TG_HEIGHT_RANGE.1),
                    ),
                    K::number("tg_swing_center", "TG constant C_s (rad)", -0.044927, -1.0, 1.0),
                    K::number(
                        "tg_extension_amplitude",
                        "TG constant A_e (rad): leg shortening in swing",
                        0.27403,
                        0.0,
                        1.0,
                    ),
                    K::number("tg_extension_difference", "TG constant theta (rad)", -0.08746, -0.5, 0.5),
                    K::number(
                        "tg_swing_fraction",
                        "TG constant beta: fraction of a cycle in swing",
                        0.166293,
                        0.05,
                        0.95,
                    ),
                    K::number(
                        "settle_seconds",
                        "standing time before an episode starts (s, not part of the episode)",
                        0.5,
                        0.0,
                        5.0,
                    ),
                    K::number("randomize_friction", RANDOMIZE_DOC, 0.0, 0.0, 3.0),
                    K::number("randomize_mass_scale", RANDOMIZE_DOC, 0.0, 0.0, 1.5),
                    K::number("randomize_motor_strength", RANDOMIZE_DOC, 0.0, 0.0, 1.7),
                    K::number("randomize_latency", RANDOMIZE_DOC, 0.0, 0.0, 0.1),
                    K::number("randomize_imu_noise", RANDOMIZE_DOC, 0.0, 0.0, 1.0),
                    K::number("randomize_ground_contact_frequency", RANDOMIZE_DOC, 0.0, 0.0, 999.0),
                    K::number("randomize_self_contact_frequency", RANDOMIZE_DOC, 0.0, 0.0, 9999.0),
                    K::number("randomize_shake_roll_torque", RANDOMIZE_DOC, 0.0, 0.0, 20.0),
                    K::number("randomize_shake_pitch_torque", RANDOMIZE_DOC, 0.0, 0.0, 20.0),
                    K::number("randomize_surge_force", RANDOMIZE_DOC, 0.0, 0.0, 50.0),
                    K::number("randomize_rail_clearance", RANDOMIZE_DOC, 0.0, 0.0, 0.005),
                    K::number("randomize_link_friction", RANDOMIZE_DOC, 0.0, 0.0, 5.0),
                    K::number("randomize_rail_stick", RANDOMIZE_DOC, 0.0, 0.0, 1.0),
                    K::number("randomize_rail_brake_torque", RANDOMIZE_DOC, 0.0, 0.0, 20.0),
                    K::number("randomize_rail_stale_depth", RANDOMIZE_DOC, 0.0, 0.0, 1e-4),
                    K::number("randomize_rail_stale_lead", RANDOMIZE_DOC, 0.0, 0.0, 1.0),
                    K::number("randomize_yaw_torque", RANDOMIZE_DOC, 0.0, 0.0, 5.0),
                    K::number("randomize_stride_asymmetry", RANDOMIZE_DOC, 0.0, 0.0, 0.5),
                    K::integer(
                        "debug_blowup_at_step",
                        "test hook: at this control step the physics state is set to NaN, as a solver blow-up would (0: never)",
                        0,
                        0,
                        1_000_000,
                    ),
                    K::flag(
                        "info_body_poses",
                        "add every body's pose (pose_<body>_<px|py|pz|qx|qy|qz|qw>) to info",
                        false,
                    ),
                ],
            },
        }
    }
}

impl EnvKind for MinitaurKind {
    fn id(&self) -> &'static str {
        ID
    }
    fn description(&self) -> &'static str {
        "The Minitaur quadruped (rapier3d) tracking a forward-speed profile, as in the PMTG paper: \
         a linear or MLP policy modulates a leg trajectory generator (pmtg) or drives the legs directly (reactive)."
    }
    fn schema(&self) -> &ConfigSchema {
        &self.schema
    }
    fn make(&self, config: &Config) -> Result<Box<dyn Env>, EnvError> {
        Ok(Box::new(Minitaur::new(config)?))
    }
    fn spec(&self, config: &Config) -> Result<EnvSpec, EnvError> {
        Minitaur::spec_of(config)
    }
    fn step_cost_hint(&self) -> std::time::Duration {
        // About 0.2 ms per control step here; well above the inline budget.
        std::time::Duration::from_micros(200)
    }
}
