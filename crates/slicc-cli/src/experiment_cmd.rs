//! `slicc experiment` and `slicc sweep`: grids of runs, locally in parallel or one index at a
//! time for a cluster scheduler.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use slicc::experiment::report::ReportConfig;
use slicc::experiment::sweep::{Outcome, Start};
use slicc::experiment::{Sweep, execute, run_one_with};

use crate::CliResult;

/// Run a built-in experiment.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    #[command(subcommand)]
    which: Experiment,
}

#[derive(Debug, Subcommand)]
enum Experiment {
    /// The paper's comparison (section V-C, Figs. 5-6): SLiCC with RP_alpha and RP_beta,
    /// centralized Q-learning and independent DQN, over several seeds; then the report.
    /// Finished runs are skipped and partial ones resumed, so re-running continues.
    Paper(PaperArgs),
    /// A robot breaks half-way through training (paper section IV-B, claimed there without a
    /// measurement): SLiCC, centralized Q-learning and independent DQN, over several seeds,
    /// each scored by its reward drop and the episodes it takes to win back its pre-failure
    /// reward (or its healthy control's, with `--controls`). By default the introspective
    /// robot's turns are swapped (`w+k` turns as `w-k`).
    /// Finished runs are skipped and partial ones resumed, so re-running continues.
    Malfunction(crate::malfunction_cmd::MalfunctionArgs),
    /// One-way communication (paper section IV-A): trained SLiCC runs evaluated greedily as
    /// two robots joined by one link from I to P that drops each message with a given
    /// probability (P then acts on the last message it heard). Prints success, reward and the
    /// bytes sent each way per loss rate, and checks that a perfect link gives exactly the
    /// joint policy's evaluation.
    Communication(crate::communication_cmd::CommunicationArgs),
    /// Every learner on one-state games where the rule that picks a joint action decides the
    /// outcome (climbing, penalty, stag hunt, and a game whose Stackelberg outcome is no Nash
    /// equilibrium), over many seeds: the share of seeds ending at an optimum, at a Nash
    /// equilibrium and at the Stackelberg outcome. Takes seconds.
    Matrix(crate::matrix_cmd::MatrixArgs),
    /// One leader and several followers: SLiCC, centralized Q-learning and independent DQN
    /// with 1, 2 and 3 introspective robots carrying one object (`env.followers`), over
    /// several seeds, with the settings that keep P's 9^(k+1) outputs affordable (sparse
    /// Adam, P's best reply from one column, the online network as the policy); then the
    /// report and a table of success and speed per team size. Finished runs are skipped and
    /// partial ones resumed, so re-running continues.
    Followers(crate::followers_cmd::FollowersArgs),
    /// EPyMARL's repeated matrix games (climbing, penalty k = -100, 25-step episodes) with
    /// EPyMARL's protocol: every learner over seeds, a step budget, a greedy evaluation of 100
    /// episodes every 50k steps, and the maximum and average return per learner. Finished runs
    /// are skipped and partial ones resumed. The MPE and LBF tasks run from Python
    /// (`python -m slicc.benchmark`), which also reports rliable's aggregates.
    Benchmark(crate::benchmark_cmd::BenchmarkArgs),
}

#[derive(Debug, Args)]
struct PaperArgs {
    /// The algorithms to run, comma-separated [default: the paper's four: slicc-rp-alpha,
    /// slicc-rp-beta, centralized, independent]; also nash-dqn, bi-dqn, vdn, qmix (the baselines
    /// of configs/baselines/). `slicc` stands for slicc-rp-alpha, and the underscore spellings
    /// (`nash_dqn`) for the hyphenated ones. The report covers every run under --out, so a
    /// second call with other algorithms adds them to the same report.
    #[arg(long, value_delimiter = ',')]
    learners: Vec<String>,
    /// Seeds per algorithm (0, 1, ..., N-1).
    #[arg(long, default_value_t = 5)]
    seeds: u64,
    /// Training episodes per run.
    #[arg(long, default_value_t = 3000)]
    episodes: usize,
    /// Runs in parallel [default: the number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Output root: <out>/<algorithm>/seed<k>/, report in <out>/report/.
    #[arg(long, default_value = "runs/paper")]
    out: PathBuf,
    /// Override a field of every config, e.g. `--set learn.hidden=256` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

/// Sweeps for cluster schedulers: list the runs of a sweep file, or run one by index.
#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(subcommand)]
    action: SweepAction,
}

#[derive(Debug, Subcommand)]
enum SweepAction {
    /// Print every run: index, config name, seed, output directory (tab-separated).
    List {
        /// The sweep file (TOML: out, configs, seeds, optional episodes and set).
        sweep: PathBuf,
    },
    /// Run exactly one index (skip it if finished, resume it if partial).
    Run {
        /// The sweep file.
        sweep: PathBuf,
        /// The run's index, as printed by `sweep list` (e.g. $SLURM_ARRAY_TASK_ID).
        #[arg(long)]
        index: usize,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
}

pub(crate) fn bar(total: u64, quiet: bool) -> ProgressBar {
    bar_of(total, quiet, "episodes")
}

/// A progress bar counting `unit` (episodes, steps).
pub(crate) fn bar_of(total: u64, quiet: bool, unit: &str) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr_with_hz(4))
    };
    bar.set_style(
        ProgressStyle::with_template(
            &format!(
                "{{spinner}} [{{elapsed_precise}}] {{bar:30.cyan/blue}} {{pos}}/{{len}} {unit} {{msg}} (eta {{eta}})"
            ),
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(250));
    bar
}

pub fn run_experiment(a: ExperimentArgs) -> CliResult {
    let p = match a.which {
        Experiment::Paper(p) => p,
        Experiment::Malfunction(m) => return crate::malfunction_cmd::run(m),
        Experiment::Communication(c) => return crate::communication_cmd::run(c),
        Experiment::Matrix(m) => return crate::matrix_cmd::run(m),
        Experiment::Followers(f) => return crate::followers_cmd::run(f),
        Experiment::Benchmark(b) => return crate::benchmark_cmd::run(b),
    };
    let names: Vec<&str> = if p.learners.is_empty() {
        slicc::experiment::paper::ALGORITHMS
            .iter()
            .map(|(n, _)| *n)
            .collect()
    } else {
        p.learners.iter().map(|n| n.trim()).collect()
    };
    let sweep = slicc::experiment::paper::sweep_of(&p.out, &names, p.seeds, p.episodes, &p.set)?;
    let what = format!(
        "{} runs ({} algorithms x {} seeds, {} episodes each)",
        sweep.runs.len(),
        names.len(),
        p.seeds,
        p.episodes,
    );
    if execute_with_progress(&sweep, p.jobs, p.quiet, &what, &p.out)? == Finished::Stopped {
        return Ok(ExitCode::from(crate::signals::INTERRUPTED));
    }
    let (path, _) = crate::report_cmd::write_report(
        std::slice::from_ref(&p.out),
        &p.out.join("report"),
        ReportConfig::default(),
    )?;
    println!("report: {}", path.display());
    Ok(ExitCode::SUCCESS)
}

/// Whether every run of an experiment finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Finished {
    /// Every run is complete.
    All,
    /// A signal stopped it; the running runs were checkpointed (the caller exits 130).
    Stopped,
}

/// Executes every run of `sweep` on `jobs` threads (default: the cores) behind one progress
/// bar, then prints how each run stood; an error if any failed (re-running resumes them).
/// Ctrl-C or SIGTERM checkpoints the running runs, starts no other, and says how to continue.
pub(crate) fn execute_with_progress(
    sweep: &Sweep,
    jobs: Option<usize>,
    quiet: bool,
    what: &str,
    out: &std::path::Path,
) -> Result<Finished, Box<dyn std::error::Error>> {
    let jobs = jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    // Runs with a step budget count steps (a benchmark's); the others episodes.
    let by_steps = sweep.runs.iter().all(|r| r.config.steps > 0);
    let progress = if by_steps {
        let total = sweep.runs.iter().map(|r| r.config.steps).sum();
        bar_of(total, quiet, "steps")
    } else {
        bar(sweep.total_episodes(), quiet)
    };
    // Count what is already done so the bar starts where the experiment stands.
    for r in &sweep.runs {
        if by_steps {
            progress.inc(slicc::train::run::logged_steps(&r.out).min(r.config.steps));
        } else {
            let done = slicc::train::run::logged_episodes(&r.out);
            progress.inc(done.min(r.config.episodes) as u64);
        }
    }
    let steps = AtomicU64::new(0);
    let started = std::time::Instant::now();
    progress.println(format!("{what} on {jobs} threads into {}", out.display()));
    let stop = crate::signals::stop_flag();
    let results = execute(sweep, &slicc_physics::source(), jobs, &stop, &|_, rec| {
        progress.inc(if by_steps { rec.length as u64 } else { 1 });
        let s = steps.fetch_add(rec.length as u64, Ordering::Relaxed) + rec.length as u64;
        progress.set_message(format!(
            "| {:.0} env steps/s",
            s as f64 / started.elapsed().as_secs_f64()
        ));
    });
    progress.finish_and_clear();
    let (mut failed, mut stopped) = (0, 0);
    for (run, r) in sweep.runs.iter().zip(&results) {
        let dir = run.out.display();
        match r {
            Ok(Outcome::Done(start)) => eprintln!("{dir}: {}", done_text(*start)),
            Ok(Outcome::Stopped(Some((episode, checkpoint)))) => {
                stopped += 1;
                eprintln!(
                    "{dir}: interrupted after episode {episode}: checkpoint {}",
                    checkpoint.display()
                );
            }
            Ok(Outcome::Stopped(None)) => stopped += 1,
            Err(e) => {
                failed += 1;
                eprintln!("{dir}: FAILED: {e}");
            }
        }
    }
    if stopped > 0 {
        eprintln!(
            "interrupted: {stopped} of {} runs not finished ({failed} failed); run the same command again to continue them exactly where they stopped",
            sweep.runs.len()
        );
        return Ok(Finished::Stopped);
    }
    if failed > 0 {
        return Err(format!(
            "{failed} of {} runs failed (see above); re-run to resume the rest",
            sweep.runs.len()
        )
        .into());
    }
    Ok(Finished::All)
}

/// How a completed run stood before: "done", "resumed from episode N, done", "already
/// complete".
fn done_text(start: Start) -> String {
    match start {
        Start::Complete => "already complete".to_owned(),
        Start::Resumed(e) => format!("resumed from episode {e}, done"),
        Start::Fresh => "done".to_owned(),
    }
}

pub fn run_sweep(a: SweepArgs) -> CliResult {
    match a.action {
        SweepAction::List { sweep } => {
            let s = Sweep::load(&sweep)?;
            println!("index\tconfig\tseed\tout");
            for r in &s.runs {
                println!(
                    "{}\t{}\t{}\t{}",
                    r.index,
                    r.name,
                    r.config.seed,
                    r.out.display()
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        SweepAction::Run {
            sweep,
            index,
            quiet,
        } => {
            let s = Sweep::load(&sweep)?;
            let run = s
                .get(index)
                .map_err(|e| format!("{}: {e}", sweep.display()))?;
            // A run with a step budget (a benchmark's) counts steps.
            let by_steps = run.config.steps > 0;
            let progress = if by_steps {
                bar_of(run.config.steps, quiet, "steps")
            } else {
                bar(run.config.episodes as u64, quiet)
            };
            let stop = crate::signals::stop_flag();
            let outcome = run_one_with(run, slicc_physics::source(), &stop, |rec| {
                progress.set_position(if by_steps {
                    rec.total_steps
                } else {
                    rec.episode as u64
                })
            })?;
            progress.finish_and_clear();
            let what = match outcome {
                Outcome::Done(start) => done_text(start),
                Outcome::Stopped(stopped) => {
                    let at = stopped.map_or("before it started".to_owned(), |(e, c)| {
                        format!("after episode {e}: checkpoint {}", c.display())
                    });
                    eprintln!(
                        "run {index} ({}, seed {}): interrupted {at}\ncontinue with the same command: slicc sweep run {} --index {index}",
                        run.name,
                        run.config.seed,
                        sweep.display()
                    );
                    return Ok(ExitCode::from(crate::signals::INTERRUPTED));
                }
            };
            println!(
                "run {index} ({}, seed {}): {what}: {}",
                run.name,
                run.config.seed,
                run.out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}
