//! `slicc experiment communication`: trained SLiCC policies run as two robots over a lossy
//! one-way link (paper section IV-A).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use slicc::experiment::communication::{OneWayReport, evaluate_one_way, markdown};
use slicc::train::eval::evaluate;
use slicc::train::run::{load_trained, trained_episodes};

use crate::CliResult;

#[derive(Debug, Args)]
pub struct CommunicationArgs {
    /// Trained SLiCC run directories (as `slicc train` writes them).
    #[arg(required = true, value_name = "RUN")]
    runs: Vec<PathBuf>,
    /// Loss rates to evaluate: probabilities that the link drops a message.
    #[arg(long, value_delimiter = ',', default_value = "0,0.1,0.25,0.5,0.75,1")]
    loss: Vec<f64>,
    /// Greedy episodes per run and loss rate.
    #[arg(long, default_value_t = 200)]
    episodes: usize,
    /// Evaluation seed [default: each run's own].
    #[arg(long)]
    seed: Option<u64>,
    /// Also write the table (Markdown) to this file.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

/// More greedy episodes than this are refused (a typo, not an experiment).
const MAX_EPISODES: usize = 10_000_000;

pub fn run(a: CommunicationArgs) -> CliResult {
    if a.episodes == 0 || a.episodes > MAX_EPISODES {
        return Err(format!("--episodes {}: allowed is 1 to {MAX_EPISODES}", a.episodes).into());
    }
    if let Some(bad) = a.loss.iter().find(|l| !(0.0..=1.0).contains(*l)) {
        return Err(format!(
            "--loss {bad}: a loss rate is a probability, allowed is 0 to 1 (e.g. --loss 0,0.1,0.5)"
        )
        .into());
    }
    let mut text = String::new();
    for dir in &a.runs {
        let (config, mut learner) = load_trained(dir)?;
        config.require_transport("slicc experiment communication")?;
        let trained = trained_episodes(dir, &config)?;
        let seed = a.seed.unwrap_or(config.seed);
        let (joint, _) = evaluate(
            &slicc_physics::simulators(),
            &config.env,
            learner.as_mut(),
            a.episodes,
            seed,
            trained,
        )?;
        let apart = |loss: f64| {
            evaluate_one_way(
                &slicc_physics::simulators(),
                &config.env,
                learner.as_ref(),
                a.episodes,
                seed,
                trained,
                loss,
            )
            .map_err(|e| format!("{}: {e}", dir.display()))
        };
        // The check: with a perfect link the robots apart are the joint policy, bit for bit.
        let perfect = apart(0.0)?;
        if perfect.successes != joint.successes
            || perfect.reward_mean.to_bits() != joint.reward_mean.to_bits()
            || perfect.length_mean.to_bits() != joint.length_mean.to_bits()
        {
            return Err(format!(
                "{}: the robots apart over a perfect link differ from the joint policy \
                 (success {} vs {}, reward {} vs {}): a bug, please report it",
                dir.display(),
                perfect.successes,
                joint.successes,
                perfect.reward_mean,
                joint.reward_mean
            )
            .into());
        }
        let mut reports: Vec<OneWayReport> = Vec::new();
        for &loss in &a.loss {
            reports.push(if loss == 0.0 {
                perfect.clone()
            } else {
                apart(loss)?
            });
        }
        text.push_str(&format!(
            "## {} (evaluation seed {seed}, weights after {trained} episodes)\n\nJoint policy \
             (both robots in one process): success {:.3}, reward {:.2} ± {:.2}. With a perfect \
             link the robots apart give exactly this (checked).\n\n{}\n",
            dir.display(),
            joint.success_ratio,
            joint.reward_mean,
            joint.reward_ci95,
            markdown(&reports)
        ));
    }
    print!("{text}");
    if let Some(path) = &a.out {
        slicc::fsio::write_atomic(path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("written: {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
