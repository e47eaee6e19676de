//! Training and sweeps from Python, with the GIL released while Rust works.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use pyo3::prelude::*;
use slicc::experiment::report::{self, ReportConfig};
use slicc::experiment::sweep::{self, Outcome, Start, Sweep};
use slicc::train::{Run, RunConfig};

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
        py.detach(|| Run::resume(&out, episodes))
            .map_err(slicc_error)?
            .0
    } else {
        let mut overrides = overrides;
        if let Some(e) = episodes {
            overrides.push(format!("episodes={e}"));
        }
        let config = RunConfig::resolve(config.as_deref(), &overrides).map_err(config_error)?;
        py.detach(|| Run::create(&out, config, force))
            .map_err(slicc_error)?
    };
    let total = run.trainer().config().episodes;
    while !run.is_done() {
        let rec = py.detach(|| run.train_episode()).map_err(slicc_error)?;
        // A Ctrl-C while Rust trained is seen here; one during the callback is raised by it.
        let stopped = match &progress {
            Some(f) => f.call1((rec.episode, total, rec.reward, rec.success)).err(),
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
    Ok(out)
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
    let run = s.runs.get(index).ok_or_else(|| {
        config_error(format!(
            "{}: index {index} is out of range: the sweep has runs 0..{}",
            sweep.display(),
            s.runs.len()
        ))
    })?;
    let stop = AtomicBool::new(false);
    let outcome = py
        .detach(|| sweep::run_one(run, &stop, |_| {}))
        .map_err(slicc_error)?;
    Ok(match outcome {
        Outcome::Done(Start::Fresh) => "done".to_owned(),
        Outcome::Done(Start::Resumed(e)) => format!("resumed from episode {e}, done"),
        Outcome::Done(Start::Complete) => "already complete".to_owned(),
        Outcome::Stopped(_) => "stopped".to_owned(),
    })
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
        let summary = report::summarize_runs(&runs, cfg)?;
        for w in &summary.warnings {
            eprintln!("warning: {w}");
        }
        let md = report::markdown(
            &summary.groups,
            &summary.verdicts,
            cfg,
            Some(&summary.reference),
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
