//! `slicc eval`: greedy evaluation of a trained run.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use slicc::learn::{Learner, Scripted};
use slicc::train::RunConfig;
use slicc::train::eval::{evaluate, trajectory_csv};
use slicc::train::run::{load_trained, trained_episodes};

use crate::CliResult;

/// What acts in the evaluated episodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Policy {
    /// The run's trained networks (`--run`).
    Learned,
    /// The reference controller a learner must beat: each robot turns to θ*, then holds v*,
    /// from its own state, with no formation feedback (`learn::Scripted`). On the task of
    /// `--config`, of `--run`, or the default task, with healthy robots.
    Scripted,
}

/// Evaluate a trained run greedily (epsilon = 0): success ratio, episode reward, and how
/// episodes failed. `--policy scripted` evaluates the reference controller instead.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The run directory (as written by `slicc train`); needed for the learned policy.
    #[arg(long, value_name = "DIR", required_if_eq("policy", "learned"))]
    run: Option<PathBuf>,
    /// What acts: the run's trained networks, or the scripted reference controller.
    #[arg(long, value_enum, default_value_t = Policy::Learned)]
    policy: Policy,
    /// The task (a run config, TOML) for `--policy scripted` [default: the run's, else the
    /// default task].
    #[arg(long, value_name = "FILE", conflicts_with = "run")]
    config: Option<PathBuf>,
    /// Evaluation episodes.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of the evaluation stream (initial states and noise) [default: the run's seed].
    #[arg(long)]
    seed: Option<u64>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Write every step of the first episode to this CSV file.
    #[arg(long, value_name = "FILE")]
    trajectory: Option<PathBuf>,
}

pub fn run(a: EvalArgs) -> CliResult {
    if a.episodes == 0 || a.episodes > 10_000_000 {
        return Err(format!("--episodes {}: allowed is 1 to 10000000", a.episodes).into());
    }
    let (config, mut learner, trained, shown): (RunConfig, Box<dyn Learner>, usize, String) =
        match (a.policy, &a.run) {
            (Policy::Learned, None) => {
                return Err("--run DIR is needed to evaluate a learned policy".into());
            }
            (Policy::Learned, Some(run)) => {
                let (config, mut learner) = load_trained(run)?;
                if !config.task.is_transport() {
                    return eval_builtin_task(&a, run, &config, learner.as_mut());
                }
                // The robots as they were when these weights were saved (a malfunction may
                // have begun).
                let trained = trained_episodes(run, &config)?;
                let shown = format!("{} ({})", run.display(), config.learner.name());
                (config, learner, trained, shown)
            }
            (Policy::Scripted, run) => {
                // Only the task is used: no weights are needed, and the robots are healthy.
                let config = match run {
                    Some(run) => RunConfig::load(&run.join(slicc::train::run::files::CONFIG), &[])?,
                    None => RunConfig::resolve(a.config.as_deref(), &[])?,
                };
                let scripted: Box<dyn Learner> = Box::new(Scripted::new(&config.env));
                let shown = match (run, &a.config) {
                    (Some(run), _) => {
                        format!("the scripted controller on the task of {}", run.display())
                    }
                    (None, Some(c)) => {
                        format!("the scripted controller on the task of {}", c.display())
                    }
                    (None, None) => "the scripted controller on the default task".to_owned(),
                };
                (config, scripted, 0, shown)
            }
        };
    let seed = a.seed.unwrap_or(config.seed);
    let (report, trajectory) = evaluate(
        &slicc_physics::simulators(),
        &config.env,
        learner.as_mut(),
        a.episodes,
        seed,
        trained,
    )?;
    if let Some(path) = &a.trajectory {
        let text = trajectory_csv(&trajectory, &config.env.actions);
        slicc::fsio::write_atomic(path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{shown}, {} greedy episodes, evaluation seed {seed}",
            report.episodes
        );
        println!(
            "success ratio   {:.3}  ({} of {})",
            report.success_ratio, report.successes, report.episodes
        );
        println!(
            "episode reward  {:.3} ± {:.3} (95% CI), std {:.3}",
            report.reward_mean, report.reward_ci95, report.reward_std
        );
        println!("episode length  {:.1}", report.length_mean);
        println!("failures by condition (an episode can fail several):");
        println!(
            "  (1) formation left ±{} m   {}",
            config.env.episode.success_distance, report.failed_formation
        );
        if config.env.doorway.enabled {
            println!("  (2) not through to the goal {}", report.failed_target);
            println!("  object dropped              {}", report.dropped);
            println!("  touched the wall            {}", report.touched_wall);
        } else {
            println!("  (2) not at target at end    {}", report.failed_target);
            println!(
                "  (3) shorter than {} steps  {}",
                config.env.episode.success_min_steps, report.failed_length
            );
            println!("  object dropped (terminated) {}", report.dropped);
        }
        if let Some(p) = &a.trajectory {
            println!("trajectory of episode 1: {}", p.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `slicc eval` of a run on a built-in task other than transport (the matrix games): the
/// team's return and each agent's, and success where the task reports it.
fn eval_builtin_task(
    a: &EvalArgs,
    run: &std::path::Path,
    config: &RunConfig,
    learner: &mut dyn Learner,
) -> CliResult {
    if a.trajectory.is_some() || a.seed.is_some() {
        return Err(format!(
            "--trajectory and --seed apply to the transport task; {} trained on task {:?}",
            run.display(),
            config.task.name
        )
        .into());
    }
    let trained = trained_episodes(run, config)?;
    let report = slicc::train::evaluate_task(
        config,
        &slicc_physics::source(),
        learner,
        a.episodes,
        trained,
    )?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{} ({}) on task {:?}, {} greedy episodes",
        run.display(),
        config.learner.name(),
        config.task.name,
        report.episodes
    );
    println!(
        "team return     {:.3} ± {:.3} (95% CI)",
        report.reward_mean, report.reward_ci95
    );
    for (agent, (mean, ci)) in config.task.agents.iter().zip(&report.agent_returns) {
        println!("  {:<12} {mean:.3} ± {ci:.3}", agent.name);
    }
    if report.has_success {
        println!(
            "success ratio   {:.3}  ({} of {})",
            report.success_ratio, report.successes, report.episodes
        );
    }
    println!("episode length  {:.1}", report.length_mean);
    Ok(ExitCode::SUCCESS)
}
