//! Training and sweeps from Python, with the GIL released while Rust works.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use pyo3::prelude::*;
use slicc::experiment::report::{self, ReportConfig};
use slicc::experiment::sweep::{self, Outcome, Start, Sweep};
use slicc::train::{EnvSource, Run, RunConfig};

use crate::task::PythonFactory;
use crate::{config_error, slicc_error};

/// The resolved, validated run config of `config` (a TOML file, or None for the defaults)
/// with `overrides` (`key=value`), as TOML text.
#[pyfunction]
#[pyo3(signature = (config=None, overrides=Vec::new()))]
pub fn resolve_config(config: Option<PathBuf>, overrides: Vec<String>) -> PyResult<String> {
    RunConfig::resolve(config.as_deref(), &overrides)
        .map(|c| c.to_toml())
        .map_err(config_error)
}

/// Trains a run into `out` (as `slicc train`), or with `resume` continues the run in `out`
/// from its newest checkpoint. `progress(episode, episodes, reward, success)` is called
/// after every episode. Between episodes Python's signal handlers run: Ctrl-C (or an
/// exception from `progress`) writes a checkpoint and raises KeyboardInterrupt (or that
/// exception); `resume=True` continues the run. Returns `out`.
#[pyfunction]
#[pyo3(signature = (out, config=None, overrides=Vec::new(), resume=false, episodes=None, force=false, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    out: PathBuf,
    config: Option<PathBuf>,
    overrides: Vec<String>,
    resume: bool,
    episodes: Option<usize>,
    force: bool,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<PathBuf> {
    let mut run = if resume {
        if config.is_some() || !overrides.is_empty() || force {
            return Err(config_error(
                "resume=True continues the run in `out` as it was configured: give no config, overrides, seed or force",
            ));
        }
        py.detach(|| Run::resume_with(&out, episodes, slicc_physics::source()))
            .map_err(slicc_error)?
            .0
    } else {
        let mut overrides = overrides;
        if let Some(e) = episodes {
            overrides.push(format!("episodes={e}"));
        }
        let config = RunConfig::resolve(config.as_deref(), &overrides).map_err(config_error)?;
        py.detach(|| Run::create_with(&out, config, force, slicc_physics::source()))
            .map_err(slicc_error)?
    };
    drive(py, &mut run, &out, progress)?;
    Ok(out)
}

/// Trains `run` to its end, calling `progress(episode, episodes, reward, success)` after
/// every episode (`success` is None where the task reports none); Ctrl-C (or an exception
/// from `progress`) writes a checkpoint and raises.
fn drive(
    py: Python<'_>,
    run: &mut Run,
    out: &std::path::Path,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<()> {
    let total = run.trainer().config().episodes;
    while !run.is_done() {
        let rec = py.detach(|| run.train_episode()).map_err(slicc_error)?;
        for notice in run.take_notices() {
            eprintln!("warning: {notice}");
        }
        // A Ctrl-C while Rust trained is seen here; one during the callback is raised by it.
        let stopped = match &progress {
            Some(f) => {
                let success = rec.has_success.then_some(rec.success);
                f.call1((rec.episode, total, rec.reward, success)).err()
            }
            None => None,
        }
        .or_else(|| py.check_signals().err());
        if let Some(interrupt) = stopped {
            let path = py.detach(|| run.checkpoint()).map_err(slicc_error)?;
            eprintln!(
                "stopped after episode {}: checkpoint {}\ncontinue with: slicc.train(out={:?}, resume=True)",
                run.trainer().episode(),
                path.display(),
                out.display().to_string()
            );
            return Err(interrupt);
        }
    }
    Ok(())
}

/// Trains a Python environment's run into `out`, or with `resume` continues it: `make(seed)`
/// returns a `slicc.tasks.Adapter` of the environment; `overrides` (`key=value`) configure
/// the run, `task.name` among them; `task_args_json` is `task.args` as JSON (the factory's
/// keyword arguments, recorded in config.toml). The GIL is released while Rust trains and
/// taken for each environment step.
#[pyfunction]
#[pyo3(signature = (out, make, overrides=Vec::new(), task_args_json=String::from("{}"), resume=false, episodes=None, force=false, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn train_env(
    py: Python<'_>,
    out: PathBuf,
    make: Py<PyAny>,
    overrides: Vec<String>,
    task_args_json: String,
    resume: bool,
    episodes: Option<usize>,
    force: bool,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<PathBuf> {
    let source = EnvSource::factory(PythonFactory { make });
    let mut run = if resume {
        py.detach(|| Run::resume_with(&out, episodes, source))
            .map_err(slicc_error)?
            .0
    } else {
        let mut overrides = overrides;
        if let Some(e) = episodes {
            overrides.push(format!("episodes={e}"));
        }
        let mut config = RunConfig::resolve(None, &overrides).map_err(config_error)?;
        config.task.args = task_args(&task_args_json)?;
        py.detach(|| Run::create_with(&out, config, force, source))
            .map_err(slicc_error)?
    };
    drive(py, &mut run, &out, progress)?;
    Ok(out)
}

/// `task.args` from JSON: an object of the factory's keyword arguments (TOML holds no null).
fn task_args(json: &str) -> PyResult<slicc::env::TaskArgs> {
    let value: serde_json::Value = serde_json::from_str(json).map_err(config_error)?;
    match toml::Value::try_from(&value) {
        Ok(toml::Value::Table(t)) => Ok(t),
        Ok(_) => Err(config_error(
            "task args: expected a dict of keyword arguments",
        )),
        Err(e) => Err(config_error(format!(
            "task args {json}: {e} (TOML, which config.toml is, holds no None: leave such an argument out)"
        ))),
    }
}

/// Greedy evaluation of the run in `run_dir` on the Python environment `make(seed)` builds:
/// `episodes` episodes with ε = 0 on the evaluation stream's seeds, as JSON text (the
/// fields of `slicc.train.EvalReport`: success where the task reports it, the team's return
/// and each agent's with 95% intervals).
#[pyfunction]
pub fn evaluate_env(
    py: Python<'_>,
    run_dir: PathBuf,
    make: Py<PyAny>,
    episodes: usize,
) -> PyResult<String> {
    let source = EnvSource::factory(PythonFactory { make });
    py.detach(|| -> Result<String, String> {
        let (config, mut learner) =
            slicc::train::run::load_trained(&run_dir).map_err(|e| e.to_string())?;
        let trained =
            slicc::train::run::trained_episodes(&run_dir, &config).map_err(|e| e.to_string())?;
        let report =
            slicc::train::evaluate_task(&config, &source, learner.as_mut(), episodes, trained)
                .map_err(|e| e.to_string())?;
        serde_json::to_string(&report).map_err(|e| e.to_string())
    })
    .map_err(slicc_error)
}

/// The runs of a sweep file: `(index, config name, seed, out)` each, as `slicc sweep list`.
#[pyfunction]
pub fn sweep_runs(sweep: PathBuf) -> PyResult<Vec<(usize, String, u64, PathBuf)>> {
    let s = Sweep::load(&sweep).map_err(config_error)?;
    Ok(s.runs
        .iter()
        .map(|r| (r.index, r.name.clone(), r.config.seed, r.out.clone()))
        .collect())
}

/// Runs (or resumes from its checkpoint, or skips when complete) run `index` of a sweep, as
/// `slicc sweep run SWEEP --index I`, with the GIL released. Returns what happened: `done`,
/// `resumed from episode N, done` or `already complete`.
#[pyfunction]
pub fn sweep_run(py: Python<'_>, sweep: PathBuf, index: usize) -> PyResult<String> {
    let s = Sweep::load(&sweep).map_err(config_error)?;
    let run = s
        .get(index)
        .map_err(|e| config_error(format!("{}: {e}", sweep.display())))?;
    let source = python_source(py, &run.config.task.args)?;
    let stop = AtomicBool::new(false);
    let outcome = py
        .detach(|| sweep::run_one_with(run, source, &stop, |_| {}))
        .map_err(slicc_error)?;
    Ok(match outcome {
        Outcome::Done(Start::Fresh) => "done".to_owned(),
        Outcome::Done(Start::Resumed(e)) => format!("resumed from episode {e}, done"),
        Outcome::Done(Start::Complete) => "already complete".to_owned(),
        Outcome::Stopped(_) => "stopped".to_owned(),
    })
}

/// Whether the run in `run_dir` is complete: its newest checkpoint verifies and was written
/// after its last episode or at its step budget.
#[pyfunction]
pub fn run_complete(run_dir: PathBuf) -> PyResult<bool> {
    let config = RunConfig::load_run(&run_dir.join(slicc::train::run::files::CONFIG))
        .map_err(config_error)?;
    Ok(slicc::train::run::is_complete(
        &run_dir,
        config.episodes,
        config.steps,
    ))
}

/// The source of a run's task: the Python environment its `task.args.factory` names
/// (`package.module:function`, called with `task.args.kwargs`, as `slicc.train(env=...)`
/// recorded it), else the built-in task its `task.name` names.
fn python_source(py: Python<'_>, args: &slicc::env::TaskArgs) -> PyResult<EnvSource> {
    let Some(factory) = args.get("factory") else {
        return Ok(slicc_physics::source());
    };
    let factory = factory.as_str().ok_or_else(|| {
        config_error("task.args.factory: expected a string \"package.module:function\"")
    })?;
    let kwargs = match args.get("kwargs") {
        Some(v) => serde_json::to_string(v).map_err(config_error)?,
        None => "{}".to_owned(),
    };
    let success_key = args
        .get("success_key")
        .and_then(|v| v.as_str())
        .unwrap_or("success");
    let tasks = py.import("slicc.tasks")?;
    let kwargs = py.import("json")?.call_method1("loads", (kwargs,))?;
    let resolved = tasks.call_method1("resolve", (factory, kwargs))?;
    let make = tasks.call_method1("make_adapter_factory", (resolved.get_item(0)?, success_key))?;
    Ok(EnvSource::factory(PythonFactory {
        make: make.unbind(),
    }))
}

/// Writes `report.md` for the run directories under `runs` into `out` (the tables and
/// verdicts of `slicc report`, without its figures: run `slicc report` for those). Returns
/// the report's path.
#[pyfunction]
#[pyo3(name = "report", signature = (runs, out, window=100, resamples=1000))]
pub fn write_report(
    py: Python<'_>,
    runs: Vec<PathBuf>,
    out: PathBuf,
    window: usize,
    resamples: usize,
) -> PyResult<PathBuf> {
    py.detach(|| -> Result<PathBuf, String> {
        let cfg = ReportConfig { window, resamples };
        let summary = report::summarize_runs(&runs, cfg, &slicc_physics::simulators())?;
        for w in &summary.warnings {
            eprintln!("warning: {w}");
        }
        let md = report::markdown(
            &summary.groups,
            &summary.verdicts,
            cfg,
            summary.reference.as_ref(),
            &[],
        );
        std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
        let path = out.join("report.md");
        slicc::fsio::write_atomic(&path, md.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(path)
    })
    .map_err(slicc_error)
}

/// Every learner, as the registry lists them: `(name, takes teams, learns the team reward,
/// summary, trains on the task's state, P observes the state by default)`, so Python asks
/// rather than keeps its own list.
#[pyfunction]
pub fn learners() -> Vec<(&'static str, bool, bool, &'static str, bool, bool)> {
    slicc::learn::LEARNERS
        .iter()
        .map(|l| {
            (
                l.kind.name(),
                l.supports_followers,
                l.learns_team_reward,
                l.summary,
                l.trains_on_state,
                l.observes_state,
            )
        })
        .collect()
}
