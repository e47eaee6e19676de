//! `slicc experiment matrix`: every learner on the one-state games where the rule that picks
//! a joint action decides the outcome, over many seeds (`slicc::experiment::matrix`).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use slicc::experiment::matrix::{self, MatrixConfig};
use slicc::learn::LearnerKind;

use crate::CliResult;
use crate::experiment_cmd::bar;

#[derive(Debug, Args)]
pub struct MatrixArgs {
    /// Seeds per learner and game (0, 1, ..., N-1).
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    seeds: u64,
    /// One-step training episodes per run.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    episodes: u64,
    /// The learners to compare, comma-separated [default: every learner: slicc, centralized,
    /// independent, nash-dqn, bi-dqn, vdn, qmix].
    #[arg(long, value_delimiter = ',', value_parser = learner_name)]
    learners: Vec<LearnerKind>,
    /// Runs in parallel [default: the number of cores]; the table does not depend on it.
    #[arg(long)]
    jobs: Option<usize>,
    /// Where matrix.md and matrix.csv go.
    #[arg(long, default_value = "runs/matrix")]
    out: PathBuf,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// A learner by its config name, with the allowed names on a typo.
pub(crate) fn learner_name(text: &str) -> Result<LearnerKind, String> {
    let text = text.trim();
    LearnerKind::from_name(text).ok_or_else(|| {
        let names: Vec<&str> = LearnerKind::ALL.iter().map(|k| k.name()).collect();
        if text.starts_with("slicc-rp-") {
            // The transport task's algorithms pair a learner with a reward prototype.
            format!(
                "`{text}` is the slicc learner with one of the transport task's reward \
                 prototypes; the matrix games have one payoff, so name the learner `slicc`"
            )
        } else {
            format!(
                "`{text}` is not a learner: allowed are {}",
                names.join(", ")
            )
        }
    })
}

pub fn run(a: MatrixArgs) -> CliResult {
    let learners = if a.learners.is_empty() {
        LearnerKind::ALL.to_vec()
    } else {
        a.learners.clone()
    };
    refuse_repeats(&learners)?;
    let config = MatrixConfig {
        seeds: a.seeds,
        episodes: a.episodes as usize,
        ..MatrixConfig::default()
    };
    let jobs = a.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let runs = matrix::suite().len() * learners.len() * a.seeds as usize;
    let progress = bar(runs as u64, a.quiet);
    progress.set_message("runs");
    let results = matrix::run(&learners, &config, jobs, &|| progress.inc(1))?;
    progress.finish_and_clear();
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let md = matrix::markdown(&results, &config);
    for (name, text) in [("matrix.md", &md), ("matrix.csv", &matrix::csv(&results))] {
        let path = a.out.join(name);
        slicc::fsio::write_atomic(&path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    print!("{md}");
    eprintln!("written: {}", a.out.join("matrix.md").display());
    Ok(ExitCode::SUCCESS)
}

/// A learner named twice would be trained and reported twice under one name.
pub(crate) fn refuse_repeats(learners: &[LearnerKind]) -> Result<(), String> {
    for (k, l) in learners.iter().enumerate() {
        if learners[..k].contains(l) {
            return Err(format!(
                "--learners names {} twice: name each learner once",
                l.name()
            ));
        }
    }
    Ok(())
}
