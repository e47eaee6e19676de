//! Trains SLiCC on a task of your own with slicc's trainer: the run folder, checkpoints, an
//! exact resume and greedy evaluation work as for the built-in task, and `slicc inspect` and
//! `slicc export --onnx` read the run afterwards.
//!
//! ```sh
//! cargo run --release -p slicc --example custom_task -- runs/corridor
//! slicc inspect --run runs/corridor --obs 3,1,1     # P sees both movers, the follower itself
//! slicc export --run runs/corridor --onnx runs/corridor/onnx
//! ```
//!
//! The task (`task.rs`) implements `slicc::env::MultiAgentEnv` and nothing else; this file
//! names it in the run's config (`[task]`), hands the trainer its factory, trains half the
//! episodes, resumes from the checkpoint as a new process would, and evaluates the policy.

mod task;

use std::path::PathBuf;

use slicc::env::{MultiAgentEnv, TaskArgs, TaskReward};
use slicc::learn::LearnerKind;
use slicc::train::{EnvSource, Run, RunConfig, evaluate_task};

/// The run's config: SLiCC on the corridor, small networks, short exploration.
fn config(episodes: usize) -> RunConfig {
    let mut c = RunConfig {
        learner: LearnerKind::Slicc,
        seed: 1,
        episodes,
        ..RunConfig::default()
    };
    c.task.name = "corridor".into();
    c.task.leader = "front".into(); // P; "back" is the follower
    c.task.reward = TaskReward::Own; // each mover's own reward (here they are paid alike)
    c.learn.hidden = 64;
    c.learn.batch_size = 32;
    c.learn.replay_capacity = 20_000;
    c.learn.target_sync = 200; // a short task: sync the target every 200 updates
    c.learn.policy_average = 0.0; // act with the online weights (no running average)
    c.learn.scale_inputs = true; // positions 0..8 to about one unit
    c.explore.epsilon_decay = 0.98;
    c.eval.every = 50;
    c.eval.episodes = 20;
    c.output.checkpoint_every = 50;
    c.output.tensorboard = false;
    c
}

/// The factory: the task's arguments (`task.args`, none here) and a seed to a fresh corridor.
fn source() -> EnvSource {
    EnvSource::factory(|_args: &TaskArgs, seed: u64| {
        Ok(Box::new(task::Corridor::new(seed)) as Box<dyn MultiAgentEnv>)
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "runs/corridor".into()),
    );
    let episodes: usize = match std::env::args().nth(2) {
        Some(n) => n
            .parse()
            .map_err(|_| format!("episodes: {n:?} is not a count"))?,
        None => 400,
    };

    // The first half, then the process "stops" (the run is dropped after a checkpoint).
    let mut half = config(episodes);
    half.episodes = episodes / 2;
    let mut run = Run::create_with(&dir, half, true, source())?;
    while !run.is_done() {
        run.train_episode()?;
    }
    drop(run);

    // A new process resumes from the newest checkpoint, with the full budget.
    let (mut run, info) = Run::resume_with(&dir, Some(episodes), source())?;
    let from = info.checkpoint.as_ref().map(|p| p.display().to_string());
    println!(
        "resumed from {}",
        from.unwrap_or_else(|| "the start".into())
    );
    let mut last = Vec::new();
    while !run.is_done() {
        let r = run.train_episode()?;
        last.push(r.success);
    }
    drop(run);
    let tail = &last[last.len().saturating_sub(50)..];
    let training = tail.iter().filter(|s| **s).count() as f64 / tail.len().max(1) as f64;

    // Greedy evaluation of the saved policy, as `slicc eval` does for the built-in task.
    let (config, mut learner) = slicc::train::run::load_trained(&dir)?;
    let report = evaluate_task(&config, &source(), learner.as_mut(), 100, config.episodes)?;
    println!(
        "{}: training success {training:.2} over the last {} episodes; greedy success {:.2} \
         of {} episodes, return {:.2} ± {:.2}",
        dir.display(),
        tail.len(),
        report.success_ratio,
        report.episodes,
        report.reward_mean,
        report.reward_ci95
    );
    Ok(())
}
