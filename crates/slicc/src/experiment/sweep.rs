//! A sweep: a list of configs crossed with a list of seeds. Each run depends only on
//! (config, seed, out dir), so `slicc sweep run SWEEP --index I` can execute run `I` anywhere
//! (a Slurm array task, a Ray job, a local thread) and re-running a finished index is a no-op.
//!
//! ```toml
//! out = "runs/paper"                       # run i goes to <out>/<config name>/seed<seed>
//! configs = ["configs/paper/slicc-rp-alpha.toml", "configs/paper/centralized.toml"]
//! seeds = [0, 1, 2, 3, 4]
//! episodes = 3000                          # optional: overrides every config's episodes
//! steps = 200000                           # optional: every config's step budget
//! set = ["learn.hidden=512"]               # optional: overrides applied to every config
//! ```
//! Relative paths are resolved against the current directory.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use serde::Deserialize;

use crate::train::metrics::EpisodeRecord;
use crate::train::{ConfigFileError, EnvSource, Run, RunConfig, RunError};

/// A sweep file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Output root.
    pub out: PathBuf,
    /// Config files.
    pub configs: Vec<PathBuf>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Episode budget for every run (else each config's own).
    #[serde(default)]
    pub episodes: Option<usize>,
    /// Step budget for every run (else each config's own).
    #[serde(default)]
    pub steps: Option<u64>,
    /// `key=value` overrides for every run.
    #[serde(default)]
    pub set: Vec<String>,
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRun {
    /// Position in the sweep (configs outer, seeds inner).
    pub index: usize,
    /// The config's name (its file stem), which names the group in reports.
    pub name: String,
    /// The fully resolved config, seed included.
    pub config: RunConfig,
    /// The run directory.
    pub out: PathBuf,
}

/// A resolved sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Its runs, in index order.
    pub runs: Vec<SweepRun>,
}

impl Sweep {
    /// Reads and resolves a sweep file.
    pub fn load(path: &Path) -> Result<Self, ConfigFileError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigFileError::Io {
            path: shown.clone(),
            source,
        })?;
        let file: SweepFile = toml::from_str(&text).map_err(|e| ConfigFileError::Parse {
            path: shown.clone(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        let mut named = Vec::new();
        for c in &file.configs {
            let name = c
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into());
            let mut config = RunConfig::load(c, &file.set)?;
            if let Some(steps) = file.steps {
                config.steps = steps;
            }
            named.push((name, config));
        }
        Self::grid(&file.out, named, &file.seeds, file.episodes).map_err(|e| match e {
            ConfigFileError::Sweep { message, .. } => ConfigFileError::Sweep {
                source_name: shown,
                message,
            },
            e => e,
        })
    }

    /// The grid `configs x seeds` under `out`, each config named.
    pub fn grid(
        out: &Path,
        configs: Vec<(String, RunConfig)>,
        seeds: &[u64],
        episodes: Option<usize>,
    ) -> Result<Self, ConfigFileError> {
        // Two runs with one output directory would write into each other.
        let duplicate = |what: &str, value: String| ConfigFileError::Sweep {
            source_name: "sweep".into(),
            message: format!(
                "{what} {value} is listed twice: its runs would share one output directory; list each once"
            ),
        };
        for (k, s) in seeds.iter().enumerate() {
            if seeds[..k].contains(s) {
                return Err(duplicate("seed", s.to_string()));
            }
        }
        for (k, (name, _)) in configs.iter().enumerate() {
            if configs[..k].iter().any(|(n, _)| n == name) {
                return Err(duplicate("config", format!("`{name}`")));
            }
        }
        let mut runs = Vec::new();
        for (name, base) in configs {
            for &seed in seeds {
                let mut config = base.clone();
                config.seed = seed;
                if let Some(e) = episodes {
                    config.episodes = e;
                }
                config
                    .validate()
                    .map_err(|error| ConfigFileError::Invalid {
                        source_name: format!("sweep config `{name}`"),
                        error,
                    })?;
                runs.push(SweepRun {
                    index: runs.len(),
                    out: out.join(&name).join(format!("seed{seed}")),
                    name: name.clone(),
                    config,
                });
            }
        }
        Ok(Self { runs })
    }

    /// Run `index`, or an error saying which indices there are.
    pub fn get(&self, index: usize) -> Result<&SweepRun, String> {
        self.runs.get(index).ok_or_else(|| match self.runs.len() {
            0 => format!("index {index} is out of range: the sweep has no runs"),
            n => format!(
                "index {index} is out of range: the sweep has {n} run{}, indices 0 to {}",
                if n == 1 { "" } else { "s" },
                n - 1
            ),
        })
    }

    /// Total training episodes over all runs.
    pub fn total_episodes(&self) -> u64 {
        self.runs.iter().map(|r| r.config.episodes as u64).sum()
    }
}

/// How a run stood when `run_one` was called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// It had not started.
    Fresh,
    /// It had stopped part-way and was resumed from this episode.
    Resumed(usize),
    /// It was already complete; nothing was run.
    Complete,
}

/// What [`run_one`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// The run is complete; it stood as `Start` says when called.
    Done(Start),
    /// `stop` was raised: the run was checkpointed after `episode` into `checkpoint` (and
    /// resumes from there when run again), or, with `None`, it was not started.
    Stopped(Option<(usize, PathBuf)>),
}

/// Runs (or resumes, or skips) one sweep run to completion, or until `stop` is raised (a
/// Ctrl-C or SIGTERM handler raises it): then the run finishes its episode and checkpoints.
/// `on_episode` sees each new episode's record. A built-in task on the kinematic model;
/// otherwise [`run_one_with`].
pub fn run_one(
    run: &SweepRun,
    stop: &AtomicBool,
    on_episode: impl FnMut(&EpisodeRecord),
) -> Result<Outcome, RunError> {
    run_one_with(run, EnvSource::default(), stop, on_episode)
}

/// [`run_one`] for a run whose task `source` builds (a user's task: its factory, and the
/// Python package passes the factory a run's `task.args.factory` names; the physics
/// simulator: `EnvSource::Builtin(slicc_physics::simulators())`).
pub fn run_one_with(
    run: &SweepRun,
    source: EnvSource,
    stop: &AtomicBool,
    mut on_episode: impl FnMut(&EpisodeRecord),
) -> Result<Outcome, RunError> {
    // A stop before a run opens leaves it as it is (a complete one is still reported so).
    let stopped = || stop.load(Ordering::SeqCst);
    let cfg_path = run.out.join(crate::train::run::files::CONFIG);
    let (mut r, start) = if cfg_path.exists() {
        let existing = RunConfig::load_run(&cfg_path)?;
        let mut want = run.config.clone();
        want.episodes = existing.episodes;
        // A task's agents and state are recorded when its run starts (checked again on
        // resume).
        if want.task.agents.is_empty() {
            want.task.agents = existing.task.agents.clone();
        }
        if want.task.state.is_none() {
            want.task.state = existing.task.state.clone();
        }
        // So is what "auto" chose for P to observe (runs from before "auto" say "all").
        use crate::env::LeaderObserves;
        if want.task.leader_observes == LeaderObserves::Auto
            && matches!(
                existing.task.leader_observes,
                LeaderObserves::All | LeaderObserves::State
            )
        {
            want.task.leader_observes = existing.task.leader_observes;
        }
        if existing != want {
            return Err(RunError::NotEmpty {
                dir: run.out.display().to_string(),
                found: "a run with a different config".into(),
            });
        }
        if existing.episodes == run.config.episodes
            && crate::train::run::is_complete(&run.out, run.config.episodes, run.config.steps)
        {
            return Ok(Outcome::Done(Start::Complete));
        }
        if stopped() {
            return Ok(Outcome::Stopped(None));
        }
        let (r, _) = Run::resume_with(&run.out, Some(run.config.episodes), source)?;
        let done = r.trainer().episode();
        if r.is_done() {
            return Ok(Outcome::Done(Start::Complete));
        }
        (
            r,
            if done == 0 {
                Start::Fresh
            } else {
                Start::Resumed(done)
            },
        )
    } else {
        if stopped() {
            return Ok(Outcome::Stopped(None));
        }
        (
            Run::create_with(&run.out, run.config.clone(), false, source)?,
            Start::Fresh,
        )
    };
    while !r.is_done() {
        if stopped() {
            let path = r.checkpoint()?;
            return Ok(Outcome::Stopped(Some((r.trainer().episode(), path))));
        }
        let rec = r.train_episode()?;
        on_episode(&rec);
    }
    Ok(Outcome::Done(start))
}

/// Executes every run of `sweep` on `jobs` threads (one run per thread at a time; each run
/// is single-threaded, so results do not depend on `jobs`). Returns each run's outcome in
/// index order. `on_episode(run index, record)` is called from the worker threads. Raising
/// `stop` checkpoints the running runs and starts no other ([`run_one_with`]). Every run's
/// task is built by `source`.
pub fn execute(
    sweep: &Sweep,
    source: &EnvSource,
    jobs: usize,
    stop: &AtomicBool,
    on_episode: &(dyn Fn(usize, &EpisodeRecord) + Sync),
) -> Vec<Result<Outcome, RunError>> {
    parallel_map(sweep.runs.len(), jobs, |i| {
        run_one_with(&sweep.runs[i], source.clone(), stop, |rec| {
            on_episode(i, rec)
        })
    })
}

/// `f(0), f(1), ..., f(n - 1)` computed on `jobs` threads, each taking the next index when it
/// is free; the results come back in index order, so they do not depend on `jobs`.
pub fn parallel_map<T: Send>(n: usize, jobs: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(n.max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= n {
                        break;
                    }
                    let value = f(i);
                    results
                        .lock()
                        .expect("no worker panics while holding the lock")[i] = Some(value);
                }
            });
        }
    });
    results
        .into_inner()
        .expect("workers finished")
        .into_iter()
        .map(|r| r.expect("every index was computed"))
        .collect()
}
