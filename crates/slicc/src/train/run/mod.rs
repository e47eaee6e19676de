//! Writing a training run: the folder's lock, a new run or a resumed one, its CSV rows,
//! TensorBoard scalars, checkpoints and weights, each written atomically. What the folder
//! holds and the readers every front end uses (CLI, ROS, Python) are in [`folder`].
//!
//! Every file a later step depends on is written atomically; `metrics.csv` is synced before a
//! checkpoint that counts its rows, so a run killed at any point resumes from its last
//! checkpoint as if it had never stopped.

use std::path::{Path, PathBuf};
use std::time::Instant;

use thiserror::Error;

use super::config::{ConfigFileError, RunConfig};
use super::csv_table::CsvTable;
use super::episode::EpisodeError;
use super::metrics::{CsvAppender, EpisodeRecord, HEADER};
use super::tensorboard::EventWriter;
use super::trainer::{EnvSource, Trainer};
use crate::checkpoint::{StateError, StateReader};
use crate::error::ConfigError;
use crate::nn::safetensors_io::WeightsError;

pub mod folder;

pub use folder::{
    EVAL_HEADER, checkpoints, files, is_complete, load_trained, logged_episodes, logged_steps,
    save_weights, trained_episodes, write_networks,
};
use folder::{TIMING_HEADER, TIMING_HEADER_BEFORE_KERNELS};

/// Seconds between flushes of the CSV files.
const FLUSH_SECONDS: f64 = 2.0;

/// A run could not be started, continued or written.
#[derive(Debug, Error)]
pub enum RunError {
    /// The config file is unusable.
    #[error(transparent)]
    Config(#[from] ConfigFileError),
    /// The config's values are unusable.
    #[error("{0}")]
    Invalid(#[from] ConfigError),
    /// The output directory already holds a run.
    #[error(
        "{dir} already holds a run ({found}): pass --resume to continue it, or --force to \
         start over (this deletes its metrics, checkpoints and weights)"
    )]
    NotEmpty {
        /// The directory.
        dir: String,
        /// What was found there.
        found: String,
    },
    /// Another process is writing this run directory.
    #[error(
        "{dir} is being written by another slicc process ({owner}): wait for it to finish, or stop it (its Ctrl-C checkpoints) and then --resume"
    )]
    Locked {
        /// The run directory.
        dir: String,
        /// Who holds the lock, as it wrote itself into the lock file.
        owner: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Training failed (divergence, environment error).
    #[error("episode {episode}: {source}")]
    Episode {
        /// The 1-based episode that failed.
        episode: usize,
        /// Why.
        source: EpisodeError,
    },
    /// A periodic evaluation failed (a diverged network).
    #[error("evaluation after episode {episode}: {message}")]
    Eval {
        /// The episode after which it ran.
        episode: usize,
        /// Why.
        message: String,
    },
    /// A checkpoint could not be used.
    #[error(transparent)]
    State(#[from] StateError),
    /// `--resume --episodes N` with fewer episodes than the run already has.
    #[error(
        "{dir}: the run has {done} episodes, so --episodes {asked} would shrink it; a resume can only extend a run (give at least {done})"
    )]
    Shrink {
        /// The run directory.
        dir: String,
        /// Episodes already trained (at the checkpoint resumed from).
        done: usize,
        /// The budget asked for.
        asked: usize,
    },
    /// The run has checkpoints but none of them loads: resuming would start over and erase
    /// its metrics, so it is refused.
    #[error(
        "{dir}: no checkpoint could be used, so resuming would start the run over and erase its metrics:\n{reasons}\nto start over deliberately: slicc train --config {dir}/config.toml --out {dir} --force"
    )]
    NoUsableCheckpoint {
        /// The run directory.
        dir: String,
        /// Each checkpoint and why it was refused.
        reasons: String,
    },
    /// Weights could not be saved or loaded.
    #[error(transparent)]
    Weights(#[from] WeightsError),
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// What resuming found.
#[derive(Debug, Clone, Default)]
pub struct ResumeInfo {
    /// The checkpoint resumed from (`None`: none was usable; the run starts over).
    pub checkpoint: Option<PathBuf>,
    /// Checkpoints that were skipped, with why.
    pub skipped: Vec<(PathBuf, String)>,
    /// config.toml was missing and was written again from this checkpoint's copy.
    pub config_restored_from: Option<PathBuf>,
}

/// A run in progress, writing into its directory.
pub struct Run {
    /// Held for as long as this `Run` writes the directory.
    _lock: DirLock,
    dir: PathBuf,
    trainer: Trainer,
    metrics: CsvAppender,
    timing: CsvAppender,
    evals: CsvAppender,
    tensorboard: Option<EventWriter>,
    started: Instant,
    /// When the CSV files were last handed to the OS (they are flushed every few seconds).
    flushed: Instant,
    /// What the user should hear about the folder (a CSV file deleted and written again),
    /// until [`Run::take_notices`].
    notices: Vec<String>,
    steps_at_start: u64,
    /// Wall-clock seconds spent in earlier processes of this run (from `timing.csv`).
    wall_before: f64,
}

/// An exclusive advisory lock (`flock`) on a run directory's `.lock` file: one writer per
/// run. The operating system releases it when the process ends, however it ends, so a lock is
/// never stale; the file keeps the last owner's pid and host for the message a second writer
/// gets.
#[derive(Debug)]
struct DirLock {
    _file: std::fs::File,
}

impl DirLock {
    fn take(dir: &Path) -> Result<Self, RunError> {
        use std::io::{Read, Seek, Write};
        std::fs::create_dir_all(dir).map_err(io_error(dir))?;
        let path = dir.join(files::LOCK);
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .map_err(io_error(&path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut owner = String::new();
                let _ = file.read_to_string(&mut owner);
                let owner = owner.trim();
                return Err(RunError::Locked {
                    dir: dir.display().to_string(),
                    owner: if owner.is_empty() {
                        "unknown".into()
                    } else {
                        owner.into()
                    },
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io_error(&path)(e)),
        }
        let host = std::fs::read_to_string("/etc/hostname")
            .ok()
            .or_else(|| std::env::var("HOSTNAME").ok())
            .map(|h| h.trim().to_owned())
            .filter(|h| !h.is_empty())
            .unwrap_or_else(|| "an unknown host".into());
        let me = format!("pid {} on {host}\n", std::process::id());
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(me.as_bytes()))
            .map_err(io_error(&path))?;
        Ok(Self { _file: file })
    }
}

impl Run {
    /// Starts a new run in `dir` (created if needed) of a built-in task on the kinematic model.
    /// Refuses a directory that holds a run, unless `force`, which removes that run's files
    /// (and nothing else).
    pub fn create(dir: &Path, config: RunConfig, force: bool) -> Result<Self, RunError> {
        Self::create_with(dir, config, force, EnvSource::default())
    }

    /// [`Run::create`] for the task `source` builds (a user's task: its factory; the physics
    /// simulator: `EnvSource::Builtin(slicc_physics::simulators())`).
    pub fn create_with(
        dir: &Path,
        mut config: RunConfig,
        force: bool,
        source: EnvSource,
    ) -> Result<Self, RunError> {
        config.validate()?;
        // Before anything is deleted (with `force`) or written.
        source.record_agents(&mut config)?;
        super::trainer::check_memory(&config, &config.agents())?;
        let lock = DirLock::take(dir)?;
        let existing: Vec<&str> = [
            files::CONFIG,
            files::METRICS,
            files::TIMING,
            files::EVAL,
            files::TENSORBOARD,
            files::CHECKPOINTS,
            files::WEIGHTS,
        ]
        .into_iter()
        .filter(|f| dir.join(f).exists())
        .collect();
        if !existing.is_empty() {
            if !force {
                return Err(RunError::NotEmpty {
                    dir: dir.display().to_string(),
                    found: existing.join(", "),
                });
            }
            for f in existing {
                let p = dir.join(f);
                let r = if p.is_dir() {
                    std::fs::remove_dir_all(&p)
                } else {
                    std::fs::remove_file(&p)
                };
                r.map_err(io_error(&p))?;
            }
        }
        std::fs::create_dir_all(dir).map_err(io_error(dir))?;
        let cfg_path = dir.join(files::CONFIG);
        crate::fsio::write_atomic(&cfg_path, config.to_toml().as_bytes())
            .map_err(io_error(&cfg_path))?;
        let trainer = Trainer::with_source(config, source)?;
        Self::open(lock, dir, trainer, None)
    }

    /// Continues the run in `dir` from its newest valid checkpoint, falling back to older ones
    /// if the newest is damaged. `episodes` raises the episode budget. A built-in task on the
    /// kinematic model; otherwise [`Run::resume_with`].
    pub fn resume(dir: &Path, episodes: Option<usize>) -> Result<(Self, ResumeInfo), RunError> {
        Self::resume_with(dir, episodes, EnvSource::default())
    }

    /// [`Run::resume`] for the task `source` builds (a user's task: its factory, which must
    /// build the task the run recorded).
    pub fn resume_with(
        dir: &Path,
        episodes: Option<usize>,
        source: EnvSource,
    ) -> Result<(Self, ResumeInfo), RunError> {
        let cfg_path = dir.join(files::CONFIG);
        let restore = !cfg_path.exists();
        if restore && checkpoints(dir).is_empty() {
            return Err(RunError::Io {
                path: cfg_path.display().to_string(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "no run to resume here (start one with `slicc train --config FILE --out DIR`)",
                ),
            });
        }
        let lock = DirLock::take(dir)?;
        let restored_from = if restore {
            Some(restore_config(dir, &cfg_path)?)
        } else {
            None
        };
        let mut config = RunConfig::load_run(&cfg_path)?;
        // A machine that cannot hold the run is said so, not mistaken for damaged checkpoints
        // (each checkpoint below is tried with a fresh trainer).
        source.record_agents(&mut config)?;
        super::trainer::check_memory(&config, &config.agents())?;
        // A new budget is checked against the checkpoint and written only once the resume is
        // sure to go ahead: a refused resume leaves config.toml as it was.
        if let Some(n) = episodes {
            config.episodes = n;
        }
        let mut info = ResumeInfo {
            config_restored_from: restored_from,
            ..ResumeInfo::default()
        };
        let resumed = newest_usable_checkpoint(dir, &config, &source, &mut info)?;
        // No checkpoint at all (killed before the first one): the run starts from episode 0.
        let trainer = match resumed {
            Some(t) => t,
            None => Trainer::with_source(config, source)?,
        };
        if let Some(n) = episodes
            && n < trainer.episode()
        {
            return Err(RunError::Shrink {
                dir: dir.display().to_string(),
                done: trainer.episode(),
                asked: n,
            });
        }
        // Damaged checkpoints are set aside (kept for inspection, no longer counted or used).
        for (path, _) in &info.skipped {
            let mut aside = path.clone().into_os_string();
            aside.push(".damaged");
            let _ = std::fs::rename(path, aside);
        }
        let keep = trainer.episode();
        let run = Self::open(lock, dir, trainer, Some(keep))?;
        // The new budget last, once the files the checkpoint covers have been checked.
        if episodes.is_some() {
            crate::fsio::write_atomic(&cfg_path, run.trainer.config().to_toml().as_bytes())
                .map_err(io_error(&cfg_path))?;
        }
        Ok((run, info))
    }

    fn open(
        lock: DirLock,
        dir: &Path,
        trainer: Trainer,
        keep_rows: Option<usize>,
    ) -> Result<Self, RunError> {
        let m = dir.join(files::METRICS);
        let metrics = CsvAppender::open(&m, HEADER, keep_rows).map_err(io_error(&m))?;
        let t = dir.join(files::TIMING);
        // Timing rows are informational: keep what exists up to the checkpoint, and continue the
        // wall clock from the last kept row, so it accumulates across resumed processes.
        let (timing_rows, wall_before) = match keep_rows {
            None => (None, 0.0),
            Some(n) => {
                add_kernels_column(&t);
                let table = CsvTable::read(&t).ok();
                let kept = table.as_ref().map_or(0, |t| t.rows.len().min(n));
                let wall = table
                    .as_ref()
                    .and_then(|t| {
                        let c = t.column("wall_seconds")?;
                        t.finite(t.rows.get(kept.checked_sub(1)?)?, c).ok()
                    })
                    .unwrap_or(0.0);
                (Some(kept), wall)
            }
        };
        let (timing, wall_before) = match CsvAppender::open(&t, TIMING_HEADER, timing_rows) {
            Ok(appender) => (appender, wall_before),
            // An unreadable timing file is started afresh, and so is its clock.
            Err(_) => (
                CsvAppender::open(&t, TIMING_HEADER, None).map_err(io_error(&t))?,
                0.0,
            ),
        };
        let e = dir.join(files::EVAL);
        // The evaluations the kept episodes made: rows of an episode up to the checkpoint's.
        // (None at episode 0: a run started again evaluates its untrained policy again.)
        let eval_rows = keep_rows.map(|n| {
            if n == 0 {
                return 0;
            }
            CsvTable::read(&e).map_or(0, |t| {
                t.rows
                    .iter()
                    .take_while(|r| r.get(0).parse::<usize>().is_ok_and(|ep| ep <= n))
                    .count()
            })
        });
        let evals = CsvAppender::open(&e, EVAL_HEADER, eval_rows).map_err(io_error(&e))?;
        // A finished run resumed has nothing to log: no empty event file.
        let tensorboard = if trainer.config().output.tensorboard && !trainer.is_done() {
            let tb = dir.join(files::TENSORBOARD);
            Some(EventWriter::create(&tb).map_err(io_error(&tb))?)
        } else {
            None
        };
        let steps_at_start = trainer.total_steps();
        Ok(Self {
            _lock: lock,
            dir: dir.to_path_buf(),
            trainer,
            metrics,
            timing,
            evals,
            tensorboard,
            started: Instant::now(),
            flushed: Instant::now(),
            notices: Vec::new(),
            steps_at_start,
            wall_before,
        })
    }

    /// The run directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The trainer.
    pub fn trainer(&self) -> &Trainer {
        &self.trainer
    }

    /// All episodes done.
    pub fn is_done(&self) -> bool {
        self.trainer.is_done()
    }

    /// Environment steps per second since this process started the run.
    pub fn steps_per_second(&self) -> f64 {
        let secs = self.started.elapsed().as_secs_f64();
        (self.trainer.total_steps() - self.steps_at_start) as f64 / secs.max(1e-9)
    }

    /// Trains one episode, logs it, and checkpoints when one is due. A diverged network stops
    /// the run before any checkpoint sees it.
    pub fn train_episode(&mut self) -> Result<EpisodeRecord, RunError> {
        let episode = self.trainer.episode() + 1;
        let steps_before = self.trainer.total_steps();
        let eval = self.trainer.config().eval.clone();
        if eval.every_steps > 0 && steps_before == 0 {
            // EPyMARL's protocol evaluates the untrained policy too.
            self.evaluate_and_log(0)?;
        }
        let rec = self
            .trainer
            .train_episode()
            .map_err(|source| RunError::Episode { episode, source })?;
        let m = self.dir.join(files::METRICS);
        self.metrics.row(&rec.csv()).map_err(io_error(&m))?;
        let wall = self.wall_before + self.started.elapsed().as_secs_f64();
        let sps = self.steps_per_second();
        let t = self.dir.join(files::TIMING);
        self.timing
            .row(&format!(
                "{},{wall:.3},{sps:.1},{}",
                rec.episode,
                crate::nn::kernel_path::selected()
            ))
            .map_err(io_error(&t))?;
        if let Some(tb) = &mut self.tensorboard {
            let step = rec.episode as i64;
            let scalars = [
                ("charts/episodic_return", rec.reward),
                ("charts/episodic_return_p", rec.reward_p),
                ("charts/episodic_return_i", rec.reward_i),
                ("charts/episodic_length", rec.length as f64),
                ("charts/success", rec.success as u8 as f64),
                ("charts/epsilon", rec.epsilon),
                ("charts/SPS", sps),
                ("losses/td_loss_p", rec.td_loss_p),
                ("losses/td_loss_i", rec.td_loss_i),
                ("losses/td_loss_c", rec.td_loss_c),
            ];
            let p = self.dir.join(files::TENSORBOARD);
            tb.scalars(step, &scalars).map_err(io_error(&p))?;
        }
        let steps_after = self.trainer.total_steps();
        let by_episode = eval.every > 0 && rec.episode % eval.every == 0;
        let by_steps = eval.every_steps > 0
            && steps_before / eval.every_steps < steps_after / eval.every_steps;
        if by_episode || by_steps {
            self.evaluate_and_log(rec.episode)?;
        }
        let every = self.trainer.config().output.checkpoint_every;
        if self.is_done() || (every > 0 && rec.episode % every == 0) {
            self.checkpoint()?;
        } else if self.flushed.elapsed().as_secs_f64() >= FLUSH_SECONDS {
            // Rows a reader can see between checkpoints (a resume still keeps only those a
            // checkpoint covers); wall-clock based, so it changes no number.
            self.flush()?;
        }
        Ok(rec)
    }

    /// A greedy evaluation after `episode` training episodes, logged to eval.csv and
    /// TensorBoard.
    fn evaluate_and_log(&mut self, episode: usize) -> Result<(), RunError> {
        let eval = self.trainer.config().eval.clone();
        let steps = self.trainer.total_steps();
        let report = self
            .trainer
            .evaluate(eval.episodes)
            .map_err(|e| RunError::Eval {
                episode,
                message: e.to_string(),
            })?;
        // Success is left empty where the task reports none, as in metrics.csv.
        let success = if report.has_success {
            report.success_ratio.to_string()
        } else {
            String::new()
        };
        let line = format!(
            "{episode},{},{success},{},{},{},{},{steps}",
            report.episodes,
            report.reward_mean,
            report.reward_ci95,
            report.length_mean,
            report.dropped
        );
        let e = self.dir.join(files::EVAL);
        self.evals.row(&line).map_err(io_error(&e))?;
        if let Some(tb) = &mut self.tensorboard {
            let p = self.dir.join(files::TENSORBOARD);
            tb.scalars(
                episode as i64,
                &[
                    ("eval/success_ratio", report.success_ratio),
                    ("eval/episodic_return", report.reward_mean),
                    ("eval/episodic_length", report.length_mean),
                ],
            )
            .map_err(io_error(&p))?;
        }
        Ok(())
    }

    /// Hands every CSV file's buffered rows to the OS, writing a file again that was deleted
    /// or replaced meanwhile (its rows are kept in the open file).
    fn flush(&mut self) -> Result<(), RunError> {
        for (appender, name) in [
            (&mut self.metrics, files::METRICS),
            (&mut self.timing, files::TIMING),
            (&mut self.evals, files::EVAL),
        ] {
            let path = self.dir.join(name);
            // Flushes, then writes the file again if it was deleted or replaced meanwhile.
            if let Some(notice) = appender.restore_if_gone().map_err(io_error(&path))? {
                self.notices.push(notice);
            }
        }
        self.flushed = Instant::now();
        Ok(())
    }

    /// What the user should hear about the run folder since the last call (a CSV file that
    /// was deleted or replaced while the run wrote it, and written again).
    pub fn take_notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices)
    }

    /// Writes `weights.safetensors` and then a checkpoint, and prunes old checkpoints. A
    /// network with a non-finite weight is refused: a checkpoint is always a usable state.
    /// (The policy weights are checked: a non-finite online weight makes them non-finite in
    /// the same update.)
    pub fn checkpoint(&mut self) -> Result<PathBuf, RunError> {
        for (name, net) in self.trainer.learner().networks() {
            if net.params().iter().any(|w| !w.is_finite()) {
                // Named by its index in the saved (logical) layout; a pad (never written by
                // training) would be a bug, and is named as one.
                let logical = net.logical_params();
                let what = match logical.iter().position(|w| !w.is_finite()) {
                    Some(i) => format!("weight {i} ({})", logical[i]),
                    None => "a storage pad between weight rows".to_owned(),
                };
                return Err(RunError::Episode {
                    episode: self.trainer.episode(),
                    source: EpisodeError::Learn(crate::learn::LearnError::Diverged {
                        network: name,
                        what,
                    }),
                });
            }
        }
        // A checkpoint counts the rows of files that must be in the folder.
        self.flush()?;
        let m = self.dir.join(files::METRICS);
        self.metrics.sync().map_err(io_error(&m))?;
        let t = self.dir.join(files::TIMING);
        self.timing.sync().map_err(io_error(&t))?;
        let e = self.dir.join(files::EVAL);
        self.evals.sync().map_err(io_error(&e))?;
        if let Some(tb) = &mut self.tensorboard {
            let _ = tb.flush();
        }
        let dir = self.dir.join(files::CHECKPOINTS);
        std::fs::create_dir_all(&dir).map_err(io_error(&dir))?;
        let path = dir.join(format!("ckpt-{:06}.safetensors", self.trainer.episode()));
        // The weights go first: a checkpoint on disk then always has its weights written, so
        // a run whose last checkpoint exists is finished in every file. A kill between the two
        // writes resumes from the checkpoint before, and retraining rewrites the same weights.
        save_weights(
            &self.dir.join(files::WEIGHTS),
            self.trainer.learner(),
            self.trainer.episode(),
        )?;
        let bytes = self.trainer.save_state().to_bytes();
        crate::fsio::write_atomic(&path, &bytes).map_err(io_error(&path))?;
        let keep = self.trainer.config().output.keep_checkpoints;
        for old in checkpoints(&self.dir).into_iter().skip(keep) {
            let _ = std::fs::remove_file(old);
        }
        Ok(path)
    }
}

/// Writes back the whole config the newest readable checkpoint of `dir` holds (every
/// checkpoint has it), so a deleted config.toml costs nothing; returns that checkpoint.
fn restore_config(dir: &Path, cfg_path: &Path) -> Result<PathBuf, RunError> {
    let found = checkpoints(dir).into_iter().find_map(|path| {
        let bytes = std::fs::read(&path).ok()?;
        let r = StateReader::from_bytes(&bytes, "").ok()?;
        Some((path, r.value::<RunConfig>("run.config").ok()?))
    });
    let Some((path, config)) = found else {
        return Err(RunError::Io {
            path: cfg_path.display().to_string(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "config.toml is missing and no checkpoint could be read to restore it: \
                 start the run again (`slicc train --config FILE --out DIR --force`)",
            ),
        });
    };
    crate::fsio::write_atomic(cfg_path, config.to_toml().as_bytes()).map_err(io_error(cfg_path))?;
    Ok(path)
}

/// A trainer restored from the newest checkpoint of `dir` that loads, trying older ones in
/// turn (each with a fresh trainer); the ones that do not load are listed in
/// `info.skipped`, the one used in `info.checkpoint`. `None` where `dir` has no checkpoint;
/// an error where it has some and none loads.
fn newest_usable_checkpoint(
    dir: &Path,
    config: &RunConfig,
    source: &EnvSource,
    info: &mut ResumeInfo,
) -> Result<Option<Trainer>, RunError> {
    for path in checkpoints(dir) {
        let attempt = std::fs::read(&path)
            .map_err(|e| e.to_string())
            .and_then(|bytes| {
                let r = StateReader::from_bytes(&bytes, &path.display().to_string())
                    .map_err(|e| e.to_string())?;
                let mut t = Trainer::with_source(config.clone(), source.clone())
                    .map_err(|e| e.to_string())?;
                t.load_state(&r).map_err(|e| e.to_string())?;
                Ok(t)
            });
        match attempt {
            Ok(t) => {
                info.checkpoint = Some(path);
                return Ok(Some(t));
            }
            Err(why) => info.skipped.push((path, why)),
        }
    }
    if info.skipped.is_empty() {
        return Ok(None);
    }
    let reasons: Vec<String> = info
        .skipped
        .iter()
        .map(|(p, why)| {
            // Messages from the checkpoint reader already start with its path.
            let shown = format!("{}: ", p.display());
            format!("  {shown}{}", why.strip_prefix(&shown).unwrap_or(why))
        })
        .collect();
    Err(RunError::NoUsableCheckpoint {
        dir: dir.display().to_string(),
        reasons: reasons.join("\n"),
    })
}

/// Gives a `timing.csv` written before it named the kernel path the `kernels` column, empty
/// in its rows, so a resumed run keeps its wall clock. Best effort: timing is informational,
/// and a file that cannot be read or rewritten is started afresh by the caller.
fn add_kernels_column(path: &Path) {
    let Ok(text) = std::fs::read_to_string(path) else {
        return;
    };
    let mut lines = text.lines();
    if lines.next() != Some(TIMING_HEADER_BEFORE_KERNELS) {
        return;
    }
    let mut out = format!("{TIMING_HEADER}\n");
    for line in lines.filter(|l| !l.trim().is_empty()) {
        out.push_str(line);
        out.push_str(",\n");
    }
    let _ = crate::fsio::write_atomic(path, out.as_bytes());
}
