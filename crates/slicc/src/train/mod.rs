//! Training: running episodes of any [`crate::env::MultiAgentEnv`] with any
//! [`crate::learn::Learner`] (Algorithm 1's loops).

pub mod episode;

pub use episode::{EpisodeRunner, EpisodeSummary};
