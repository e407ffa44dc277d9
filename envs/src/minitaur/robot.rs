//! The Minitaur as rigid bodies in rapier3d (impulse joints: about 7x faster
//! than multibody joints for this robot).
//!
//! Frames: z up, x forward, y left. Bodies: the chassis (base 3.0 kg plus the
//! two 0.1 kg side rails), eight upper bodies (a 0.25 kg motor rotor and its
//! 0.05 kg upper link, fixed together, turning about the hip axis), and eight
//! 0.05 kg lower links. Each leg is a planar five-bar: two revolute hips on
//! the chassis, two revolute knees, and a ball joint closing the loop at the
//! foot. Masses and inertias are the reference's effective values (the
//! lower-link centre of mass sits at the knee there, and here too).
//!
//! Deviations from the reference, all below 5 mm: the hips of one leg share
//! one axis at z = 0 (the reference's L and R motor axes differ by 5.7 mm in
//! z); the two chains of a leg run in planes 15 mm apart (the knee spacing)
//! around a leg plane at y = +-0.1065 m (the reference's feet sit at +0.104
//! and -0.109); lower links are 0.2 m long on every chain.
//!
//! Motors are not rapier joint motors (those are softer than their gains):
//! [`Robot::step`] computes each DC-motor torque itself and applies it as an
//! equal and opposite torque impulse on the upper body and the chassis.

use std::f64::consts::FRAC_PI_2;

use rapier3d::prelude::*;

use super::leg::{self, LOWER_LINK, UPPER_LINK};
use super::motor::Motor;

/// Hip x position of front (+) and back (-) legs (m).
pub const HIP_X: f32 = 0.21;
/// Lateral position of the leg planes (m).
pub const LEG_Y: f32 = 0.1065;
/// Half the lateral spacing of a leg's two chains (m).
pub const CHAIN_HALF_SPACING: f32 = 0.0075;
/// Capsule radius of the lower links (m): the foot touches the ground when the
/// foot point is this high.
pub const FOOT_RADIUS: f32 = 0.0075;
/// Chassis (base + rails) mass (kg).
pub const CHASSIS_MASS: f32 = 3.2;
/// Rotor + upper link mass (kg).
pub const UPPER_MASS: f32 = 0.30;
/// Lower link mass (kg).
pub const LOWER_MASS: f32 = 0.05;
/// Total mass (kg).
pub const TOTAL_MASS: f32 = CHASSIS_MASS + 8.0 * (UPPER_MASS + LOWER_MASS);

/// Moment of inertia of a rotor + upper-link body about its hip axis (kg m^2):
/// rotor 3.5883e-4, link 5.0833e-5 + 0.05 kg x (0.0575 m)^2.
pub const UPPER_AXIS_INERTIA: f64 = 3.5883e-4 + 5.0833e-5 + 0.05 * 0.0575 * 0.0575;

/// The explicit PD is stable while `damping x dt / inertia < 2` (with the
/// rotor + upper link alone as the inertia, the smallest the motor ever
/// drives: conservative). Returns that ratio for `motor` at `dt`.
pub fn pd_stability_ratio(motor: &Motor, dt: f64) -> f64 {
    motor.small_signal_damping() * dt / UPPER_AXIS_INERTIA
}

/// Simulation settings of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotConfig {
    /// Physics step (s).
    pub physics_dt: f64,
    /// Solver iterations per physics step.
    pub solver_iterations: usize,
    /// Internal PGS iterations per solver iteration. Measured on a 25 s open-loop
    /// walk: 4 x 1 keeps the loop closure within 1.8 mm at 4.8k control
    /// steps/s, 4 x 2 within 0.9 mm at 4.3k, 8 x 1 within 0.85 mm at 2.8k.
    pub pgs_iterations: usize,
    /// Friction coefficient of feet and ground.
    pub friction: f64,
    /// Gravity (m/s^2, pointing down); the reference uses 10.
    pub gravity: f64,
    /// Whether there is a ground plane.
    pub ground: bool,
    /// Initial chassis height (m).
    pub initial_height: f64,
    /// Every body's mass and inertia times this (1.0: the reference's).
    pub mass_scale: f64,
    /// Whether the chassis is held fixed in space (the reference's "on rack"
    /// test stand): only the legs move.
    pub fixed_base: bool,
    /// The motors' PD law.
    pub motor: Motor,
    /// The collision and layout choices that the cross-simulator suite
    /// (`reference/`) measured against PyBullet's MinitaurGymEnv.
    pub model: ModelOptions,
}

/// Which robot link pairs collide under self-collision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SelfCollisionPairs {
    /// Every pair but parent and child, as `URDF_USE_SELF_COLLISION` has it.
    All,
    /// Only the side rails' plates and the upper links: the one pair kind with
    /// force in the reference's walk (`docs/fidelity.md`).
    RailsAndUpperLinks,
}

/// Lower-link (foot) collision geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FootShape {
    /// The reference's: each lower link a 0.01 x 0.01 m box along the link
    /// (0.198, 0.2 or 0.2032 m long, centred 0.1 m from the knee).
    Box,
    /// A 7.5 mm capsule from the knee to the foot point (this project's
    /// model before the cross-simulator suite).
    Capsule,
}

/// Where a leg's two chains run, laterally.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChainLayout {
    /// As the reference: the chain whose upper link points forward is the
    /// inboard one (its motor sits 6.5 cm inboard of the other).
    Reference,
    /// The forward chain outboard (this project's model before the suite).
    Mirrored,
}

/// What engages [`ModelOptions::rail_stick`] (`rail_stick_trigger`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RailStickTrigger {
    /// A physics step in which the upper link pushed on the chassis (a
    /// non-zero contact impulse).
    Push,
    /// A step in which it touched the chassis (a contact point at most
    /// [`RAIL_TOUCH`] apart, with or without force).
    Touch,
    /// A step in which one of its rail contact's persistent points
    /// ([`ModelOptions::persistent_rail_contacts`]) has come closer along its
    /// stored normal than when found: where Bullet's solver pushes on the
    /// link, and the reference's hip sticks (`docs/fidelity.md`, session 24).
    Stale,
}

/// The rail brake's velocity motor damping ([`ModelOptions::rail_brake_torque`]):
/// high enough that, within its torque, the motor holds the hip still.
const RAIL_BRAKE_DAMPING: f32 = 1.0e4;

/// How close (m) an upper link and the chassis must be for
/// [`RailStickTrigger::Touch`] to count them as touching: 0.01 mm,
/// about the reference's coplanar rail faces' float noise (its links touch
/// their plates at -0.003 to 0 mm, `docs/fidelity.md`, session 23).
pub const RAIL_TOUCH: f32 = 1e-5;

/// Model options, each a `minitaur` config key (defaults: the reference).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelOptions {
    /// Robot links collide with each other, as MinitaurGymEnv loads the
    /// robot (`URDF_USE_SELF_COLLISION`: every pair but parent and child):
    /// the chassis and its two side rails, the upper and the lower links. In
    /// the reference's walk the upper links of the back legs' inner chains
    /// rub on the rails in almost every step.
    pub self_collision: bool,
    /// Which link pairs collide under self-collision.
    pub self_collision_pairs: SelfCollisionPairs,
    /// Foot geometry.
    pub foot: FootShape,
    /// Lateral chain layout.
    pub chains: ChainLayout,
    /// The reference's front-left R rotor has no collision shape, so
    /// PyBullet gives it an inertia of 1.67e-7 kg m^2 instead of 2.0e-4 /
    /// 3.59e-4 (`minitaur-facts.md` section 1); `true` copies that.
    pub rotor_inertia_quirk: bool,
    /// Natural frequency (Hz) of rapier's soft contact with the ground.
    pub ground_contact_frequency: f64,
    /// Damping ratio of rapier's soft contact with the ground.
    pub ground_contact_damping_ratio: f64,
    /// Natural frequency (Hz) of rapier's soft contact between robot links
    /// (self-collision); rapier's default is 30.
    pub self_contact_frequency: f64,
    /// rapier's per-point Coulomb friction (as the reference solves friction
    /// per contact point) instead of its simplified per-manifold friction
    /// with a twist constraint.
    pub coulomb_friction: bool,
    /// rapier 0.36's contact recycling: a contact pair whose colliders moved
    /// less than 5 cm (translation plus rotation arc) relative to each other
    /// since its last full update keeps its contact points and normal, riding
    /// rigidly on the bodies, instead of being recomputed. Bullet runs its
    /// narrow phase on every pair every step. With recycling, an upper link
    /// that meets a side rail's plate edge keeps that edge's normal as it
    /// swings on, and its hip is held in the air, where the reference's
    /// swings free (`docs/fidelity.md`, session 23). `false`: every pair
    /// recomputed every step.
    pub contact_recycling: bool,
    /// rapier's contact prediction distance (m): how far apart two colliders
    /// may be and still enter the solver as a speculative contact. rapier's
    /// default, 0.02 m, let the matched model's lower links push on the
    /// chassis side boxes across 12-19 mm gaps (positive normal impulses on
    /// points that far apart, `docs/fidelity.md`); 2 mm keeps speculative
    /// contacts for anything that can close the gap in one step (rapier adds
    /// the approach velocity times dt) and removes those forces.
    pub contact_prediction_distance: f64,
    /// A gap (m) between each side rail's inner plate and the inboard upper
    /// links: the plates move inboard by this much. In the reference they
    /// are coplanar (to 0.01 mm), and Bullet's rigid chains turn sub-mm
    /// overlaps into intermittent 100-1,000 N impacts where rapier's
    /// compliant joints give a steady rub (`docs/fidelity.md`); a gap makes
    /// the rail meet a link only when the link swings toward it. 0 overlaps
    /// plate and link by 0.030 mm (the unrolled boxes' centres below are
    /// rounded); 0.000030 makes them coplanar, and the fixed rail contact's
    /// 0.000038 (session 23, which reckoned the overlap at 0.038 mm) leaves
    /// them 8 um apart (rapier's distance there: 7.99e-6 m, session 24).
    pub rail_clearance: f64,
    /// Sprung feet: each lower link's ground contact is a small "shoe" body
    /// on a prismatic joint along the link, held by a spring of this
    /// stiffness (N/m; rapier's force-based joint motor), as the reference's
    /// soft contact (stiffness 1e4) is a spring-damper. 0: rigid feet, the
    /// ground touching the lower links themselves.
    pub foot_spring_stiffness: f64,
    /// The sprung feet's damping (N s/m; the reference's contact damping is 10).
    pub foot_spring_damping: f64,
    /// After a physics step in which an upper link pushed on the chassis
    /// (the side rails), this fraction of its hip's relative velocity is
    /// removed by an equal and opposite angular impulse on the upper body
    /// and the chassis: the stiction that the reference's rigid chains give
    /// its rail contact (friction 0.25 x an impact of 100-1,000 N stops a
    /// hip within a step there), where rapier's compliant joints give a
    /// steady rub. 0: off.
    pub rail_stick: f64,
    /// What engages [`ModelOptions::rail_stick`]. With the reference's rail
    /// geometry and no contact recycling the plates seldom push; the
    /// reference's braking comes where its links touch the plates (session
    /// 23), on the ground, where Bullet's kept points have turned stale
    /// (session 24).
    pub rail_stick_trigger: RailStickTrigger,
    /// Friction coefficient of the chassis and upper-link colliders
    /// (PyBullet's default, 0.5; the reference multiplies two colliders'
    /// coefficients, so 0.25 between two links). The rail rub's friction
    /// brakes the back inboard hips; the reference's impacts make that
    /// braking larger than this model's steady rub does.
    pub link_friction: f64,
    /// The rail contact kept as Bullet keeps contacts: points that persist
    /// from step to step with their world-frame normals as found, refreshed
    /// along those normals ([`super::manifold`]). Needs
    /// [`ModelOptions::contact_recycling`] off (the hook runs where rapier
    /// recomputes a pair). `false`: rapier's fresh contacts.
    pub persistent_rail_contacts: bool,
    /// In a physics step after one in which an upper link engaged the rails
    /// (by [`ModelOptions::rail_stick_trigger`]), its hip joint brakes with up
    /// to this torque (N m): a velocity motor at zero inside rapier's solver,
    /// so the hip holds against its motor within the step, as the reference's
    /// do where Bullet's stale rail points push (friction of 0.2 x 166-225 N
    /// holds them at 0.0-0.3 rad/s, `docs/fidelity.md`, sessions 23-24).
    /// [`ModelOptions::rail_stick`] instead removes velocity after the step,
    /// which the motor gives back within the next. 0: off.
    pub rail_brake_torque: f64,
    /// How much closer (m) than when found, along its stored normal, a
    /// persistent rail point must be to engage the hip by
    /// [`RailStickTrigger::Stale`]. In the reference a kept point carries
    /// force from 5-10 um deep and never above 5 um (its points are found
    /// about 2 um deep; `reference/scripts/session25/rail_approach.py`).
    pub rail_stale_depth: f64,
    /// Where the persistent rail points' fresh points come from
    /// ([`super::manifold::PointSource`]): rapier's reduced solver contacts
    /// (session 24), or the full contact polygon culled as Bullet's box-box
    /// detector culls it (session 26).
    pub rail_point_source: super::manifold::PointSource,
    /// Test the stale trigger at the poses the step's narrow phase saw, after
    /// its update (where Bullet's solver pushes), instead of at the bodies'
    /// poses after the step, which adds one step's motion along each stored
    /// normal (`rail_stale_test`, session 26).
    pub rail_stale_in_step: bool,
    /// With [`ModelOptions::rail_stale_in_step`], how far (a fraction of a
    /// physics step, 0-1) the stale test runs ahead of the step's own poses
    /// towards the poses after it (`rail_stale_lead`, session 27): 0 is the
    /// in-step test, 1 the after-step one on the pairs the step visited.
    pub rail_stale_lead: f64,
}

/// A sprung foot's mass (kg), taken from its lower link's.
const SHOE_MASS: f32 = 0.005;
/// A sprung foot's travel along the link either way (m).
const SHOE_TRAVEL: f32 = 0.015;

impl ModelOptions {
    /// This project's model before the cross-simulator suite.
    pub const LEGACY: Self = Self {
        self_collision: false,
        self_collision_pairs: SelfCollisionPairs::All,
        foot: FootShape::Capsule,
        chains: ChainLayout::Mirrored,
        rotor_inertia_quirk: false,
        ground_contact_frequency: 60.0,
        ground_contact_damping_ratio: 10.0,
        coulomb_friction: false,
        contact_recycling: true,
        self_contact_frequency: 30.0,
        contact_prediction_distance: 0.02,
        rail_clearance: 0.0,
        foot_spring_stiffness: 0.0,
        foot_spring_damping: 10.0,
        rail_stick: 0.0,
        rail_stick_trigger: RailStickTrigger::Push,
        link_friction: 0.5,
        persistent_rail_contacts: false,
        rail_brake_torque: 0.0,
        rail_stale_depth: super::manifold::STALE_DEPTH,
        rail_point_source: super::manifold::PointSource::Solver,
        rail_stale_in_step: false,
        rail_stale_lead: 0.0,
    };
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self {
            self_collision: true,
            self_collision_pairs: SelfCollisionPairs::All,
            foot: FootShape::Box,
            chains: ChainLayout::Reference,
            rotor_inertia_quirk: true,
            ground_contact_frequency: 80.0,
            ground_contact_damping_ratio: 10.0,
            coulomb_friction: true,
            contact_recycling: true,
            self_contact_frequency: 30.0,
            contact_prediction_distance: 0.002,
            rail_clearance: 0.0,
            foot_spring_stiffness: 0.0,
            foot_spring_damping: 10.0,
            rail_stick: 0.0,
            rail_stick_trigger: RailStickTrigger::Push,
            link_friction: 0.5,
            persistent_rail_contacts: false,
            rail_brake_torque: 0.0,
            rail_stale_depth: super::manifold::STALE_DEPTH,
            rail_point_source: super::manifold::PointSource::Solver,
            rail_stale_in_step: false,
            rail_stale_lead: 0.0,
        }
    }
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            physics_dt: 0.002,
            solver_iterations: 4,
            pgs_iterations: 2,
            friction: 1.0,
            gravity: 10.0,
            ground: true,
            initial_height: 0.2,
            mass_scale: 1.0,
            fixed_base: false,
            motor: Motor::default(),
            model: ModelOptions::default(),
        }
    }
}

/// Names of the 17 bodies in [`Robot::body_poses`] order.
pub fn body_names() -> Vec<String> {
    let mut names = vec!["chassis".to_owned()];
    for kind in ["upper", "lower"] {
        for leg in leg::LEG_NAMES {
            for m in ["L", "R"] {
                names.push(format!("{kind}_{leg}_{m}"));
            }
        }
    }
    names
}

/// The robot in its own physics world.
pub struct Robot {
    world: PhysicsWorld,
    chassis: RigidBodyHandle,
    /// Upper bodies in motor order (leg * 2 + {0: L, 1: R}).
    uppers: [RigidBodyHandle; 8],
    lowers: [RigidBodyHandle; 8],
    /// Hip joints in motor order.
    hips: [ImpulseJointHandle; 8],
    /// With sprung feet, each lower link's shoe (else empty).
    shoes: Vec<RigidBodyHandle>,
    /// Whether motor i drives its leg's forward-pointing link.
    forward: [bool; 8],
    /// Foot anchor of motor i's lower link in that link's frame.
    foot_anchor: [Vector; 8],
    config: RobotConfig,
    /// Set once rapier quarantined a body (its state went NaN or infinite).
    blown_up: bool,
    /// With [`ModelOptions::persistent_rail_contacts`], the rail pairs'
    /// stored points (the hook the world steps with).
    rail_contacts: Option<super::manifold::PersistentRailContacts>,
}

impl std::fmt::Debug for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Robot").field("config", &self.config).finish_non_exhaustive()
    }
}

fn v(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x as f32, y as f32, z as f32)
}

/// Rotor inertia about its axis and across it (kg m^2) as PyBullet derives
/// it from the rotor's collision cylinder.
const ROTOR_INERTIA: (f32, f32) = (3.5883e-4, 2.0075e-4);
/// What PyBullet gives the one rotor without a collision shape
/// (`motor_front_leftR_link`), on every axis.
const QUIRK_ROTOR_INERTIA: f32 = 1.67e-7;

/// Mass properties of a rotor + upper link turning about the body origin, the
/// link pointing along `dir` (+1 forward, -1 backward) in x; `rotor` is the
/// rotor's inertia (along its axis, across it); mass and inertia times `scale`.
fn upper_mass_properties(dir: f32, rotor: (f32, f32), scale: f32) -> MassProperties {
    let (m_r, m_l) = (0.25f32, 0.05f32);
    let d = dir * 0.0575; // link centre, half the 0.115 m link
    let c = m_l * d / (m_r + m_l);
    // Rotor: a cylinder about y (its axis). Link: a 0.01 x 0.01 x 0.11 box
    // along x, 5.0833e-5 across, 8.33e-7 along.
    let shift = m_r * c * c + 5.0833e-5 + m_l * (d - c) * (d - c);
    let inertia = Vector::new(rotor.1 + 8.33e-7, rotor.0 + shift, rotor.1 + shift);
    MassProperties::new(Vector::new(c, 0.0, 0.0), (m_r + m_l) * scale, inertia * scale)
}

/// The robot's parts a frame draws ([`Robot::render_parts`]), world frame (m).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderParts {
    /// Chassis centre and orientation quaternion `[x, y, z, w]`.
    pub chassis: ([f64; 3], [f64; 4]),
    /// Per motor (motor order), its hip axis point, knee and foot point.
    pub hips: [[f64; 3]; 8],
    pub knees: [[f64; 3]; 8],
    pub feet: [[f64; 3]; 8],
}

/// The reference's collision boxes, in the chassis frame at the initial pose
/// (read back from PyBullet, `reference/`): the side rails' inner and outer
/// plates (0.34 x 0.01 x 0.04 m, centred at these |y|, z), and the upper
/// links (0.11 x 0.01 x 0.01 m, centred 0.06 m from the hip axis, at these
/// |y|, z for the inboard and the outboard chain).
const RAIL_PLATES: [(f32, f32); 2] = [(0.06513, -0.00305), (0.13487, 0.00305)];
const UPPER_BOX_INBOARD: (f32, f32) = (0.0751, -0.00218);
const UPPER_BOX_OUTBOARD: (f32, f32) = (0.10996, 0.00087);

/// The reference's lower-link box lengths (m) in motor order: 0.198 on the
/// front legs' L chain, 0.2032 on the back-right R and back-left R chains.
const LOWER_BOX_LENGTH: [f32; 8] = [0.198, 0.2, 0.2, 0.2032, 0.198, 0.2, 0.2, 0.2032];

impl Robot {
    /// Builds the robot standing on its initial pose (all motors at pi/2,
    /// upper links horizontal) with the chassis at `initial_height`.
    pub fn new(config: RobotConfig) -> Self {
        let model = config.model;
        let ms = config.mass_scale as f32;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -config.gravity as f32);
        world.integration_parameters.dt = config.physics_dt as f32;
        world.integration_parameters.num_solver_iterations = config.solver_iterations;
        world.integration_parameters.num_internal_pgs_iterations = config.pgs_iterations;
        world.integration_parameters.static_contact_softness =
            SpringCoefficients::new(model.ground_contact_frequency as f32, model.ground_contact_damping_ratio as f32);
        world.integration_parameters.contact_softness.natural_frequency = model.self_contact_frequency as f32;
        world.integration_parameters.normalized_prediction_distance = model.contact_prediction_distance as f32;
        world.integration_parameters.contact_recycling = model.contact_recycling;
        if model.coulomb_friction {
            world.integration_parameters.friction_model = FrictionModel::Coulomb;
        }
        // Robot colliders meet the ground, and each other with self-collision.
        let robot_filter = if model.self_collision { Group::GROUP_1 | Group::GROUP_2 } else { Group::GROUP_2 };
        let robot_groups = InteractionGroups::new(Group::GROUP_1, robot_filter, InteractionTestMode::And);
        // With only rails and upper links colliding, the rails also carry
        // GROUP_3 and the upper links GROUP_4, each seeing the other; every
        // other robot collider meets the ground only.
        let narrow = model.self_collision && model.self_collision_pairs == SelfCollisionPairs::RailsAndUpperLinks;
        let only_ground = InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And);
        let (base_groups, rail_groups, upper_groups, lower_groups) = if narrow {
            (
                only_ground,
                InteractionGroups::new(
                    Group::GROUP_1 | Group::GROUP_3,
                    Group::GROUP_2 | Group::GROUP_4,
                    InteractionTestMode::And,
                ),
                InteractionGroups::new(
                    Group::GROUP_1 | Group::GROUP_4,
                    Group::GROUP_2 | Group::GROUP_3,
                    InteractionTestMode::And,
                ),
                only_ground,
            )
        } else {
            (robot_groups, robot_groups, robot_groups, robot_groups)
        };
        let ground_groups = InteractionGroups::new(Group::GROUP_2, Group::GROUP_1, InteractionTestMode::And);
        // The reference multiplies friction coefficients; the legacy model averaged them.
        let combine =
            if model.self_collision { CoefficientCombineRule::Multiply } else { CoefficientCombineRule::Average };

        if config.ground {
            let ground = world.bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.5)));
            let ground_friction = if model.self_collision { 1.0 } else { config.friction as f32 };
            let collider = ColliderBuilder::cuboid(100.0, 100.0, 0.5)
                .friction(ground_friction)
                .friction_combine_rule(combine)
                .restitution(0.0)
                .collision_groups(ground_groups);
            world.colliders.insert_with_parent(collider, ground, &mut world.bodies);
        }

        let z0 = config.initial_height;
        // Base inertia plus the two rails at y = +-0.10 (parallel axis on x and z).
        let chassis_inertia = Vector::new(
            0.024097 + 2.0 * (7.073e-5 + 0.001),
            0.028852 + 2.0 * 9.894e-4,
            0.050357 + 2.0 * (1.0307e-3 + 0.001),
        );
        let chassis_builder = if config.fixed_base { RigidBodyBuilder::fixed() } else { RigidBodyBuilder::dynamic() };
        let chassis = world.bodies.insert(
            chassis_builder
                .translation(v(0.0, 0.0, z0))
                .additional_mass_properties(MassProperties::new(Vector::ZERO, CHASSIS_MASS * ms, chassis_inertia * ms))
                .can_sleep(false),
        );
        let mut chassis_boxes = vec![
            (Vector::new(0.165, 0.05, 0.035), Vector::ZERO, base_groups),
            (Vector::new(0.085, 0.05, 0.025), Vector::new(0.0, 0.10, 0.0), base_groups),
            (Vector::new(0.085, 0.05, 0.025), Vector::new(0.0, -0.10, 0.0), base_groups),
        ];
        // The base's boxes come first; the rails' plates follow.
        let base_boxes = chassis_boxes.len();
        if model.self_collision {
            // The rails' plates, unrolled (the reference rolls rails and hip
            // axes alike by 5 degrees, so plate and upper link stay parallel
            // there, as here where neither is rolled).
            // The inner plate (the first) moves inboard by the clearance.
            let clearance = [model.rail_clearance as f32, 0.0];
            for ((y, z), gap) in RAIL_PLATES.into_iter().zip(clearance) {
                for side in [1.0f32, -1.0] {
                    chassis_boxes.push((
                        Vector::new(0.17, 0.005, 0.02),
                        Vector::new(0.0, side * (y - gap), side * z),
                        rail_groups,
                    ));
                }
            }
        }
        let mut rails = Vec::new();
        for (k, (half, offset, groups)) in chassis_boxes.into_iter().enumerate() {
            let c = ColliderBuilder::cuboid(half.x, half.y, half.z)
                .translation(offset)
                .density(0.0)
                .friction(model.link_friction as f32)
                .friction_combine_rule(combine)
                .collision_groups(groups);
            let handle = world.colliders.insert_with_parent(c, chassis, &mut world.bodies);
            if k >= base_boxes {
                rails.push(handle);
            }
        }
        let upper_hooks =
            if model.persistent_rail_contacts { ActiveHooks::MODIFY_SOLVER_CONTACTS } else { ActiveHooks::empty() };

        let foot0 = leg::foot_of_pose(0.0, 0.0).expect("neutral pose is reachable");
        let mut uppers = [RigidBodyHandle::invalid(); 8];
        let mut lowers = [RigidBodyHandle::invalid(); 8];
        let mut hips = [ImpulseJointHandle::invalid(); 8];
        let mut forward = [false; 8];
        let mut foot_anchor = [Vector::ZERO; 8];
        let sprung = model.foot_spring_stiffness > 0.0;
        let mut shoes = Vec::new();
        for leg_id in 0..4 {
            let hip_x = if leg::is_front(leg_id) { HIP_X } else { -HIP_X };
            let side: f32 = if leg::is_left(leg_id) { 1.0 } else { -1.0 };
            let leg_y = side * LEG_Y;
            for which in 0..2 {
                let i = 2 * leg_id + which;
                // Left legs: L drives the backward link; right legs: L drives the forward link.
                let fwd = if leg::is_left(leg_id) { which == 1 } else { which == 0 };
                forward[i] = fwd;
                let dir: f32 = if fwd { 1.0 } else { -1.0 };
                // The reference runs the forward chain inboard.
                let outboard = match model.chains {
                    ChainLayout::Reference => !fwd,
                    ChainLayout::Mirrored => fwd,
                };
                let chain_offset = if outboard { side * CHAIN_HALF_SPACING } else { -side * CHAIN_HALF_SPACING };
                let chain_y = leg_y + chain_offset;
                let hip = Vector::new(hip_x, chain_y, 0.0);
                let quirk = model.rotor_inertia_quirk && i == 1; // front_left R
                let rotor = if quirk { (QUIRK_ROTOR_INERTIA, QUIRK_ROTOR_INERTIA) } else { ROTOR_INERTIA };
                let upper = world.bodies.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(hip + Vector::new(0.0, 0.0, z0 as f32))
                        .additional_mass_properties(upper_mass_properties(dir, rotor, ms))
                        .can_sleep(false),
                );
                if model.self_collision {
                    let (y, z) = if outboard { UPPER_BOX_OUTBOARD } else { UPPER_BOX_INBOARD };
                    let c = ColliderBuilder::cuboid(0.055, 0.005, 0.005)
                        .translation(Vector::new(dir * 0.06, side * y - chain_y, z))
                        .density(0.0)
                        .friction(model.link_friction as f32)
                        .friction_combine_rule(combine)
                        .collision_groups(upper_groups)
                        .active_hooks(upper_hooks);
                    world.colliders.insert_with_parent(c, upper, &mut world.bodies);
                }
                let knee_local = Vector::new(dir * UPPER_LINK as f32, 0.0, 0.0);
                let knee_world = hip + knee_local + Vector::new(0.0, 0.0, z0 as f32);
                // Lower link from the knee to the foot (at the leg plane).
                let foot_rel = Vector::new(foot0[0] as f32, 0.0, foot0[1] as f32) - knee_local;
                let link_dir = foot_rel / LOWER_LINK as f32;
                let frame = Rotation::from_rotation_arc(Vector::Z, link_dir);
                let lower_mass = if sprung { LOWER_MASS - SHOE_MASS } else { LOWER_MASS };
                let lower = world.bodies.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(knee_world)
                        .additional_mass_properties(MassProperties::with_principal_inertia_frame(
                            Vector::ZERO,
                            lower_mass * ms,
                            Vector::new(1.7062e-4, 1.7062e-4, 1.2e-6) * (lower_mass / LOWER_MASS) * ms,
                            frame,
                        ))
                        .can_sleep(false),
                );
                let shape = match model.foot {
                    FootShape::Box => ColliderBuilder::cuboid(0.005, 0.005, LOWER_BOX_LENGTH[i] / 2.0)
                        .position(Pose::from_parts(link_dir * 0.1, frame)),
                    FootShape::Capsule => ColliderBuilder::capsule_z(LOWER_LINK as f32 / 2.0, FOOT_RADIUS)
                        .position(Pose::from_parts(foot_rel / 2.0, frame)),
                };
                let foot_collider =
                    shape.density(0.0).friction(config.friction as f32).friction_combine_rule(combine).restitution(0.0);
                if sprung {
                    // The shoe carries the link's shape against the ground;
                    // the link keeps it against the other links only.
                    let shoe = world.bodies.insert(
                        RigidBodyBuilder::dynamic()
                            .translation(knee_world)
                            .additional_mass_properties(MassProperties::with_principal_inertia_frame(
                                link_dir * 0.1,
                                SHOE_MASS * ms,
                                Vector::new(1.7062e-4, 1.7062e-4, 1.2e-6) * (SHOE_MASS / LOWER_MASS) * ms,
                                frame,
                            ))
                            .can_sleep(false),
                    );
                    let links_only = InteractionGroups::new(Group::GROUP_1, Group::GROUP_1, InteractionTestMode::And);
                    if model.self_collision && !narrow {
                        let c = foot_collider.clone().collision_groups(links_only);
                        world.colliders.insert_with_parent(c, lower, &mut world.bodies);
                    }
                    world.colliders.insert_with_parent(
                        foot_collider.collision_groups(only_ground),
                        shoe,
                        &mut world.bodies,
                    );
                    let spring = PrismaticJointBuilder::new(link_dir)
                        .local_anchor1(Vector::ZERO)
                        .local_anchor2(Vector::ZERO)
                        .limits([-SHOE_TRAVEL, SHOE_TRAVEL])
                        .motor_model(MotorModel::ForceBased)
                        .motor_position(0.0, model.foot_spring_stiffness as f32, model.foot_spring_damping as f32)
                        .contacts_enabled(false);
                    world.impulse_joints.insert(lower, shoe, spring, true);
                    shoes.push(shoe);
                } else {
                    world.colliders.insert_with_parent(
                        foot_collider.collision_groups(lower_groups),
                        lower,
                        &mut world.bodies,
                    );
                }

                // Hip joints keep contacts on under self-collision: the
                // reference's rails (the upper links' grandparents) collide
                // with the upper links.
                let hip_joint = RevoluteJointBuilder::new(Vector::Y)
                    .local_anchor1(hip)
                    .local_anchor2(Vector::ZERO)
                    .contacts_enabled(model.self_collision);
                hips[i] = world.impulse_joints.insert(chassis, upper, hip_joint, true);
                let knee_joint = RevoluteJointBuilder::new(Vector::Y)
                    .local_anchor1(knee_local)
                    .local_anchor2(Vector::ZERO)
                    .contacts_enabled(false);
                world.impulse_joints.insert(upper, lower, knee_joint, true);
                uppers[i] = upper;
                lowers[i] = lower;
                // The loop closes in the leg plane.
                foot_anchor[i] = foot_rel - Vector::new(0.0, chain_offset, 0.0);
            }
            let (a, b) = (2 * leg_id, 2 * leg_id + 1);
            let closure = SphericalJointBuilder::new()
                .local_anchor1(foot_anchor[a])
                .local_anchor2(foot_anchor[b])
                .contacts_enabled(false);
            world.impulse_joints.insert(lowers[a], lowers[b], closure, true);
        }
        let rail_contacts = model
            .persistent_rail_contacts
            .then(|| super::manifold::PersistentRailContacts::new(rails, model.rail_point_source))
            .map(|h| if model.rail_stale_in_step { h.recording_in_step() } else { h });
        Self {
            world,
            chassis,
            uppers,
            lowers,
            hips,
            shoes,
            forward,
            foot_anchor,
            config,
            blown_up: false,
            rail_contacts,
        }
    }

    /// Every body's handle, in [`body_names`] order: the chassis, the upper
    /// bodies, the lower links.
    fn handles(&self) -> impl Iterator<Item = RigidBodyHandle> + '_ {
        std::iter::once(self.chassis).chain(self.uppers).chain(self.lowers).chain(self.shoes.iter().copied())
    }

    /// The contact pairs between two robot bodies, with each body's index in
    /// [`Robot::handles`] order and the pair's collider 1.
    fn robot_contact_pairs(&self) -> impl Iterator<Item = (usize, usize, &Collider, &ContactPair)> + '_ {
        let index = |h: Option<RigidBodyHandle>| h.and_then(|h| self.handles().position(|r| r == h));
        self.world.narrow_phase.contact_pairs().filter_map(move |pair| {
            let c1 = self.world.colliders.get(pair.collider1)?;
            let c2 = self.world.colliders.get(pair.collider2)?;
            Some((index(c1.parent())?, index(c2.parent())?, c1, pair))
        })
    }

    /// The link-link contact pairs with a non-zero impulse in the last physics
    /// step, as (body name, body name, force in N, the first pushing contact
    /// point in the chassis frame, the smallest gap in m among the pair's pushing
    /// points: negative is penetration, positive a speculative contact), for
    /// diagnostics.
    pub fn self_contacts(&self) -> Vec<(String, String, f64, [f64; 3], f64)> {
        let names = body_names();
        let mut out = Vec::new();
        for (a, b, c1, pair) in self.robot_contact_pairs() {
            let f = f64::from(pair.total_impulse_magnitude()) / self.config.physics_dt;
            if f > 0.0 {
                let pushing =
                    || pair.solver_manifolds().iter().flat_map(|m| m.points.iter()).filter(|p| p.data.impulse > 0.0);
                // Where: the first pushing point, in the chassis frame.
                let at = pushing().next().map(|p| {
                    let w = c1.position().transform_point(p.local_p1);
                    let p = self.body(self.chassis).position().inverse_transform_point(w);
                    [p.x, p.y, p.z].map(f64::from)
                });
                let at = at.unwrap_or([f64::NAN; 3]);
                let gap = pushing().map(|p| f64::from(p.dist)).fold(f64::INFINITY, f64::min);
                let name = |i: usize| names.get(i).cloned().unwrap_or_else(|| format!("shoe_{}", i - names.len()));
                out.push((name(a), name(b), f, at, gap));
            }
        }
        out
    }

    /// Each lower link's knee (the lower body's origin) in the chassis frame,
    /// in motor order, for diagnostics: the geometry puts the inboard knees
    /// at |x| >= HIP_X - UPPER_LINK whatever the motor angles, so anything
    /// closer is joint drift.
    pub fn knee_positions(&self) -> [[f64; 3]; 8] {
        let chassis = *self.body(self.chassis).position();
        self.lowers.map(|h| {
            let p = chassis.inverse_transform_point(self.body(h).translation());
            [p.x, p.y, p.z].map(f64::from)
        })
    }

    /// Per leg (leg order), the normal force (N) of its lower links' contacts
    /// with the ground in the last physics step, for diagnostics.
    pub fn ground_normal_forces(&self) -> [f64; 4] {
        let mut out = [0.0; 4];
        let lower = |h: Option<RigidBodyHandle>| {
            h.and_then(|h| self.lowers.iter().position(|&l| l == h).or_else(|| self.shoes.iter().position(|&l| l == h)))
        };
        for pair in self.world.narrow_phase.contact_pairs() {
            let (Some(c1), Some(c2)) =
                (self.world.colliders.get(pair.collider1), self.world.colliders.get(pair.collider2))
            else {
                continue;
            };
            let robot = |c: &Collider| c.parent().is_some_and(|h| self.handles().any(|r| r == h));
            let link = match (lower(c1.parent()), lower(c2.parent())) {
                (Some(i), None) if !robot(c2) => i,
                (None, Some(i)) if !robot(c1) => i,
                _ => continue,
            };
            out[link / 2] += f64::from(pair.total_impulse_magnitude()) / self.config.physics_dt;
        }
        out
    }

    /// Total normal force (N) of the contacts between robot links in the last
    /// physics step (0 without self-collision).
    pub fn self_contact_force(&self) -> f64 {
        let impulse = self
            .robot_contact_pairs()
            .fold(0.0f64, |sum, (_, _, _, pair)| sum + f64::from(pair.total_impulse_magnitude()));
        impulse / self.config.physics_dt
    }

    /// The configuration.
    pub fn config(&self) -> &RobotConfig {
        &self.config
    }

    fn body(&self, h: RigidBodyHandle) -> &RigidBody {
        &self.world.bodies[h]
    }

    /// The hip axis in world coordinates (the chassis' y axis).
    fn hip_axis(&self) -> Vector {
        *self.body(self.chassis).rotation() * Vector::Y
    }

    /// Rotation angle of upper body `i` about the hip axis, relative to the chassis.
    fn joint_angle(&self, i: usize) -> f64 {
        let rel = self.body(self.chassis).rotation().inverse() * *self.body(self.uppers[i]).rotation();
        let rel = if rel.w < 0.0 { -rel } else { rel };
        f64::from(2.0 * rel.y.atan2(rel.w))
    }

    fn joint_velocity(&self, i: usize) -> f64 {
        let w = self.body(self.uppers[i]).angvel() - self.body(self.chassis).angvel();
        f64::from(w.dot(self.hip_axis()))
    }

    /// Motor angle `i` in the motor convention (pi/2 = upper link horizontal,
    /// larger = foot lower).
    pub fn motor_angle(&self, i: usize) -> f64 {
        let q = self.joint_angle(i);
        if self.forward[i] { FRAC_PI_2 + q } else { FRAC_PI_2 - q }
    }

    /// Motor velocity `i` (rad/s) in the motor convention.
    pub fn motor_velocity(&self, i: usize) -> f64 {
        let w = self.joint_velocity(i);
        if self.forward[i] { w } else { -w }
    }

    /// All eight motor angles.
    pub fn motor_angles(&self) -> [f64; 8] {
        std::array::from_fn(|i| self.motor_angle(i))
    }

    /// Applies `torque` (N m, in the chassis frame) to the chassis over the
    /// next physics step.
    pub fn apply_chassis_torque(&mut self, torque: [f64; 3]) {
        let dt = self.config.physics_dt;
        let chassis = &mut self.world.bodies[self.chassis];
        let world = chassis.rotation() * v(torque[0] * dt, torque[1] * dt, torque[2] * dt);
        chassis.apply_torque_impulse(world, true);
    }

    /// Advances one physics step: the motors track `targets` (motor angles)
    /// through the DC-motor PD law, the PD loop seeing `observed_velocities`
    /// (the true ones when `None`), and `push` (N, world frame) acts on the
    /// chassis centre of mass. Returns the eight applied torques.
    pub fn step(&mut self, targets: &[f64; 8], observed_velocities: Option<&[f64; 8]>, push: [f64; 3]) -> [f64; 8] {
        let dt = self.config.physics_dt;
        let axis = self.hip_axis();
        let mut torques = [0.0; 8];
        let mut chassis_impulse = Vector::ZERO;
        for (i, torque) in torques.iter_mut().enumerate() {
            let (angle, vel) = (self.motor_angle(i), self.motor_velocity(i));
            let observed = observed_velocities.map_or(vel, |o| o[i]);
            *torque = self.config.motor.torque(targets[i], angle, observed, vel);
            let sign = if self.forward[i] { 1.0 } else { -1.0 };
            let impulse = axis * (sign * *torque * dt) as f32;
            self.world.bodies[self.uppers[i]].apply_torque_impulse(impulse, true);
            chassis_impulse -= impulse;
        }
        let chassis = &mut self.world.bodies[self.chassis];
        chassis.apply_torque_impulse(chassis_impulse, true);
        if push != [0.0; 3] {
            chassis.apply_impulse(v(push[0] * dt, push[1] * dt, push[2] * dt), true);
        }
        if self.config.model.rail_brake_torque > 0.0 {
            self.brake_hips_on_the_rails();
        }
        match &self.rail_contacts {
            Some(hooks) => {
                hooks.begin_step();
                self.world.step_with_events(hooks, &());
            }
            None => self.world.step(),
        }
        if self.config.model.rail_stick > 0.0 {
            self.stick_hips_on_the_rails();
        }
        // rapier 0.36 contains a non-finite body itself: it rolls the body back
        // to its last valid pose, zeroes and disables it, and reports it here.
        // A disabled chassis would go on as a frozen robot, so record it.
        self.blown_up |= !self.world.physics_pipeline.quarantine().is_empty();
        torques
    }

    /// Which hips' upper links engage the rails now, by
    /// [`ModelOptions::rail_stick_trigger`]: pushed on or touched the chassis
    /// in the last physics step, or hold a stale persistent point at the
    /// bodies' current poses. Indexed by motor; what the brake and the stick
    /// act on in the next physics step (public for the fidelity diagnostics).
    pub fn rail_engaged_hips(&self) -> [bool; 8] {
        let mut engaged = [false; 8];
        let trigger = self.config.model.rail_stick_trigger;
        if trigger == RailStickTrigger::Stale {
            if let Some(rails) = &self.rail_contacts {
                let depth = self.config.model.rail_stale_depth as f32;
                let stale = if self.config.model.rail_stale_in_step {
                    let lead = self.config.model.rail_stale_lead as f32;
                    rails.stale_ahead(&self.world.bodies, &self.world.colliders, depth, lead)
                } else {
                    rails.stale_colliders(&self.world.bodies, &self.world.colliders, depth)
                };
                for c in stale {
                    let parent = self.world.colliders.get(c).and_then(Collider::parent);
                    if let Some(u) = self.uppers.iter().position(|&h| Some(h) == parent) {
                        engaged[u] = true;
                    }
                }
            }
            return engaged;
        }
        for (a, b, _, pair) in self.robot_contact_pairs() {
            let hit = if trigger == RailStickTrigger::Touch {
                pair.manifolds().iter().flat_map(|m| m.points.iter()).any(|p| p.dist <= RAIL_TOUCH)
            } else {
                pair.total_impulse_magnitude() > 0.0
            };
            if hit {
                match (a, b) {
                    (0, u @ 1..=8) | (u @ 1..=8, 0) => engaged[u - 1] = true,
                    _ => {}
                }
            }
        }
        engaged
    }

    /// [`ModelOptions::rail_brake_torque`]: each engaged hip's joint gets a
    /// velocity motor at zero, up to that torque, for the next physics step;
    /// the others none.
    fn brake_hips_on_the_rails(&mut self) {
        let engaged = self.rail_engaged_hips();
        let torque = self.config.model.rail_brake_torque as f32;
        for (i, &h) in self.hips.iter().enumerate() {
            if let Some(joint) = self.world.impulse_joints.get_mut(h, false) {
                let cap = if engaged[i] { torque } else { 0.0 };
                joint
                    .data
                    .set_motor_velocity(JointAxis::AngX, 0.0, RAIL_BRAKE_DAMPING)
                    .set_motor_max_force(JointAxis::AngX, cap);
            }
        }
    }

    /// [`ModelOptions::rail_stick`]: each upper body that pushed on (or, by
    /// [`ModelOptions::rail_stick_trigger`], touched, or holds a stale point
    /// against) the chassis in the last physics step loses that fraction of its hip's
    /// relative angular velocity, the chassis taking the opposite impulse.
    fn stick_hips_on_the_rails(&mut self) {
        let touching = self.rail_engaged_hips();
        let f = self.config.model.rail_stick as f32;
        let axis = self.hip_axis();
        let chassis = self.body(self.chassis);
        let k_chassis = axis.dot(chassis.mass_properties().effective_world_inv_inertia * axis);
        // Upper i takes J_i and the chassis -sum(J): solved together, so that
        // each touching hip keeps exactly (1 - f) of its relative velocity,
        // whatever the chassis takes from the others.
        let mut rel_k = [(0.0f32, 0.0f32); 8];
        let (mut num, mut den) = (0.0f32, 1.0f32);
        for i in (0..8).filter(|&i| touching[i]) {
            let upper = self.body(self.uppers[i]);
            let rel = f * (upper.angvel() - chassis.angvel()).dot(axis);
            let k = axis.dot(upper.mass_properties().effective_world_inv_inertia * axis);
            if k > 0.0 {
                rel_k[i] = (rel, k);
                num += rel / k;
                den += k_chassis / k;
            }
        }
        let sum = -num / den;
        for (i, &(rel, k)) in rel_k.iter().enumerate().filter(|(_, rk)| rk.1 > 0.0) {
            let j = -(rel + sum * k_chassis) / k;
            self.world.bodies[self.uppers[i]].apply_torque_impulse(axis * j, true);
        }
        if sum != 0.0 {
            self.world.bodies[self.chassis].apply_torque_impulse(axis * -sum, true);
        }
    }

    /// The physics state (every body, collider, joint, contact and the
    /// broad phase) and the blow-up flag, as bytes.
    pub fn save_world(&self) -> Vec<u8> {
        let mut out = vec![u8::from(self.blown_up)];
        let world = bincode::serde::encode_to_vec(&self.world, bincode::config::standard())
            .expect("a physics world always serialises");
        out.extend_from_slice(&world);
        if let Some(rails) = &self.rail_contacts {
            out.extend_from_slice(&rails.save());
        }
        out
    }

    /// For `pmtg-fidelity replay --rail-poses`: motor `hip`'s upper link's box
    /// and the rail plates on its side of the chassis (with
    /// [`ModelOptions::persistent_rail_contacts`]), each as its half extents
    /// and its world pose (x, y, z, quaternion x, y, z, w); the link first.
    pub fn rail_boxes(&self, hip: usize) -> Vec<([f32; 3], [f32; 7])> {
        let Some(rails) = &self.rail_contacts else { return Vec::new() };
        let chassis = *self.world.bodies[self.chassis].position();
        let side = |c: &Collider| chassis.inverse_transform_point(c.position().translation).y;
        let as_box = |c: &Collider| {
            let h = c.shape().as_cuboid().map_or(Vector::ZERO, |b| b.half_extents);
            let p = c.position();
            let (t, q) = (p.translation, p.rotation);
            ([h.x, h.y, h.z], [t.x, t.y, t.z, q.x, q.y, q.z, q.w])
        };
        let mut out = Vec::new();
        let link: Vec<&Collider> = self.world.bodies[self.uppers[hip]]
            .colliders()
            .iter()
            .filter_map(|&c| self.world.colliders.get(c))
            .collect();
        let Some(first) = link.first() else { return out };
        let y = side(first);
        out.push(as_box(first));
        for &r in rails.rails() {
            if let Some(c) = self.world.colliders.get(r)
                && side(c).signum() == y.signum()
            {
                out.push(as_box(c));
            }
        }
        out
    }

    /// How many rail contact points [`ModelOptions::persistent_rail_contacts`]
    /// keeps now (0 without it).
    pub fn stored_rail_points(&self) -> usize {
        self.rail_contacts.as_ref().map_or(0, super::manifold::PersistentRailContacts::stored_points)
    }

    /// Restores what [`Robot::save_world`] wrote into a robot built from the
    /// same config; refuses bytes that are not such a world (its body count
    /// and kinds must be this robot's).
    pub fn load_world(&mut self, bytes: &[u8]) -> Result<(), String> {
        let (&flag, rest) = bytes.split_first().ok_or("empty physics state")?;
        let blown_up = match flag {
            0 => false,
            1 => true,
            b => return Err(format!("physics state flag {b} is neither 0 nor 1")),
        };
        let limits = bincode::config::standard().with_limit::<{ 64 << 20 }>();
        let (world, mut used): (PhysicsWorld, usize) =
            bincode::serde::decode_from_slice(rest, limits).map_err(|e| format!("physics state: {e}"))?;
        if let Some(rails) = &self.rail_contacts {
            used += rails.load(&rest[used..])?;
        }
        if used != rest.len() {
            return Err(format!("physics state: {} unexpected trailing bytes", rest.len() - used));
        }
        let same = world.bodies.len() == self.world.bodies.len()
            && world.colliders.len() == self.world.colliders.len()
            && world.impulse_joints.len() == self.world.impulse_joints.len()
            && self
                .handles()
                .all(|h| world.bodies.get(h).is_some_and(|b| b.body_type() == self.world.bodies[h].body_type()));
        if !same {
            return Err("physics state: its bodies, colliders or joints are not this robot's".into());
        }
        let finite = world.bodies.iter().all(|(_, b)| {
            let (p, q, v, w) = (b.translation(), b.rotation(), b.linvel(), b.angvel());
            [p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z].iter().all(|x| x.is_finite())
        });
        if !finite && !blown_up {
            return Err("physics state: a body's pose or velocity is not finite".into());
        }
        let params = &world.integration_parameters;
        if params.dt != self.world.integration_parameters.dt {
            return Err(format!(
                "physics state: step {} s, this robot's {} s",
                params.dt, self.world.integration_parameters.dt
            ));
        }
        let PhysicsWorld {
            islands,
            broad_phase,
            narrow_phase,
            bodies,
            colliders,
            impulse_joints,
            multibody_joints,
            soft_bodies,
            ..
        } = world;
        self.world.islands = islands;
        self.world.broad_phase = broad_phase;
        self.world.narrow_phase = narrow_phase;
        self.world.bodies = bodies;
        self.world.colliders = colliders;
        self.world.impulse_joints = impulse_joints;
        self.world.multibody_joints = multibody_joints;
        self.world.soft_bodies = soft_bodies;
        self.blown_up = blown_up;
        Ok(())
    }

    /// Chassis position (m).
    pub fn base_position(&self) -> [f64; 3] {
        let p = self.body(self.chassis).translation();
        [f64::from(p.x), f64::from(p.y), f64::from(p.z)]
    }

    /// Chassis linear velocity (m/s, world frame).
    pub fn base_velocity(&self) -> [f64; 3] {
        let p = self.body(self.chassis).linvel();
        [f64::from(p.x), f64::from(p.y), f64::from(p.z)]
    }

    /// Heading of the chassis about the world z axis (rad, 0 = facing +x).
    pub fn yaw(&self) -> f64 {
        let x = *self.body(self.chassis).rotation() * Vector::X;
        f64::from(x.y.atan2(x.x))
    }

    /// World z of the chassis' up axis (1 upright, 0 on its side).
    pub fn up_z(&self) -> f64 {
        f64::from((*self.body(self.chassis).rotation() * Vector::Z).z)
    }

    /// IMU: roll, pitch (rad) and roll rate, pitch rate (rad/s, body frame).
    pub fn imu(&self) -> [f64; 4] {
        let b = self.body(self.chassis);
        let (_yaw, pitch, roll) = b.rotation().to_euler(rapier3d::glamx::EulerRot::ZYX);
        let w = b.rotation().inverse() * b.angvel();
        [f64::from(roll), f64::from(pitch), f64::from(w.x), f64::from(w.y)]
    }

    /// Every body: the chassis, then the upper bodies, then the lower links,
    /// then the sprung feet's shoes if any.
    fn bodies(&self) -> impl Iterator<Item = &RigidBody> {
        self.handles().map(|h| self.body(h))
    }

    /// World position of motor `i`'s lower-link foot anchor.
    fn foot_anchor_world(&self, i: usize) -> Vector {
        self.body(self.lowers[i]).position().transform_point(self.foot_anchor[i])
    }

    /// What a frame draws, in world coordinates: the chassis pose
    /// (position, quaternion `[x, y, z, w]`) and per motor (motor order) its
    /// hip, knee and foot point.
    pub fn render_parts(&self) -> RenderParts {
        let v = |p: Vector| [p.x, p.y, p.z].map(f64::from);
        let c = self.body(self.chassis);
        let q = *c.rotation();
        RenderParts {
            chassis: (v(c.translation()), [q.x, q.y, q.z, q.w].map(f64::from)),
            hips: self.uppers.map(|h| v(self.body(h).translation())),
            knees: self.lowers.map(|h| v(self.body(h).translation())),
            feet: std::array::from_fn(|i| v(self.foot_anchor_world(i))),
        }
    }

    /// Per leg, the distance between the two lower links' foot points (m):
    /// how well the loop closure holds.
    pub fn foot_gaps(&self) -> [f64; 4] {
        std::array::from_fn(|l| f64::from(self.foot_anchor_world(2 * l).distance(self.foot_anchor_world(2 * l + 1))))
    }

    /// World foot positions (m), the mid-point of each leg's two foot anchors.
    pub fn foot_positions(&self) -> [[f64; 3]; 4] {
        std::array::from_fn(|l| {
            let m = (self.foot_anchor_world(2 * l) + self.foot_anchor_world(2 * l + 1)) / 2.0;
            [f64::from(m.x), f64::from(m.y), f64::from(m.z)]
        })
    }

    /// Position and orientation quaternion `[px, py, pz, qx, qy, qz, qw]` of
    /// every body, in [`body_names`] order (body origins: chassis centre,
    /// hip axes for upper bodies, knees for lower links).
    pub fn body_poses(&self) -> Vec<[f64; 7]> {
        // The named bodies only: a shoe moves with its lower link.
        self.bodies()
            .take(1 + self.uppers.len() + self.lowers.len())
            .map(|b| {
                let (p, q) = (b.translation(), *b.rotation());
                [p.x, p.y, p.z, q.x, q.y, q.z, q.w].map(f64::from)
            })
            .collect()
    }

    /// Total linear momentum of the robot (kg m/s).
    pub fn momentum(&self) -> [f64; 3] {
        let m: Vector = self.bodies().map(|b| b.linvel() * b.mass()).sum();
        [f64::from(m.x), f64::from(m.y), f64::from(m.z)]
    }

    /// Total mass (kg), as rapier sees it (0 before the first step).
    pub fn mass(&self) -> f64 {
        self.bodies().map(|b| f64::from(b.mass())).sum()
    }

    /// Whether every body's state is finite.
    /// Test hook: puts NaN into the chassis velocity, as a solver blow-up
    /// would (the env's `debug_blowup_at_step`).
    pub fn corrupt_state(&mut self) {
        self.world.bodies[self.chassis].set_linvel(Vector::splat(f32::NAN), true);
    }

    /// Whether the simulation is sound: no body was ever quarantined by
    /// rapier for non-finite state, and every pose and velocity is finite.
    pub fn is_finite(&self) -> bool {
        !self.blown_up
            && self.bodies().all(|b| {
                b.translation().is_finite()
                    && b.linvel().is_finite()
                    && b.angvel().is_finite()
                    && b.rotation().is_finite()
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stand(robot: &mut Robot, seconds: f64) {
        let targets = [FRAC_PI_2; 8];
        for _ in 0..(seconds / robot.config().physics_dt).round() as usize {
            robot.step(&targets, None, [0.0; 3]);
        }
    }

    #[test]
    fn the_model_weighs_six_kilograms_and_starts_in_the_reference_pose() {
        let mut r = Robot::new(RobotConfig::default());
        for i in 0..8 {
            assert!((r.motor_angle(i) - FRAC_PI_2).abs() < 1e-6, "motor {i}: {}", r.motor_angle(i));
        }
        assert!(r.foot_gaps().iter().all(|&g| g < 1e-5), "{:?}", r.foot_gaps());
        let feet = r.foot_positions();
        assert!(feet.iter().all(|f| (f[2] - (0.2 - 0.1636)).abs() < 1e-3), "{feet:?}");
        assert_eq!(body_names().len(), r.body_poses().len());
        // rapier folds the mass properties in at the first step.
        r.step(&[FRAC_PI_2; 8], None, [0.0; 3]);
        assert!((r.mass() - 6.0).abs() < 1e-4, "{}", r.mass());
        assert!((r.mass() - f64::from(TOTAL_MASS)).abs() < 1e-4);
    }

    #[test]
    fn standing_settles_near_the_reference_height_with_the_loop_closed() {
        let mut r = Robot::new(RobotConfig::default());
        stand(&mut r, 2.0);
        let h = r.base_position()[2];
        assert!(r.is_finite());
        assert!((0.145..0.175).contains(&h), "height {h}");
        assert!(r.up_z() > 0.999, "{}", r.up_z());
        assert!(r.foot_gaps().iter().all(|&g| g < 1e-3), "{:?}", r.foot_gaps());
    }

    #[test]
    fn sprung_feet_keep_the_mass_and_sink_by_about_weight_over_stiffness() {
        let with = |k: f64| {
            let model = ModelOptions { foot_spring_stiffness: k, ..ModelOptions::default() };
            let mut r = Robot::new(RobotConfig { model, ..RobotConfig::default() });
            stand(&mut r, 2.0);
            assert!(r.is_finite() && r.up_z() > 0.999, "k = {k}");
            assert!(r.foot_gaps().iter().all(|&g| g < 1e-3), "k = {k}: {:?}", r.foot_gaps());
            assert!((r.mass() - 6.0).abs() < 1e-4, "k = {k}: mass {}", r.mass());
            assert_eq!(r.body_poses().len(), body_names().len(), "k = {k}: the shoes are not named bodies");
            (r.base_position()[2], r.ground_normal_forces().iter().sum::<f64>())
        };
        let (rigid, w_rigid) = with(0.0);
        let (soft, w_soft) = with(3000.0);
        // The whole weight stands on the shoes, and 8 springs of 3 kN/m under
        // about 60 N give a few mm (the spring motor is not exactly linear).
        assert!((w_soft - 60.0).abs() < 3.0 && (w_rigid - 60.0).abs() < 3.0, "{w_rigid} {w_soft}");
        let sink = rigid - soft;
        assert!((0.001..0.01).contains(&sink), "rigid {rigid}, sprung {soft}: sank {sink}");
    }

    #[test]
    fn a_positive_motor_torque_increases_the_motor_angle() {
        // Robot in free fall without gravity or ground: only the motors act.
        let mut r = Robot::new(RobotConfig { ground: false, gravity: 0.0, ..RobotConfig::default() });
        let mut targets = [FRAC_PI_2; 8];
        targets[3] = FRAC_PI_2 + 0.2; // back-left R
        targets[4] = FRAC_PI_2 - 0.2; // front-right L
        for _ in 0..200 {
            r.step(&targets, None, [0.0; 3]);
        }
        // Each chain is coupled to its twin through the five-bar: both move the right way.
        assert!(r.motor_angle(3) > FRAC_PI_2 + 0.05, "{}", r.motor_angle(3));
        assert!(r.motor_angle(4) < FRAC_PI_2 - 0.05, "{}", r.motor_angle(4));
    }
}
