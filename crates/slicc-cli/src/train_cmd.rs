//! `slicc train`: run Algorithm 1 from a config, with progress, logs and checkpoints.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::Duration;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use slicc::experiment::{report, stats::TrailingMean};
use slicc::train::{Run, RunConfig};

use crate::CliResult;

/// Train SLiCC or a baseline on the cooperative-transport task.
///
/// Writes into the output directory: config.toml (the resolved config), metrics.csv (one row
/// per episode), eval.csv (periodic greedy evaluation), timing.csv, tb/ (TensorBoard),
/// checkpoints/ and weights.safetensors.
/// Ctrl-C writes a checkpoint and exits; `--resume` continues exactly where it stopped.
///
/// The robots move by the paper's kinematic model (eqs. 1-4) unless `env.simulator =
/// "physics"` (e.g. `--set env.simulator=physics --set env.physics.robot=kobuki`): rigid-body
/// robots with real profiles carrying a jointed object (docs/physics.md).
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The run config (TOML). Without one, the paper's SLiCC RP_alpha defaults are used.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Seed for every randomness stream (overrides the config's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Training episodes (overrides the config's `episodes`; with --resume, the new total).
    #[arg(long, allow_hyphen_values = true, value_parser = episode_count)]
    episodes: Option<usize>,
    /// Output directory [default: runs/<config name>-seed<seed>].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Override a config field, e.g. `--set learn.loss=huber` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Continue the run in DIR (or in --out) from its newest valid checkpoint.
    #[arg(long, value_name = "DIR", num_args = 0..=1, conflicts_with_all = ["config", "seed", "set", "force"])]
    resume: Option<Option<PathBuf>>,
    /// Start over in a directory that already holds a run, deleting that run's files.
    #[arg(long)]
    force: bool,
    /// No progress bar; print one line at the end.
    #[arg(long, short)]
    quiet: bool,
}

/// Means over the last [`WINDOW`] episodes, for the progress line.
struct Window {
    reward: TrailingMean,
    success: TrailingMean,
    /// Whether the task reports success (the matrix games and some users' tasks do not):
    /// without, no success figure is shown, rather than a success of 0.
    has_success: bool,
}

/// Episodes the progress line's means cover.
const WINDOW: usize = 100;

impl Window {
    /// Over the episodes the run's metrics.csv already holds: none for a new run; for a
    /// resumed one those its checkpoint covers, so its summary counts the episodes before
    /// this process too.
    fn new(dir: &std::path::Path, has_success: bool) -> Self {
        let mut w = Self {
            reward: TrailingMean::new(WINDOW),
            success: TrailingMean::new(WINDOW),
            has_success,
        };
        if let Ok(run) = report::load_run(dir) {
            for (r, s) in run.reward.iter().zip(&run.success) {
                w.reward.push(*r);
                w.success.push(*s);
            }
            // A task without success leaves the column empty (NaN here) in every row.
            if !run.success.is_empty() {
                w.has_success = run.success.iter().any(|s| !s.is_nan());
            }
        }
        w
    }
    fn push(&mut self, reward: f64, success: bool, has_success: bool) {
        self.reward.push(reward);
        self.success.push(if success { 1.0 } else { 0.0 });
        self.has_success = has_success;
    }
    fn reward(&self) -> f64 {
        self.reward.value()
    }
    /// ` | success(100) 0.42`, or nothing for a task without success.
    fn success_field(&self) -> String {
        if self.has_success {
            format!(" | success(100) {:.2}", self.success.value())
        } else {
            String::new()
        }
    }
    /// `, success ratio 0.42` for the closing line, or nothing.
    fn success_summary(&self) -> String {
        if self.has_success {
            format!(", success ratio {:.2}", self.success.value())
        } else {
            String::new()
        }
    }
}

/// `--episodes`: a whole number, 1 or more, with a message that says so (`-5` included).
fn episode_count(text: &str) -> Result<usize, String> {
    text.parse::<usize>()
        .ok()
        .filter(|&n| n >= 1)
        .ok_or_else(|| {
            format!("`{text}` is not a number of episodes: give a whole number, 1 or more")
        })
}

/// A progress line on stderr; a closed stderr (a dead `tee`) does not stop the training.
fn log_line(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// Episodes between progress lines when stderr is not a terminal.
const LOG_EVERY: usize = 100;

/// Greedy episodes of the evaluation printed when training ends.
const FINAL_EVAL_EPISODES: usize = 100;

pub fn run(a: TrainArgs) -> CliResult {
    let mut run = open_run(&a)?;
    let stop = crate::signals::stop_flag();
    let trained_before = run.trainer().total_steps();
    let progress = Progress::new(&run, a.quiet);
    // Until an episode says, a task reports success if it is the transport task (the
    // matrix games do not); a user's task says with its first episode.
    let mut window = Window::new(run.dir(), run.trainer().config().task.is_transport());
    while !run.is_done() {
        if stop.load(Ordering::SeqCst) {
            let path = run.checkpoint()?;
            progress.bar.abandon();
            eprintln!(
                "interrupted after episode {}: checkpoint {}\ncontinue with: slicc train --resume {}",
                run.trainer().episode(),
                path.display(),
                run.dir().display()
            );
            return Ok(ExitCode::from(crate::signals::INTERRUPTED));
        }
        let rec = match run.train_episode() {
            Ok(r) => r,
            Err(e) => {
                progress.bar.abandon();
                let kept = match slicc::train::run::checkpoints(run.dir()).first() {
                    Some(c) => format!("its last checkpoint, {}, is intact", c.display()),
                    None => "it had written no checkpoint yet".to_owned(),
                };
                return Err(format!("{e}\nthe run stopped; {kept}").into());
            }
        };
        window.push(rec.reward, rec.success, rec.has_success);
        for notice in run.take_notices() {
            progress.say(&format!("warning: {notice}"));
        }
        progress.episode(&run, &rec, &window);
    }
    progress.bar.finish_and_clear();
    let rate = if run.trainer().total_steps() == trained_before {
        "already finished: nothing left to train".to_owned()
    } else {
        format!("{:.0} steps/s", run.steps_per_second())
    };
    println!(
        "done: {}, {} episodes, {} steps, last-100 mean reward {:.2}{}, {rate}\nrun directory: {}",
        run.trainer().config().learner.name(),
        run.trainer().episode(),
        run.trainer().total_steps(),
        window.reward(),
        window.success_summary(),
        run.dir().display()
    );
    print_final_evaluation(&run)?;
    Ok(ExitCode::SUCCESS)
}

/// The run `train` continues (`--resume`) or creates, saying on stderr what resuming found.
fn open_run(a: &TrainArgs) -> Result<Run, Box<dyn std::error::Error>> {
    let Some(dir) = &a.resume else {
        let mut overrides = a.set.clone();
        if let Some(s) = a.seed {
            overrides.push(format!("seed={s}"));
        }
        if let Some(e) = a.episodes {
            overrides.push(format!("episodes={e}"));
        }
        let config = RunConfig::resolve(a.config.as_deref(), &overrides)?;
        for w in config.warnings() {
            eprintln!("warning: {w}");
        }
        let dir = a.out.clone().unwrap_or_else(|| {
            let stem = a
                .config
                .as_ref()
                .and_then(|p| p.file_stem())
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| config.learner.name().to_owned());
            PathBuf::from("runs").join(format!("{stem}-seed{}", config.seed))
        });
        return Ok(Run::create_with(
            &dir,
            config,
            a.force,
            slicc_physics::source(),
        )?);
    };
    // The same directory however it is written (`./runs/x` and `runs/x`).
    let same = |d: &PathBuf, o: &PathBuf| {
        d == o
            || matches!(
                (std::fs::canonicalize(d), std::fs::canonicalize(o)),
                (Ok(a), Ok(b)) if a == b
            )
    };
    if let (Some(d), Some(o)) = (dir, &a.out)
        && !same(d, o)
    {
        return Err(format!(
            "--resume {} --out {}: a resumed run stays in its directory; give one of them",
            d.display(),
            o.display()
        )
        .into());
    }
    let dir = dir
        .clone()
        .or(a.out.clone())
        .ok_or("--resume needs a run directory: --resume DIR")?;
    let (run, info) = Run::resume_with(&dir, a.episodes, slicc_physics::source())?;
    if let Some(p) = &info.config_restored_from {
        eprintln!(
            "config.toml was missing: written again from {}",
            p.display()
        );
    }
    for (path, why) in &info.skipped {
        eprintln!("warning: skipping checkpoint {}: {why}", path.display());
    }
    match &info.checkpoint {
        Some(p) => eprintln!(
            "resuming {} from {} (episode {})",
            dir.display(),
            p.display(),
            run.trainer().episode()
        ),
        None => eprintln!(
            "no usable checkpoint in {}: starting the run over",
            dir.display()
        ),
    }
    Ok(run)
}

/// What a person watching sees: a progress bar on a terminal; off one (a Slurm log,
/// `2>log`), where the bar draws nothing, plain lines instead: a start line and one every
/// [`LOG_EVERY`] episodes.
struct Progress {
    bar: ProgressBar,
    plain_log: bool,
    total: u64,
}

impl Progress {
    /// Starts the bar at the run's episode and says what trains where (and the malfunction,
    /// if the config has one).
    fn new(run: &Run, quiet: bool) -> Self {
        let config = run.trainer().config();
        let total = config.episodes as u64;
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr_with_hz(4))
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30.cyan/blue} ep {pos}/{len} {msg} (eta {eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_position(run.trainer().episode() as u64);
        bar.enable_steady_tick(Duration::from_millis(250));
        let progress = Self {
            bar,
            plain_log: !quiet && !std::io::stderr().is_terminal(),
            total,
        };
        progress.say(&format!(
            "training {} in {} ({total} episodes)",
            config.learner.name(),
            run.dir().display(),
        ));
        let m = &config.env.malfunction;
        if !m.is_none() {
            let remap: Vec<String> = m.remap.iter().map(|(a, b)| format!("{a}->{b}")).collect();
            progress.say(&format!(
                "malfunction: the {} robot performs {} from episode {} on",
                m.robot.name(),
                remap.join(" "),
                m.after_episode + 1
            ));
        }
        progress
    }

    /// A line above the bar, or a plain line off a terminal.
    fn say(&self, line: &str) {
        if self.plain_log {
            log_line(line);
        } else {
            self.bar.println(line);
        }
    }

    /// The bar after an episode, and off a terminal a line every [`LOG_EVERY`] episodes.
    fn episode(&self, run: &Run, rec: &slicc::train::EpisodeRecord, window: &Window) {
        // The bar pads the reward, so that it does not jitter as the sign and digits change.
        let stats = |width: usize| {
            format!(
                "reward(100) {:width$.2}{} | eps {:.3} | {:.0} steps/s",
                window.reward(),
                window.success_field(),
                rec.epsilon,
                run.steps_per_second()
            )
        };
        if self.plain_log && rec.episode.is_multiple_of(LOG_EVERY) {
            log_line(&format!(
                "episode {}/{} | {}",
                rec.episode,
                self.total,
                stats(0)
            ));
        }
        self.bar.set_position(rec.episode as u64);
        self.bar.set_message(format!("| {}", stats(8)));
    }
}

/// What the user wants to know first: do the final weights, acting greedily, succeed? The
/// same numbers as `slicc eval --run DIR --episodes 100`.
fn print_final_evaluation(run: &Run) -> Result<(), Box<dyn std::error::Error>> {
    let (config, mut learner) = slicc::train::run::load_trained(run.dir())?;
    let trained = slicc::train::run::trained_episodes(run.dir(), &config)?;
    if !config.task.is_transport() {
        // A built-in task other than transport (the matrix games): its return, and success
        // where it reports one.
        let greedy = slicc::train::evaluate_task(
            &config,
            &slicc_physics::source(),
            learner.as_mut(),
            FINAL_EVAL_EPISODES,
            trained,
        )?;
        println!(
            "greedy evaluation of the final weights: team return {:.2} ± {:.2} over {} episodes; more with: slicc eval --run {} --episodes 500",
            greedy.reward_mean,
            greedy.reward_ci95,
            greedy.episodes,
            run.dir().display()
        );
        return Ok(());
    }
    let (greedy, _) = slicc::train::eval::evaluate(
        &slicc_physics::simulators(),
        &config.env,
        learner.as_mut(),
        FINAL_EVAL_EPISODES,
        config.seed,
        trained,
    )?;
    println!(
        "greedy evaluation of the final weights: success ratio {:.2} ({} of {} episodes), reward {:.2} ± {:.2}; more with: slicc eval --run {} --episodes 500",
        greedy.success_ratio,
        greedy.successes,
        greedy.episodes,
        greedy.reward_mean,
        greedy.reward_ci95,
        run.dir().display()
    );
    let (hits, lookups) =
        slicc::learn::QNetwork::cache_hits_of(run.trainer().learner().q_networks());
    if lookups > 0 {
        println!(
            "bootstrap values: {:.0}% of this process's {lookups} lookups (a minibatch row of one network each) were remembered, not recomputed (learn.bootstrap_cache)",
            100.0 * hits as f64 / lookups as f64
        );
    }
    Ok(())
}
