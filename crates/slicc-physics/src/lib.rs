//! A rigid-body simulator of the SLiCC transport task (paper section V-D): differential-drive
//! robots with real profiles (TurtleBot3 Burger, Kobuki, LoCoBot) carrying an object held by
//! soft revolute joints, stepped by rapier2d at a fine physics rate under the 10 Hz decision
//! step. [`PhysicsEnv`] implements the same environment trait as the kinematic task, with the
//! same observations, rewards and success conditions, so any learner trains or runs on it.
//!
//! Call [`install`] once to let `env.simulator = "physics"` configs build it.

pub mod drive;
pub mod env;
pub mod world;

pub use drive::{DiffDrive, Twist};
pub use env::PhysicsEnv;
pub use world::{BodyState, RobotWorld};

/// Registers this simulator with the core crate, so [`slicc::env::build_task`] (and with it
/// training, evaluation and `slicc transfer`) can build `simulator = "physics"` environments.
pub fn install() {
    slicc::env::simulator::install_physics(|config, seed| {
        Ok(Box::new(PhysicsEnv::new(config.clone(), seed)?))
    });
}
