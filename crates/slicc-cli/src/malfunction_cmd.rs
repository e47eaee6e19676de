//! `slicc experiment malfunction`: a robot breaks half-way through training (paper section
//! IV-B); each learner's reward drop and recovery, over seeds, with a report and figures.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use slicc::env::{MalfunctionConfig, Robot};
use slicc::experiment::malfunction;
use slicc::experiment::report::{self, ReportConfig};
use slicc::experiment::stats::Band;

use crate::CliResult;
use crate::experiment_cmd::{Finished, execute_with_progress};
use crate::plots::{Curve, figure};

/// The learners compared: SLiCC with RP_alpha (whose `r^P + r^I` is the centralized `r^g`),
/// centralized Q-learning and independent DQN. RP_beta is left out: it learns to drop the
/// object early (docs/results/paper), so it has no level to fall from.
const LEARNERS: [&str; 3] = ["slicc-rp-alpha", "centralized", "independent"];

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
    if a.seeds == 0 {
        return Err("--seeds must be at least 1 (5 or more to decide the verdict)".into());
    }
    if let Some(s) = a
        .set
        .iter()
        .find(|s| s.trim_start().starts_with("env.malfunction"))
    {
        return Err(format!(
            "--set {s}: the experiment sets env.malfunction itself; use --after, --robot and \
             --remap"
        )
        .into());
    }
    if a.window == 0
        || a.after < a.window
        || a.after
            .checked_add(a.window)
            .is_none_or(|end| a.episodes < end)
    {
        return Err(format!(
            "--after {} and --episodes {} must leave at least --window {} episodes on each \
             side of the failure (e.g. --after 1500 --episodes 3000 --window 100)",
            a.after, a.episodes, a.window
        )
        .into());
    }
    let configs = slicc::experiment::paper::configs(&LEARNERS, &a.set)?;
    let robot = match a.robot {
        RobotArg::Introspective => Robot::Introspective,
        RobotArg::Prosocial => Robot::Prosocial,
    };
    let actions = configs[0].1.env.actions;
    let mut broken = MalfunctionConfig::swapped_turns(robot, a.after, &actions);
    if !a.remap.is_empty() {
        broken.remap.clear();
        for r in &a.remap {
            let (from, to) = r
                .split_once('=')
                .ok_or_else(|| format!("--remap {r}: expected FROM=TO, e.g. --remap w+1=w-1"))?;
            broken.remap.insert(from.trim().into(), to.trim().into());
        }
    }
    broken
        .validate(&actions)
        .map_err(|e| format!("--remap: {}", e.within("env.malfunction")))?;
    let seeds: Vec<u64> = (0..a.seeds).collect();
    let controls = match (&a.controls_in, a.controls) {
        (Some(root), _) => Some(root.as_path()),
        (None, true) => Some(a.out.as_path()),
        (None, false) => None,
    };
    let sweep = malfunction::sweep(&a.out, configs, &seeds, a.episodes, &broken, controls)?;
    let what = format!(
        "{} runs ({} algorithms{} x {} seeds, {} episodes, broken after {})",
        sweep.runs.len(),
        LEARNERS.len(),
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

/// Scores the run directories `dirs` and writes `malfunction.md` and its figures into `out`.
pub fn write_report(
    dirs: &[PathBuf],
    out: &Path,
    window: usize,
) -> Result<PathBuf, Box<dyn std::error::Error>> {
    let loaded = dirs
        .iter()
        .map(|d| report::load_run(d))
        .collect::<Result<Vec<_>, _>>()?;
    let prepared = report::prepare(loaded);
    for w in &prepared.warnings {
        eprintln!("warning: {w}");
    }
    let data = prepared.runs;
    let resamples = 1000;
    let groups = malfunction::summarize(&data, window, resamples);
    if groups.is_empty() {
        return Err("none of the runs had enough episodes on both sides of the failure".into());
    }
    let after = groups[0].malfunction.after_episode as f64;
    let curves = report::summarize(&data, ReportConfig { window, resamples });
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    // From 500 episodes before the failure: early training would squash the scale.
    let first = (after as usize).saturating_sub(500);
    let crop = |b: &Band| Band {
        mean: b.mean.get(first..).unwrap_or_default().to_vec(),
        lo: b.lo.get(first..).unwrap_or_default().to_vec(),
        hi: b.hi.get(first..).unwrap_or_default().to_vec(),
    };
    let rewards: Vec<Band> = curves.iter().map(|g| crop(&g.reward)).collect();
    let successes: Vec<Band> = curves.iter().map(|g| crop(&g.success)).collect();
    figure(
        out,
        "malfunction-reward",
        &format!("Episode reward around the malfunction at 0 ({window}-episode moving average)"),
        "episode reward (r^P + r^I, or r^g); dashed: healthy",
        None,
        &around(&curves, &rewards, first, after),
    )?;
    figure(
        out,
        "malfunction-success",
        &format!("Success ratio around the malfunction at 0 ({window}-episode moving average)"),
        "success ratio (training); dashed: healthy",
        Some((-0.02, 1.02)),
        &around(&curves, &successes, first, after),
    )?;
    let md = malfunction::markdown(
        &groups,
        window,
        &[
            (
                "Episode reward around the malfunction",
                "malfunction-reward.svg",
            ),
            (
                "Success ratio around the malfunction",
                "malfunction-success.svg",
            ),
        ],
    );
    let path = out.join("malfunction.md");
    slicc::fsio::write_atomic(&path, md.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// The groups' curves from episode `first` on, with x counted from the failure after episode
/// `after`. One colour per algorithm; its healthy control is the same colour, dashed.
fn around<'a>(
    groups: &[report::GroupSummary],
    bands: &'a [Band],
    first: usize,
    after: f64,
) -> Vec<Curve<'a>> {
    let base = |label: &str| label.trim_end_matches("-healthy").to_owned();
    let mut names: Vec<String> = groups.iter().map(|g| base(&g.label)).collect();
    names.dedup();
    groups
        .iter()
        .zip(bands)
        .map(|(g, band)| Curve {
            label: g.label.clone(),
            x: (1..=band.mean.len())
                .map(|e| (first + e) as f64 - after)
                .collect(),
            band,
            color: names.iter().position(|n| *n == base(&g.label)).unwrap_or(0),
            dashed: g.label.ends_with("-healthy"),
        })
        .collect()
}
