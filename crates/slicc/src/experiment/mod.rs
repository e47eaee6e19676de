//! Experiments: grids of runs (configs x seeds) that any scheduler can execute one index at a
//! time, the aggregation of finished runs into the paper's comparisons (section V-C), and the
//! measurements of what the paper claims without showing (a malfunction, section IV-B; one-way
//! communication, section IV-A).

pub mod benchmark;
pub mod communication;
pub mod followers;
pub mod malfunction;
pub mod matrix;
pub mod paper;
pub mod report;
pub mod stats;
pub mod sweep;
pub mod transfer;

pub use sweep::{Sweep, SweepRun, execute, run_one, run_one_with};
