//! The cooperative-transport task of paper section III and the multi-agent environment API it
//! implements.

pub mod actions;
pub mod api;
pub mod config;
pub mod dynamics;
pub mod formation;
pub mod kinematic;
pub mod malfunction;
pub mod matrix_game;
pub mod physics_config;
pub mod reward;
pub mod robot;
pub mod simulator;
pub mod task;

pub use actions::{ActionSet, Increment};
pub use api::{AgentSpec, EnvError, MultiAgentEnv, StepStatus};
pub use config::TransportConfig;
pub use dynamics::RobotState;
pub use formation::{Formation, MAX_FOLLOWERS, MAX_ROBOTS};
pub use kinematic::{EpisodeOutcome, StepInfo, TransportEnv};
pub use malfunction::{Malfunction, MalfunctionConfig, Robot};
pub use matrix_game::MatrixGame;
pub use physics_config::{PhysicsConfig, Scaling, Simulator};
pub use reward::{RewardPrototype, RewardTerms};
pub use robot::RobotProfile;
pub use simulator::{TransportTask, build as build_task};
