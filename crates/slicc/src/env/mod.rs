//! The cooperative-transport task of paper section III and the multi-agent environment API it
//! implements.

pub mod actions;
pub mod api;
pub mod config;
pub mod dynamics;
pub mod matrix_game;
pub mod reward;
pub mod transport;

pub use actions::{ActionSet, Increment};
pub use api::{AgentSpec, EnvError, MultiAgentEnv, StepStatus};
pub use config::TransportConfig;
pub use dynamics::RobotState;
pub use matrix_game::MatrixGame;
pub use reward::{RewardPrototype, RewardTerms};
pub use transport::{EpisodeOutcome, StepInfo, TransportEnv};
