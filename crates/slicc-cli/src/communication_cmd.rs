//! `slicc experiment communication`: trained SLiCC policies run as two robots over a lossy
//! one-way link (paper section IV-A).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use slicc::experiment::communication::{OneWayReport, evaluate_one_way, markdown};
use slicc::train::eval::evaluate;
use slicc::train::run::load_trained;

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

pub fn run(a: CommunicationArgs) -> CliResult {
    if a.episodes == 0 {
        return Err("--episodes must be at least 1".into());
    }
    let mut text = String::new();
    for dir in &a.runs {
        let (config, mut learner) = load_trained(dir)?;
        let seed = a.seed.unwrap_or(config.seed);
        let (joint, _) = evaluate(
            &config.env,
            learner.as_mut(),
            a.episodes,
            seed,
            config.episodes,
        )?;
        let mut reports: Vec<OneWayReport> = Vec::new();
        for &loss in &a.loss {
            reports.push(
                evaluate_one_way(
                    &config.env,
                    learner.as_ref(),
                    a.episodes,
                    seed,
                    config.episodes,
                    loss,
                )
                .map_err(|e| format!("{}: {e}", dir.display()))?,
            );
        }
        let same = reports.iter().find(|r| r.loss == 0.0).map(|r| {
            r.successes == joint.successes && r.reward_mean.to_bits() == joint.reward_mean.to_bits()
        });
        text.push_str(&format!(
            "## {} (evaluation seed {seed})\n\nJoint policy (both robots in one process): \
             success {:.3}, reward {:.2} ± {:.2}.{}\n\n{}\n",
            dir.display(),
            joint.success_ratio,
            joint.reward_mean,
            joint.reward_ci95,
            match same {
                Some(true) => " With a perfect link the robots apart give exactly this.",
                Some(false) => " WARNING: with a perfect link the robots apart differ from it.",
                None => "",
            },
            markdown(&reports)
        ));
        if same == Some(false) {
            print!("{text}");
            return Err(format!(
                "{}: the one-way execution with no loss differs from the joint policy (a bug: \
                 please report it)",
                dir.display()
            )
            .into());
        }
    }
    print!("{text}");
    if let Some(path) = &a.out {
        slicc::fsio::write_atomic(path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        eprintln!("written: {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
