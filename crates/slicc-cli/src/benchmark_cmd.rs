//! `slicc experiment benchmark`: the Rust-native benchmark tasks (EPyMARL's repeated climbing
//! and penalty games) with EPyMARL's protocol, every learner over seeds
//! (`slicc::experiment::benchmark`). The MPE and LBF tasks run from Python
//! (`python -m slicc.benchmark`), on the same grid layout.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use slicc::experiment::benchmark::{self, BenchmarkConfig, NATIVE_TASKS};
use slicc::learn::LearnerKind;

use crate::CliResult;
use crate::experiment_cmd::{Finished, execute_with_progress};

#[derive(Debug, Args)]
pub struct BenchmarkArgs {
    /// Output directory: configs/, grid.toml, runs/<task>__<learner>/seed<k>/, report.md.
    #[arg(long, default_value = "runs/benchmark")]
    out: PathBuf,
    /// The tasks, comma-separated [default: matrix-climbing, matrix-penalty-100].
    #[arg(long, value_delimiter = ',', value_parser = task_name)]
    tasks: Vec<&'static benchmark::NativeTask>,
    /// The learners, comma-separated [default: every learner].
    #[arg(long, value_delimiter = ',', value_parser = crate::matrix_cmd::learner_name)]
    learners: Vec<LearnerKind>,
    /// Seeds per task and learner (0, 1, ..., N-1) [EPyMARL: 5].
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..=1000))]
    seeds: u64,
    /// Environment steps per run [EPyMARL: 2050000].
    #[arg(long, default_value_t = 2_050_000, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    steps: u64,
    /// Steps between greedy evaluations (and one before training) [EPyMARL: 50000].
    #[arg(long, default_value_t = 50_000, value_parser = clap::value_parser!(u64).range(1..=1_000_000_000))]
    eval_every: u64,
    /// Episodes per evaluation [EPyMARL: 100].
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    eval_episodes: u64,
    /// Runs in parallel [default: the number of cores]; no number depends on it.
    #[arg(long)]
    jobs: Option<usize>,
    /// Write the grid (configs/, grid.toml) and stop: run it with `slicc sweep run
    /// OUT/grid.toml --index I` (a Slurm array) or `python -m slicc.ray_sweep OUT/grid.toml`.
    #[arg(long)]
    plan_only: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

fn task_name(text: &str) -> Result<&'static benchmark::NativeTask, String> {
    NATIVE_TASKS
        .iter()
        .find(|t| t.name == text.trim())
        .ok_or_else(|| {
            let names: Vec<&str> = NATIVE_TASKS.iter().map(|t| t.name).collect();
            format!(
                "`{text}` is not a Rust-native task: allowed are {} (MPE and LBF run from \
                 Python: python -m slicc.benchmark)",
                names.join(", ")
            )
        })
}

pub fn run(a: BenchmarkArgs) -> CliResult {
    let tasks: Vec<benchmark::NativeTask> = if a.tasks.is_empty() {
        NATIVE_TASKS.to_vec()
    } else {
        a.tasks.iter().map(|t| **t).collect()
    };
    let learners = if a.learners.is_empty() {
        LearnerKind::ALL.to_vec()
    } else {
        a.learners.clone()
    };
    crate::matrix_cmd::refuse_repeats(&learners)?;
    let b = BenchmarkConfig {
        seeds: a.seeds,
        steps: a.steps,
        eval_every: a.eval_every,
        eval_episodes: a.eval_episodes as usize,
    };
    let sweep = benchmark::plan(&a.out, &tasks, &learners, &b)?;
    let grid = a.out.join("grid.toml");
    if a.plan_only {
        println!("grid: {} ({} runs)", grid.display(), sweep.runs.len());
        return Ok(ExitCode::SUCCESS);
    }
    let what = format!(
        "{} runs ({} tasks x {} learners x {} seeds, {} steps each)",
        sweep.runs.len(),
        tasks.len(),
        learners.len(),
        a.seeds,
        a.steps
    );
    if execute_with_progress(&sweep, a.jobs, a.quiet, &what, &a.out)? == Finished::Stopped {
        return Ok(ExitCode::from(crate::signals::INTERRUPTED));
    }
    let md = benchmark::markdown(&benchmark::summarize(&sweep)?, &b);
    let path = a.out.join("report.md");
    slicc::fsio::write_atomic(&path, md.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    print!("{md}");
    println!("\nreport: {}", path.display());
    Ok(ExitCode::SUCCESS)
}
