//! The benchmark grid of the Rust-native tasks (EPyMARL's repeated climbing and penalty
//! games, `env::matrix_task`) with EPyMARL's protocol: every learner over seeds, a step
//! budget, a greedy evaluation every `eval_every` steps, and EPyMARL's two summaries per task
//! and learner (Papoudakis et al., 2021):
//!
//! - **maximum return**: the evaluation whose mean over seeds is highest, its mean and 95%
//!   Student-t interval over seeds;
//! - **average return**: each seed's mean over all its evaluations (the untrained one at step
//!   0 included), their mean and interval.
//!
//! The grid's layout is that of `python -m slicc.benchmark` (configs/, grid.toml, runs/,
//! benchmark.json), whose report (rliable's aggregates, marl-eval's JSON, figures) reads it
//! too; the configs are the same (a test of the Python package compares them).

use std::path::{Path, PathBuf};

use crate::learn::LearnerKind;
use crate::train::csv_table::{CsvError, CsvTable};
use crate::train::{ConfigFileError, RunConfig};

use super::sweep::Sweep;

/// EPyMARL's protocol: steps per run, steps between evaluations, episodes per evaluation,
/// seeds.
pub const PROTOCOL: (u64, u64, usize, u64) = (2_050_000, 50_000, 100, 5);

/// Steps over which ε falls from 1 to 0.05 (EPyMARL's 50k).
pub const EPSILON_STEPS: u64 = 50_000;

/// A Rust-native benchmark task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NativeTask {
    /// Its name in the grid (as `python -m slicc.benchmark` names it).
    pub name: &'static str,
    /// `[task.args]` of the `matrix` task, as `key=value` overrides.
    pub args: &'static [&'static str],
    /// Steps per episode.
    pub episode_length: u64,
}

/// The Rust-native tasks.
pub const NATIVE_TASKS: [NativeTask; 2] = [
    NativeTask {
        name: "matrix-climbing",
        args: &["task.args.game=\"climbing\"", "task.args.episode_length=25"],
        episode_length: 25,
    },
    NativeTask {
        name: "matrix-penalty-100",
        args: &[
            "task.args.game=\"penalty\"",
            "task.args.penalty=-100",
            "task.args.episode_length=25",
        ],
        episode_length: 25,
    },
];

/// The learners' shared settings (EPyMARL's scale: 64 hidden units, Adam at 5e-4, γ = 0.99,
/// gradients clipped at 10, ε annealed to 0.05 over 50k steps), the same for every learner.
/// Targets sync every 2000 updates (slicc's default): EPyMARL's 200 counts episodes, and at
/// 200 updates QMIX diverged on Speaker-Listener (docs/results/benchmarks).
pub const PROFILE: &[&str] = &[
    "learn.gamma=0.99",
    "learn.hidden=64",
    "learn.batch_size=32",
    "learn.replay_capacity=100000",
    "learn.learning_rate=0.0005",
    "learn.grad_clip=10.0",
    "learn.target_sync=2000",
    "learn.policy_average=0.0",
    "learn.scale_inputs=true",
    "explore.epsilon_start=1.0",
    "explore.epsilon_min=0.05",
    "output.tensorboard=false",
    "output.checkpoint_every=1000",
    "output.keep_checkpoints=1",
];

/// The grid's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchmarkConfig {
    /// Seeds 0..seeds.
    pub seeds: u64,
    /// Environment steps per run.
    pub steps: u64,
    /// Steps between greedy evaluations.
    pub eval_every: u64,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
}

impl Default for BenchmarkConfig {
    fn default() -> Self {
        let (steps, eval_every, eval_episodes, seeds) = PROTOCOL;
        Self {
            seeds,
            steps,
            eval_every,
            eval_episodes,
        }
    }
}

/// The run config of one cell (seed 0).
pub fn cell_config(
    task: &NativeTask,
    learner: LearnerKind,
    b: &BenchmarkConfig,
) -> Result<RunConfig, ConfigFileError> {
    let episodes = EPSILON_STEPS.div_ceil(task.episode_length) as f64;
    // Rounded to 6 decimals, as the Python package writes it.
    let decay: f64 = format!("{:.6}", 0.05f64.powf(1.0 / episodes))
        .parse()
        .expect("a formatted number parses");
    let reward = if learner.learns_team_reward() {
        "team"
    } else {
        "own"
    };
    let mut set: Vec<String> = vec![
        format!("learner=\"{}\"", learner.name()),
        "episodes=1000000000".into(),
        format!("steps={}", b.steps),
        "task.name=\"matrix\"".into(),
        format!("task.reward=\"{reward}\""),
        format!("explore.epsilon_decay={decay}"),
        "eval.every=0".into(),
        format!("eval.every_steps={}", b.eval_every),
        format!("eval.episodes={}", b.eval_episodes),
    ];
    set.extend(PROFILE.iter().map(|s| s.to_string()));
    set.extend(task.args.iter().map(|s| s.to_string()));
    RunConfig::resolve(None, &set)
}

/// The grid `tasks x learners x seeds` under `out` (runs in `out/runs/<task>__<learner>/seed<k>`),
/// its config files written to `out/configs` and its sweep to `out/grid.toml`, with
/// `out/benchmark.json` describing it.
pub fn plan(
    out: &Path,
    tasks: &[NativeTask],
    learners: &[LearnerKind],
    b: &BenchmarkConfig,
) -> Result<Sweep, String> {
    let root = std::path::absolute(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let configs = root.join("configs");
    std::fs::create_dir_all(&configs).map_err(|e| format!("{}: {e}", configs.display()))?;
    let mut named = Vec::new();
    let mut files: Vec<PathBuf> = Vec::new();
    for task in tasks {
        for &learner in learners {
            let name = format!("{}__{}", task.name, learner.name());
            let config = cell_config(task, learner, b).map_err(|e| e.to_string())?;
            let path = configs.join(format!("{name}.toml"));
            crate::fsio::write_atomic(&path, config.to_toml().as_bytes())
                .map_err(|e| format!("{}: {e}", path.display()))?;
            files.push(path);
            named.push((name, config));
        }
    }
    let seeds: Vec<u64> = (0..b.seeds).collect();
    let sweep = Sweep::grid(&root.join("runs"), named, &seeds, None).map_err(|e| e.to_string())?;
    let quoted: Vec<String> = files
        .iter()
        .map(|p| format!("    {:?}", p.display().to_string()))
        .collect();
    let grid = format!(
        "# The benchmark grid (slicc experiment benchmark): a sweep of tasks x learners x seeds.\n\
         out = {:?}\nconfigs = [\n{},\n]\nseeds = {seeds:?}\n",
        root.join("runs").display().to_string(),
        quoted.join(",\n"),
    );
    let path = root.join("grid.toml");
    crate::fsio::write_atomic(&path, grid.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let (p_steps, p_every, p_episodes, p_seeds) = PROTOCOL;
    let task_list: Vec<String> = tasks
        .iter()
        .map(|t| format!("{:?}: {{\"env\": \"builtin:matrix\"}}", t.name))
        .collect();
    let learner_list: Vec<String> = learners.iter().map(|l| format!("{:?}", l.name())).collect();
    let meta = format!(
        "{{\n  \"tasks\": {{{}}},\n  \"learners\": [{}],\n  \"seeds\": {},\n  \"steps\": {},\n  \
         \"eval_every\": {},\n  \"eval_episodes\": {},\n  \"protocol\": {{\"steps\": {p_steps}, \
         \"eval_every\": {p_every}, \"eval_episodes\": {p_episodes}, \"seeds\": {p_seeds}}}\n}}\n",
        task_list.join(", "),
        learner_list.join(", "),
        b.seeds,
        b.steps,
        b.eval_every,
        b.eval_episodes
    );
    let path = root.join("benchmark.json");
    crate::fsio::write_atomic(&path, meta.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(sweep)
}

/// EPyMARL's summaries of one task and learner.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// `<task>__<learner>`.
    pub name: String,
    /// Seeds with an evaluation.
    pub seeds: usize,
    /// Maximum return: mean and 95% half-width over seeds, and the step it was at.
    pub max_return: (f64, f64, u64),
    /// Average return: mean and 95% half-width over seeds.
    pub average_return: (f64, f64),
}

/// Two-sided 95% Student-t quantile for `df` degrees of freedom.
fn t95(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    T.get(df.wrapping_sub(1)).copied().unwrap_or(1.96)
}

/// Mean and Student-t 95% half-width (0 for one value).
fn mean_ci(xs: &[f64]) -> (f64, f64) {
    let n = xs.len();
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, t95(n - 1) * (var / n as f64).sqrt())
}

/// `(steps, reward_mean)` of a run's evaluations (none without eval.csv); a row that is not
/// two finite numbers there is an error naming its line.
fn evaluations(run: &Path) -> Result<Vec<(u64, f64)>, CsvError> {
    let Some(t) = CsvTable::read_if_present(&run.join(crate::train::run::files::EVAL))? else {
        return Ok(Vec::new());
    };
    let steps = t.numbers("steps")?;
    let rewards = t.numbers("reward_mean")?;
    Ok(steps.into_iter().map(|s| s as u64).zip(rewards).collect())
}

/// The summaries of every group of the sweep whose runs are complete (a group with some
/// runs unfinished is summarised over those that are).
pub fn summarize(sweep: &Sweep) -> Result<Vec<Summary>, CsvError> {
    let mut names: Vec<&str> = sweep.runs.iter().map(|r| r.name.as_str()).collect();
    names.dedup();
    let mut out = Vec::new();
    for name in names {
        let runs: Vec<Vec<(u64, f64)>> = sweep
            .runs
            .iter()
            .filter(|r| {
                r.name == name
                    && crate::train::run::is_complete(&r.out, r.config.episodes, r.config.steps)
            })
            .map(|r| evaluations(&r.out))
            .filter(|e| e.as_ref().map_or(true, |e| !e.is_empty()))
            .collect::<Result<_, _>>()?;
        let Some(n) = runs.iter().map(Vec::len).min() else {
            continue;
        };
        let at_eval = |k: usize| -> Vec<f64> { runs.iter().map(|e| e[k].1).collect::<Vec<f64>>() };
        let best = (0..n)
            .max_by(|&a, &b| mean_ci(&at_eval(a)).0.total_cmp(&mean_ci(&at_eval(b)).0))
            .unwrap_or(0);
        let (m, h) = mean_ci(&at_eval(best));
        let averages: Vec<f64> = runs
            .iter()
            .map(|e| e[..n].iter().map(|x| x.1).sum::<f64>() / n as f64)
            .collect();
        out.push(Summary {
            name: name.to_owned(),
            seeds: runs.len(),
            max_return: (m, h, runs[0][best].0),
            average_return: mean_ci(&averages),
        });
    }
    Ok(out)
}

/// The summaries as a Markdown table.
pub fn markdown(summaries: &[Summary], b: &BenchmarkConfig) -> String {
    let mut s = format!(
        "# Benchmark: the Rust-native tasks\n\n{} seeds planned, {} steps per run, a greedy \
         evaluation of {} episodes every {} steps (EPyMARL's protocol: {} steps, every {}, {} \
         episodes, {} seeds). Team returns (both agents' payoffs summed, EPyMARL's units: at \
         most 550 in climbing, 500 in penalty), 95% Student-t intervals over seeds. \
         `python -m slicc.benchmark report DIR` adds rliable's aggregates, marl-eval's JSON \
         and figures.\n\n| task__learner | seeds | maximum return | at step | average return |\n\
         |---|---|---|---|---|\n",
        b.seeds,
        b.steps,
        b.eval_episodes,
        b.eval_every,
        PROTOCOL.0,
        PROTOCOL.1,
        PROTOCOL.2,
        PROTOCOL.3
    );
    for r in summaries {
        s += &format!(
            "| {} | {} | {:.1} ± {:.1} | {} | {:.1} ± {:.1} |\n",
            r.name,
            r.seeds,
            r.max_return.0,
            r.max_return.1,
            r.max_return.2,
            r.average_return.0,
            r.average_return.1
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_t_interval_and_the_epsilon_schedule_are_as_written() {
        let (m, h) = mean_ci(&[1.0, 2.0, 3.0]);
        assert_eq!(m, 2.0);
        assert!((h - 4.303 / 3f64.sqrt()).abs() < 1e-12);
        let c = cell_config(
            &NATIVE_TASKS[0],
            LearnerKind::Qmix,
            &BenchmarkConfig::default(),
        )
        .unwrap();
        // ε reaches 0.05 after 50k steps of 25-step episodes: 2000 episodes.
        let eps = c.explore.epsilon_decay.powi(2000);
        assert!((eps - 0.05).abs() < 1e-3, "{eps}");
        assert_eq!(c.task.reward, crate::env::TaskReward::Team);
        assert_eq!(
            (c.steps, c.eval.every_steps, c.eval.every),
            (2_050_000, 50_000, 0)
        );
    }
}
