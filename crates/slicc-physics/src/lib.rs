//! A rigid-body simulator of the SLiCC transport task (paper section V-D): differential-drive
//! robots with real profiles (TurtleBot3 Burger, Kobuki, LoCoBot) carrying an object held by
//! soft revolute joints, stepped by rapier2d at a fine physics rate under the 10 Hz decision
//! step. [`PhysicsEnv`] implements the same environment trait as the kinematic task, with the
//! same observations, rewards and success conditions, so any learner trains or runs on it.
//!
//! Hand [`simulators`] to whatever builds, trains or evaluates a `env.simulator = "physics"`
//! config (`EnvSource::Builtin(slicc_physics::simulators())` for training and sweeps).

pub mod drive;
pub mod env;
pub mod world;

pub use drive::{DiffDrive, Twist};
pub use env::PhysicsEnv;
pub use world::{BodyState, RobotWorld};

/// The kinematic model and this simulator: what [`slicc::env::Simulators::build`] (and with
/// it training, evaluation and `slicc transfer`) needs to build `simulator = "physics"`
/// environments.
pub fn simulators() -> slicc::env::Simulators {
    slicc::env::Simulators::with_physics(|config, seed| {
        Ok(Box::new(PhysicsEnv::new(config.clone(), seed)?))
    })
}

/// Where a run's environments come from when it may use this simulator: the built-in tasks,
/// with [`simulators`].
pub fn source() -> slicc::train::EnvSource {
    slicc::train::EnvSource::Builtin(simulators())
}
