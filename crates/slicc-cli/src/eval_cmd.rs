//! `slicc eval`: greedy evaluation of a trained run.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use slicc::train::eval::{evaluate, trajectory_csv};
use slicc::train::run::{load_trained, trained_episodes};

use crate::CliResult;

/// Evaluate a trained run greedily (epsilon = 0): success ratio, episode reward, and how
/// episodes failed.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The run directory (as written by `slicc train`).
    #[arg(long, value_name = "DIR")]
    run: PathBuf,
    /// Evaluation episodes.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of the evaluation stream (initial states and noise) [default: the run's seed].
    #[arg(long)]
    seed: Option<u64>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Write every step of the first episode to this CSV file.
    #[arg(long, value_name = "FILE")]
    trajectory: Option<PathBuf>,
}

pub fn run(a: EvalArgs) -> CliResult {
    if a.episodes == 0 || a.episodes > 10_000_000 {
        return Err(format!("--episodes {}: allowed is 1 to 10000000", a.episodes).into());
    }
    let (config, mut learner) = load_trained(&a.run)?;
    let seed = a.seed.unwrap_or(config.seed);
    // The robots as they were when these weights were saved (a malfunction may have begun).
    let trained = trained_episodes(&a.run, &config)?;
    let (report, trajectory) = evaluate(&config.env, learner.as_mut(), a.episodes, seed, trained)?;
    if let Some(path) = &a.trajectory {
        let text = trajectory_csv(&trajectory, &config.env.actions);
        slicc::fsio::write_atomic(path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} ({}), {} greedy episodes, evaluation seed {seed}",
            a.run.display(),
            config.learner.name(),
            report.episodes
        );
        println!(
            "success ratio   {:.3}  ({} of {})",
            report.success_ratio, report.successes, report.episodes
        );
        println!(
            "episode reward  {:.3} ± {:.3} (95% CI), std {:.3}",
            report.reward_mean, report.reward_ci95, report.reward_std
        );
        println!("episode length  {:.1}", report.length_mean);
        println!("failures by condition (an episode can fail several):");
        println!(
            "  (1) formation left ±{} m   {}",
            config.env.episode.success_distance, report.failed_formation
        );
        println!("  (2) not at target at end    {}", report.failed_target);
        println!(
            "  (3) shorter than {} steps  {}",
            config.env.episode.success_min_steps, report.failed_length
        );
        println!("  object dropped (terminated) {}", report.dropped);
        if let Some(p) = &a.trajectory {
            println!("trajectory of episode 1: {}", p.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
