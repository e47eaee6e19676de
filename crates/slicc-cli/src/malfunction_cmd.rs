//! `slicc experiment malfunction`: a robot breaks half-way through training (paper section
//! IV-B); each learner's reward drop and recovery, over seeds, with a report and figures.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use slicc::env::Robot;
use slicc::experiment::malfunction::{self, CurveAroundFailure, Design, DesignError};
use slicc::experiment::stats::Band;

use crate::CliResult;
use crate::experiment_cmd::{Finished, execute_with_progress};
use crate::plots::{Curve, figure};

#[derive(Debug, Clone, Copy, ValueEnum)]
enum RobotArg {
    /// I, the robot that observes only itself.
    Introspective,
    /// P, the robot that observes both.
    Prosocial,
}

#[derive(Debug, Args)]
pub struct MalfunctionArgs {
    /// Seeds per algorithm (0, 1, ..., N-1).
    #[arg(long, default_value_t = 5)]
    seeds: u64,
    /// Training episodes per run, healthy and broken together.
    #[arg(long, default_value_t = 3000)]
    episodes: usize,
    /// Healthy episodes before the robot breaks.
    #[arg(long, default_value_t = 1500)]
    after: usize,
    /// The robot that breaks.
    #[arg(long, value_enum, default_value_t = RobotArg::Introspective)]
    robot: RobotArg,
    /// What breaks: a chosen action and the one the robot now performs, by name (`none`,
    /// `v-2` ... `v+2`, `w-2` ... `w+2`); repeatable [default: the turns swapped, w+1=w-1,
    /// w-1=w+1, w+2=w-2, w-2=w+2].
    #[arg(long, value_name = "FROM=TO")]
    remap: Vec<String>,
    /// Also run every algorithm healthy (`<name>-healthy`, same seeds): dashed in the figures,
    /// and the reference of the recovery the verdict uses (without, each run's own level
    /// before the failure is).
    #[arg(long)]
    controls: bool,
    /// Put (or find) the healthy runs under this root instead of --out, e.g. another
    /// malfunction experiment's, so several share one set of controls (implies --controls).
    #[arg(long, value_name = "DIR")]
    controls_in: Option<PathBuf>,
    /// Window (episodes) of the before/drop/recovery means and of the curves.
    #[arg(long, default_value_t = 100)]
    window: usize,
    /// Runs in parallel [default: the number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Output root: <out>/<algorithm>/seed<k>/, report in <out>/report/.
    #[arg(long, default_value = "runs/malfunction")]
    out: PathBuf,
    /// Override a field of every config, e.g. `--set learn.hidden=256` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(a: MalfunctionArgs) -> CliResult {
    let design = Design {
        seeds: a.seeds,
        episodes: a.episodes,
        after: a.after,
        robot: match a.robot {
            RobotArg::Introspective => Robot::Introspective,
            RobotArg::Prosocial => Robot::Prosocial,
        },
        remap: a
            .remap
            .iter()
            .map(|r| Design::parse_remap(r))
            .collect::<Result<_, _>>()
            .map_err(flag_names)?,
        window: a.window,
        set: a.set.clone(),
    };
    let controls = match (&a.controls_in, a.controls) {
        (Some(root), _) => Some(root.as_path()),
        (None, true) => Some(a.out.as_path()),
        (None, false) => None,
    };
    let sweep = design.sweep(&a.out, controls).map_err(flag_names)?;
    let what = format!(
        "{} runs ({} algorithms{} x {} seeds, {} episodes, broken after {})",
        sweep.runs.len(),
        malfunction::LEARNERS.len(),
        if controls.is_some() {
            " with healthy controls"
        } else {
            ""
        },
        a.seeds,
        a.episodes,
        a.after
    );
    if execute_with_progress(&sweep, a.jobs, a.quiet, &what, &a.out)? == Finished::Stopped {
        return Ok(ExitCode::from(crate::signals::INTERRUPTED));
    }
    // Only this sweep's runs: others under --out (an earlier --seeds 10) would skew it.
    let dirs: Vec<PathBuf> = sweep.runs.iter().map(|r| r.out.clone()).collect();
    let path = write_report(&dirs, &a.out.join("report"), a.window)?;
    print!("{}", std::fs::read_to_string(&path)?);
    eprintln!("report: {} (figures beside it)", path.display());
    Ok(ExitCode::SUCCESS)
}

/// A design error in the command line's words: the library names each setting in backticks,
/// and the settings are this command's flags (`` `after` `` is `--after`).
fn flag_names(e: DesignError) -> String {
    let mut text = e.to_string();
    for name in [
        "seeds", "episodes", "after", "window", "remap", "set", "robot",
    ] {
        text = text.replace(&format!("`{name}`"), &format!("--{name}"));
    }
    text
}

/// Scores the run directories `dirs` and writes `malfunction.md` and its figures into `out`.
pub fn write_report(
    dirs: &[PathBuf],
    out: &Path,
    window: usize,
) -> Result<PathBuf, Box<dyn std::error::Error>> {
    let report = malfunction::report(dirs, window)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    // One colour per algorithm; its healthy control is the same colour, dashed.
    let mut algorithms: Vec<&str> = report.curves.iter().map(|c| c.algorithm.as_str()).collect();
    algorithms.dedup();
    let curves = |band: fn(&CurveAroundFailure) -> &Band| -> Vec<Curve<'_>> {
        report
            .curves
            .iter()
            .map(|c| Curve {
                label: c.label.clone(),
                x: c.x.clone(),
                band: band(c),
                color: algorithms
                    .iter()
                    .position(|a| *a == c.algorithm)
                    .unwrap_or(0),
                dashed: c.healthy,
            })
            .collect()
    };
    let [reward, success] = malfunction::FIGURES;
    figure(
        out,
        reward.stem,
        &format!("Episode reward around the malfunction at 0 ({window}-episode moving average)"),
        "episode reward (r^P + r^I, or r^g); dashed: healthy",
        None,
        &curves(|c| &c.reward),
    )?;
    figure(
        out,
        success.stem,
        &format!("Success ratio around the malfunction at 0 ({window}-episode moving average)"),
        "success ratio (training); dashed: healthy",
        Some((-0.02, 1.02)),
        &curves(|c| &c.success),
    )?;
    let path = out.join("malfunction.md");
    slicc::fsio::write_atomic(&path, report.markdown.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}
