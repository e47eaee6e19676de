//! `slicc report`: aggregate runs into curves, a table and verdicts on the paper's claims.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use slicc::experiment::report::{self, ReportConfig};

use crate::CliResult;

/// Aggregate runs (any directories holding run directories) per algorithm: mean and 95%
/// bootstrap band across seeds of reward, success ratio and episode length, plots (PNG, SVG),
/// and report.md with a table and a verdict on each of the paper's claims.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Run directories, or directories containing them (searched recursively).
    #[arg(required = true, value_name = "DIR")]
    runs: Vec<PathBuf>,
    /// Where to write report.md and the figures [default: <first DIR>/report].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Moving-average window (episodes) for curves and final values.
    #[arg(long, default_value_t = 100)]
    window: usize,
    /// Bootstrap resamples for the confidence bands.
    #[arg(long, default_value_t = 1000)]
    resamples: usize,
}

/// Writes the report for `runs` into `out`; returns the report.md path and the groups it
/// summarised (for a caller that adds tables of its own).
pub fn write_report(
    runs: &[PathBuf],
    out: &Path,
    cfg: ReportConfig,
) -> Result<(PathBuf, Vec<report::GroupSummary>), Box<dyn std::error::Error>> {
    let summary = report::summarize_runs(runs, cfg, &slicc_physics::simulators())?;
    for w in &summary.warnings {
        eprintln!("warning: {w}");
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let figures = crate::plots::report_figures(out, &summary.groups, cfg.window)?;
    let md = report::markdown(
        &summary.groups,
        &summary.verdicts,
        cfg,
        summary.reference.as_ref(),
        &figures,
    );
    let path = out.join("report.md");
    slicc::fsio::write_atomic(&path, md.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((path, summary.groups))
}

pub fn run(a: ReportArgs) -> CliResult {
    let out = a.out.clone().unwrap_or_else(|| a.runs[0].join("report"));
    if a.window == 0 {
        return Err("--window 0: the moving-average window must be at least 1 episode".into());
    }
    if a.resamples < 10 {
        return Err(format!(
            "--resamples {}: at least 10 bootstrap resamples are needed (1000 is the default)",
            a.resamples
        )
        .into());
    }
    let cfg = ReportConfig {
        window: a.window,
        resamples: a.resamples,
    };
    let (path, _) = write_report(&a.runs, &out, cfg)?;
    print!("{}", std::fs::read_to_string(&path)?);
    eprintln!("report: {} (figures beside it)", path.display());
    Ok(ExitCode::SUCCESS)
}
