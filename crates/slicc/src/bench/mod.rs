//! The training step's cost, as data: each part of a step timed at the configured sizes beside
//! its floor, and the whole training loop's environment steps per second for each learner.
//! `slicc bench` prints them; the figures and their history are in docs/performance.md.
//!
//! A floor is the part's multiply-adds at this machine's GEMM rate plus Adam's pass over the
//! parameters at its streaming bandwidth, both measured in the same run ([`Rates`]), so a
//! ratio to the floor means the same on any machine. Times here are medians of wall-clock
//! samples: they are for reading, never for a test's verdict.

mod components;
mod kernels;
mod timing;
mod training_loop;

pub use components::{Component, StepTimes, time_step};
pub use kernels::{KernelTime, time_kernels};
pub use timing::{Rates, median_by, time};
pub use training_loop::{
    LoopRate, ParallelRound, TeamCost, loop_rate, loop_rate_of, parallel_rounds, team_cost,
};

use thiserror::Error;

use crate::env::EnvError;
use crate::error::ConfigError;
use crate::train::episode::EpisodeError;

/// A benchmark could not build or run what it times.
#[derive(Debug, Error)]
pub enum BenchError {
    /// The config is not valid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The environment refused a step.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A training episode failed.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// A setting could not be applied.
    #[error(transparent)]
    ConfigFile(#[from] crate::train::ConfigFileError),
}
