//! `slicc experiment followers`: SLiCC, centralized Q-learning and independent DQN with one,
//! two and three introspective followers (`slicc::experiment::followers`).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use slicc::experiment::followers;
use slicc::experiment::report::ReportConfig;

use crate::CliResult;
use crate::experiment_cmd::{Finished, execute_with_progress};

#[derive(Debug, Args)]
pub struct FollowersArgs {
    /// Team sizes to train, in followers, comma-separated (1 to 3).
    #[arg(long, value_delimiter = ',', default_values_t = followers::FOLLOWERS)]
    followers: Vec<usize>,
    /// The learners, comma-separated: slicc-rp-alpha (or `slicc`), slicc-rp-beta, centralized,
    /// independent, qmix [default: slicc-rp-alpha, centralized, independent].
    #[arg(long, value_delimiter = ',')]
    learners: Vec<String>,
    /// Seeds per learner and team size (0, 1, ..., N-1).
    #[arg(long, default_value_t = 5)]
    seeds: u64,
    /// Training episodes per run.
    #[arg(long, default_value_t = 3000)]
    episodes: usize,
    /// Runs in parallel [default: the number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Output root: <out>/<learner>-k<k>/seed<s>/, the report in <out>/report/.
    #[arg(long, default_value = "runs/followers")]
    out: PathBuf,
    /// Override a field of every config after the study's settings, e.g. `--set
    /// learn.hidden=256` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(a: FollowersArgs) -> CliResult {
    let learners: Vec<&str> = if a.learners.is_empty() {
        followers::LEARNERS.to_vec()
    } else {
        a.learners.iter().map(|n| n.trim()).collect()
    };
    let sweep = followers::sweep(&a.out, &learners, &a.followers, a.seeds, a.episodes, &a.set)?;
    let what = format!(
        "{} runs ({} learners x {} team sizes x {} seeds, {} episodes each)",
        sweep.runs.len(),
        learners.len(),
        a.followers.len(),
        a.seeds,
        a.episodes,
    );
    if execute_with_progress(&sweep, a.jobs, a.quiet, &what, &a.out)? == Finished::Stopped {
        return Ok(ExitCode::from(crate::signals::INTERRUPTED));
    }
    let cfg = ReportConfig::default();
    let out = a.out.join("report");
    let (path, groups) = crate::report_cmd::write_report(std::slice::from_ref(&a.out), &out, cfg)?;
    // The study's own table, from the report's groups.
    let table = followers::markdown(&followers::rows(&groups), cfg.window);
    let followers_md = out.join("followers.md");
    slicc::fsio::write_atomic(&followers_md, table.as_bytes())
        .map_err(|e| format!("{}: {e}", followers_md.display()))?;
    print!("{table}");
    println!("report: {} and {}", path.display(), followers_md.display());
    Ok(ExitCode::SUCCESS)
}
