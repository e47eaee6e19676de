//! `slicc transfer`: evaluate a trained policy, without retraining, on the kinematic task and
//! on the physics simulator with each robot profile, scaled and not (paper section V-D).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use slicc::experiment::transfer::{self, TransferRow};
use slicc::fsio::write_atomic;
use slicc::train::eval::trajectory_csv;
use slicc::train::run::{load_trained, trained_episodes};

use crate::CliResult;

/// Evaluate a trained policy on other simulators and robots without retraining.
///
/// Targets: the kinematic task; the physics simulator with the training robot (TurtleBot3
/// Burger unless the run's `env.physics.robot` says otherwise); and the Kobuki base and the
/// LoCoBot (Kobuki driven through PyRobot's speed caps), each unscaled, with the state and
/// action spaces scaled by the ratio of the robots' top speeds (-scaled), and, where that
/// differs, shrunk only as far as the robot cannot follow the policy's commands (-fitted).
/// Every target uses the same greedy evaluation set (initial states from the run's
/// evaluation stream). docs/physics.md writes the mapping down.
///
/// Prints a table of success ratio (95% Wilson interval) and mean episode reward (95% CI)
/// per target, and writes into --out: transfer.md, transfer.csv, and trajectory-<target>.csv
/// (the first episode on each target, for `slicc render`).
#[derive(Debug, Args)]
pub struct TransferArgs {
    /// The run directory (as written by `slicc train`). Several (`--run A --run B`, e.g. the
    /// seeds of an experiment) give one table each and a summary over them in --out.
    #[arg(long, value_name = "DIR", required = true)]
    run: Vec<PathBuf>,
    /// Greedy episodes per target.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of the evaluation stream [default: the run's seed].
    #[arg(long)]
    seed: Option<u64>,
    /// Output directory [default: <run>/transfer; required with several runs, each written
    /// to a subdirectory named after it, with summary.md beside them].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Only these targets (comma-separated names, e.g. kinematic,physics-locobot-scaled).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Change the task on every target, e.g. `--set env.physics.grip_frequency=1` or
    /// `--set env.noise.theta=0.02` (repeatable; the policy is unchanged).
    #[arg(long, value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print the rows as JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Runs evaluated at once, one per thread (results do not depend on it).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

pub fn run(a: TransferArgs) -> CliResult {
    if a.episodes == 0 {
        return Err("--episodes must be at least 1".into());
    }
    let several = a.run.len() > 1;
    let base = match (&a.out, several) {
        (Some(out), _) => out.clone(),
        (None, false) => a.run[0].join("transfer"),
        (None, true) => {
            return Err("several --run directories need an --out directory for the summary".into());
        }
    };
    // Each run's output directory: its own name (made unique) under --out when there are several.
    let mut used = std::collections::HashSet::new();
    let outs: Vec<PathBuf> = a
        .run
        .iter()
        .enumerate()
        .map(|(k, run_dir)| {
            if !several {
                return base.clone();
            }
            let mut name = run_dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into());
            if !used.insert(name.clone()) {
                name = format!("{name}-{}", k + 1);
                used.insert(name.clone());
            }
            base.join(&name)
        })
        .collect();

    let bar = if a.quiet || a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} targets, {elapsed} {msg}")
            .expect("a valid template"),
    );
    // Runs are independent: `--jobs` threads take them in turn; the output keeps run order.
    let done = slicc::experiment::sweep::parallel_map(a.run.len(), a.jobs, |k| {
        transfer_one(&a.run[k], &outs[k], &a, &bar).map_err(|e| e.to_string())
    });
    bar.finish_and_clear();
    let mut results = Vec::new();
    for (run_dir, result) in a.run.iter().zip(done) {
        let (rows, text) = result?;
        if !a.json {
            print!("{text}");
        }
        results.push((run_dir.display().to_string(), rows));
    }
    if several {
        let mut text = format!(
            "Transfer of {} runs, {} greedy episodes per target and run\n\n",
            results.len(),
            a.episodes
        );
        text.push_str(&transfer::summary_markdown(&results));
        text.push_str("\nRuns: ");
        text.push_str(
            &results
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        );
        text.push('\n');
        let path = base.join("summary.md");
        write_atomic(&path, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
        if !a.json {
            print!("\n{text}");
            println!("\nwritten: {}", path.display());
        }
    }
    if a.json {
        let all: Vec<&TransferRow> = results.iter().flat_map(|(_, r)| r.iter()).collect();
        println!("{}", serde_json::to_string_pretty(&all)?);
    }
    Ok(ExitCode::SUCCESS)
}

/// Evaluates one run on every target, writing its files into `out`; returns the rows and the
/// table to print.
fn transfer_one(
    run_dir: &std::path::Path,
    out: &std::path::Path,
    a: &TransferArgs,
    bar: &ProgressBar,
) -> Result<(Vec<TransferRow>, String), Box<dyn std::error::Error>> {
    let (config, mut learner) = load_trained(run_dir)?;
    config.require_transport("slicc transfer")?;
    let trained = trained_episodes(run_dir, &config)?;
    let seed = a.seed.unwrap_or(config.seed);
    let mut varied = config.clone();
    for expr in &a.set {
        varied = varied.with_override(expr)?;
    }
    varied.validate()?;
    let mut targets = transfer::standard_targets(&varied.env);
    if !a.only.is_empty() {
        let known: Vec<String> = targets.iter().map(|t| t.name.clone()).collect();
        if let Some(bad) = a.only.iter().find(|n| !known.contains(n)) {
            return Err(format!(
                "--only: no target `{bad}`; targets are: {}",
                known.join(", ")
            )
            .into());
        }
        targets.retain(|t| a.only.contains(&t.name));
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;

    bar.inc_length(targets.len() as u64);
    let mut rows: Vec<TransferRow> = Vec::new();
    for target in &targets {
        bar.set_message(format!("{}: {}", run_dir.display(), target.name));
        let (row, trajectory) = transfer::evaluate_target(
            &slicc_physics::simulators(),
            target,
            &config.env,
            learner.as_mut(),
            a.episodes,
            seed,
            trained,
        )?;
        let text = trajectory_csv(&trajectory, &config.env.actions);
        let path = out.join(format!("trajectory-{}.csv", target.name));
        write_atomic(&path, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
        rows.push(row);
        bar.inc(1);
    }

    let table = transfer::markdown(&rows);
    let changes = if a.set.is_empty() {
        String::new()
    } else {
        format!(", task changed by --set {}", a.set.join(" --set "))
    };
    let heading = format!(
        "Transfer of {} ({}), {} greedy episodes per target, evaluation seed {seed}{changes}\n\n",
        run_dir.display(),
        config.learner.name(),
        a.episodes
    );
    for (name, text) in [
        ("transfer.md", format!("{heading}{table}")),
        ("transfer.csv", transfer::csv(&rows)),
    ] {
        let path = out.join(name);
        write_atomic(&path, text.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let text = format!(
        "{heading}{table}\nwritten: {} (transfer.md, transfer.csv, trajectory-<target>.csv; draw \
         one with `slicc render --trajectory FILE --robot NAME --out FILE.svg`)\n\n",
        out.display()
    );
    Ok((rows, text))
}
