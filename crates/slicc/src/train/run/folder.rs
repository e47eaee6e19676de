//! The run folder: its layout, and what reads it (is a run complete, how far has it got,
//! its checkpoints, its trained policy) for every front end; the weights file's writer too.
//! The run's writer is [`super::Run`]. Layout of a run directory:
//!
//! ```text
//! config.toml                  the fully resolved config (seed included)
//! metrics.csv                  one row per episode (deterministic)
//! timing.csv                   wall-clock seconds since the start (summed over resumes), steps/s
//! eval.csv                     periodic greedy evaluation (deterministic)
//! tb/events.out.tfevents.*     TensorBoard scalars
//! checkpoints/ckpt-NNNNNN.safetensors   full state after episode NNNNNN (last K kept)
//! weights.safetensors          the policy networks (`Learner::networks`: the running average
//!                              with learn.policy_average, else the online ones), written
//!                              just before each checkpoint
//! ```

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::RunError;
use crate::checkpoint::StateReader;
use crate::learn::Learner;
use crate::nn::safetensors_io::{self, WeightsError};
use crate::train::config::RunConfig;
use crate::train::csv_table::CsvTable;

/// The files of a run directory.
pub mod files {
    /// The resolved config.
    pub const CONFIG: &str = "config.toml";
    /// Per-episode metrics.
    pub const METRICS: &str = "metrics.csv";
    /// The lock file a writing process holds (`flock`), with its pid and host.
    pub const LOCK: &str = ".lock";
    /// Per-episode wall-clock figures.
    pub const TIMING: &str = "timing.csv";
    /// Periodic greedy evaluations.
    pub const EVAL: &str = "eval.csv";
    /// TensorBoard directory.
    pub const TENSORBOARD: &str = "tb";
    /// Checkpoint directory.
    pub const CHECKPOINTS: &str = "checkpoints";
    /// The latest policy networks (the running average, or the online ones).
    pub const WEIGHTS: &str = "weights.safetensors";
}

/// The header of `timing.csv`.
pub(super) const TIMING_HEADER: &str = "episode,wall_seconds,steps_per_second,kernels";
/// `timing.csv`'s header before it named the kernel path: such a file is given the column
/// (empty in its old rows) when its run resumes.
pub(super) const TIMING_HEADER_BEFORE_KERNELS: &str = "episode,wall_seconds,steps_per_second";
/// The header of `eval.csv`.
pub const EVAL_HEADER: &str =
    "episode,episodes,success_ratio,reward_mean,reward_ci95,length_mean,dropped,steps";

/// Whether the run in `dir` has finished `episodes` episodes, or, with a step budget
/// (`steps > 0`), taken `steps` environment steps: its newest checkpoint verifies and was
/// written after episode `episodes` or at the budget. Reads, never writes.
pub fn is_complete(dir: &Path, episodes: usize, steps: u64) -> bool {
    let want = format!("ckpt-{episodes:06}.safetensors");
    checkpoints(dir).first().is_some_and(|p| {
        let Some(state) = std::fs::read(p)
            .ok()
            .and_then(|b| StateReader::from_bytes(&b, "").ok())
        else {
            return false;
        };
        p.file_name().and_then(|n| n.to_str()) == Some(want.as_str())
            || (steps > 0
                && state
                    .value::<u64>("run.total_steps")
                    .is_ok_and(|taken| taken >= steps))
    })
}

/// Episodes logged in the run in `dir` so far: the rows of its metrics.csv (0 without one). A
/// killed run may have logged episodes past its last checkpoint, which a resume drops.
pub fn logged_episodes(dir: &Path) -> usize {
    CsvTable::read_tail(&dir.join(files::METRICS)).map_or(0, |t| t.rows)
}

/// Environment steps logged in the run in `dir` so far: the last `total_steps` of its
/// metrics.csv (0 without one).
pub fn logged_steps(dir: &Path) -> u64 {
    let Ok(t) = CsvTable::read_tail(&dir.join(files::METRICS)) else {
        return 0;
    };
    t.header
        .iter()
        .position(|h| h == "total_steps")
        .and_then(|c| t.last?.get(c).parse().ok())
        .unwrap_or(0)
}

/// Checkpoint files of a run, newest first.
pub fn checkpoints(dir: &Path) -> Vec<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir.join(files::CHECKPOINTS))
        .map(|it| {
            it.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("ckpt-") && n.ends_with(".safetensors"))
                })
                .collect()
        })
        .unwrap_or_default();
    found.sort();
    found.reverse();
    found
}

/// Writes a learner's policy networks (`Learner::networks`: the online ones, or their running
/// averages with `learn.policy_average`) as `weights.safetensors`, with the number of training
/// episodes behind them in the metadata (read back by [`trained_episodes`]).
pub fn save_weights(
    path: &Path,
    learner: &dyn Learner,
    episodes: usize,
) -> Result<(), WeightsError> {
    let nets = learner.networks();
    let meta = HashMap::from([(
        "slicc".to_owned(),
        format!(
            "{{\"learner\":\"{}\",\"version\":\"{}\",\"episodes\":{episodes}}}",
            learner.kind().name(),
            env!("CARGO_PKG_VERSION")
        ),
    )]);
    write_networks(path, &nets, meta)
}

/// Writes named networks to `path` atomically, as safetensors.
pub fn write_networks(
    path: &Path,
    nets: &[(&str, &crate::nn::Mlp)],
    metadata: HashMap<String, String>,
) -> Result<(), WeightsError> {
    let shown = path.display().to_string();
    let bytes = safetensors_io::to_bytes(nets, metadata).map_err(|e| WeightsError::Format {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    crate::fsio::write_atomic(path, &bytes).map_err(|source| WeightsError::Io {
        path: shown,
        source,
    })
}

/// How many training episodes the weights of the run in `dir` have behind them, so an
/// evaluation meets the robots as they were then (a malfunction may have started). Weights
/// written before this was recorded count as the whole run.
pub fn trained_episodes(dir: &Path, config: &RunConfig) -> Result<usize, RunError> {
    let meta = safetensors_io::read_metadata(&dir.join(files::WEIGHTS))?;
    Ok(meta
        .get("slicc")
        .and_then(|json| serde_json::from_str::<serde_json::Value>(json).ok())
        .and_then(|v| v.get("episodes").and_then(|e| e.as_u64()))
        .map_or(config.episodes, |e| e as usize))
}

/// A trained run loaded for evaluation: its config and its learner with the saved weights.
pub fn load_trained(dir: &Path) -> Result<(RunConfig, Box<dyn Learner>), RunError> {
    let config = RunConfig::load_run(&dir.join(files::CONFIG))?;
    let agents = config.agents();
    let mut learner = crate::learn::build_with_state(
        config.learner,
        &config.learn,
        &agents,
        config.task.state.as_ref(),
        config.seed,
    );
    let weights = dir.join(files::WEIGHTS);
    {
        let mut nets = learner.networks_mut();
        safetensors_io::load(&weights, &mut nets)?;
    }
    learner.sync_targets();
    Ok((config, learner))
}
