//! The cooperative-transport task of paper section III, the multi-agent environment API it
//! implements, and a user's own task behind the same API (`custom.rs`, `roles.rs`).

pub mod actions;
pub mod api;
pub mod config;
pub mod custom;
pub mod doorway;
pub mod dynamics;
pub mod formation;
pub mod kinematic;
pub mod malfunction;
pub mod matrix_game;
pub mod matrix_task;
pub mod physics_config;
pub mod reward;
pub mod robot;
pub mod roles;
pub mod simulator;
pub mod task;

pub use actions::{ActionSet, Increment};
pub use api::{AgentSpec, EnvError, MultiAgentEnv, Outcome, StateSpec, StepStatus};
pub use config::TransportConfig;
pub use custom::{EnvFactory, LeaderObserves, RecordedAgent, TaskArgs, TaskConfig, TaskReward};
pub use doorway::{Door, DoorwayConfig};
pub use dynamics::RobotState;
pub use formation::{Formation, MAX_FOLLOWERS, MAX_ROBOTS};
pub use kinematic::{EpisodeOutcome, StepInfo, TransportEnv};
pub use malfunction::{Malfunction, MalfunctionConfig, Robot};
pub use matrix_game::MatrixGame;
pub use physics_config::{PhysicsConfig, Scaling, Simulator};
pub use reward::{RewardPrototype, RewardTerms};
pub use robot::RobotProfile;
pub use roles::RoleView;
pub use simulator::{PhysicsBuilder, Simulators, TransportTask};
