//! Training: running episodes of any [`crate::env::MultiAgentEnv`] with any
//! [`crate::learn::Learner`] (Algorithm 1's loops), the run configuration, and a run's outputs.

pub mod config;
pub mod csv_table;
pub mod episode;
pub mod eval;
pub mod metrics;
pub mod run;
pub mod tensorboard;
pub mod trainer;

pub use config::{ConfigFileError, EvalConfig, ExploreConfig, OutputConfig, RunConfig};
pub use episode::{EpisodeRunner, EpisodeSummary};
pub use eval::{EvalReport, evaluate, evaluate_task};
pub use metrics::EpisodeRecord;
pub use run::{ResumeInfo, Run, RunError};
pub use trainer::{EnvSource, Trainer};
