//! The Minitaur quadruped (Ghost Robotics), simulated with rapier3d, and the
//! paper's speed-tracking locomotion task (section 4 and appendix).
//!
//! * [`leg`]: the leg model (swing, extension) and its conversion to motor
//!   angles, and the five-bar forward kinematics.
//! * [`motor`]: the DC-motor PD law.
//! * [`robot`]: the rigid-body model (chassis, four five-bar legs) in rapier.
//! * [`env`]: the `minitaur` environment: PMTG or reactive control, the
//!   observation and the stepping.
//! * [`settings`]: the typed settings, parsed once from the config.
//! * [`task`]: the speed profile, the reward and the random pushes.
//! * [`info`]: the info row's layout and values.
//! * [`schema`]: the env family and its config schema.
//! * [`manifold`]: Bullet's persistent contact points, for the rail contact.
//! * [`randomize`]: per-episode domain randomisation specs.

pub mod env;
pub mod info;
pub mod leg;
pub mod manifold;
pub mod motor;
pub mod randomize;
pub mod robot;
pub mod schema;
pub mod settings;
pub mod task;
