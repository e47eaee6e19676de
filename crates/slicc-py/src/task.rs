//! A Python environment (a PettingZoo env behind `slicc.tasks.Adapter`) as a
//! [`MultiAgentEnv`] the Rust trainer drives: the GIL is taken only for the environment's
//! `reset` and `step`, and released again while the learner acts and learns.
//!
//! The adapter (Python) flattens the observations of every agent, in a fixed order, into one
//! float32 array, so a step crosses into Python once and copies one buffer back.

use std::collections::HashSet;
use std::sync::Mutex;

use numpy::{PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use slicc::ConfigError;
use slicc::env::{
    AgentSpec, EnvError, EnvFactory, MultiAgentEnv, Outcome, StateSpec, StepStatus, TaskArgs,
};

/// Agent names live as long as the process: [`AgentSpec::name`] is `&'static str`. Each
/// distinct name is leaked once, however many environments use it.
fn intern(name: &str) -> &'static str {
    static NAMES: Mutex<Option<HashSet<&'static str>>> = Mutex::new(None);
    let mut names = NAMES.lock().unwrap_or_else(|p| p.into_inner());
    let set = names.get_or_insert_with(HashSet::new);
    if let Some(known) = set.get(name) {
        return known;
    }
    let leaked: &'static str = Box::leak(name.to_owned().into_boxed_str());
    set.insert(leaked);
    leaked
}

/// A Python environment, stepped through its adapter.
pub struct PythonTask {
    adapter: Py<PyAny>,
    /// The adapter's bound `step`, looked up once.
    step: Py<PyAny>,
    agents: Vec<AgentSpec>,
    /// Where each agent's values start in the flat observation.
    offsets: Vec<usize>,
    obs: Vec<f32>,
    actions: Vec<i64>,
    success: Option<bool>,
    /// A failure of `reset` (which cannot return one), reported by the next step.
    failed: Option<String>,
    /// The environment's global state (`state_space`), where it has one.
    state: Option<StateSpec>,
}

impl PythonTask {
    /// The task behind `adapter` (a `slicc.tasks.Adapter`): reads its agents' specs.
    pub fn new(py: Python<'_>, adapter: Py<PyAny>) -> Result<Self, ConfigError> {
        let fail = |e: PyErr| ConfigError::Inconsistent {
            field: "env".into(),
            reason: format!("the Python environment's adapter failed: {e}"),
        };
        let specs: Vec<(String, usize, usize, Vec<f32>)> = adapter
            .call_method0(py, "specs")
            .and_then(|s| s.extract(py))
            .map_err(fail)?;
        let mut agents = Vec::with_capacity(specs.len());
        let mut offsets = Vec::with_capacity(specs.len());
        let mut at = 0;
        for (name, size, actions, scale) in specs {
            offsets.push(at);
            at += size;
            agents.push(AgentSpec {
                name: intern(&name),
                observation_size: size,
                action_count: actions,
                observation_scale: scale,
            });
        }
        let n = agents.len();
        let step = adapter.getattr(py, "step").map_err(fail)?;
        let state: Option<(usize, Vec<f32>)> = adapter
            .call_method0(py, "state_spec")
            .and_then(|s| s.extract(py))
            .map_err(fail)?;
        Ok(Self {
            adapter,
            step,
            agents,
            offsets,
            obs: vec![0.0; at],
            actions: vec![0; n],
            success: None,
            failed: None,
            state: state.map(|(size, scale)| StateSpec { size, scale }),
        })
    }

    /// Copies a flat float32 observation into `self.obs`.
    fn take_obs(&mut self, flat: &Bound<'_, PyAny>) -> PyResult<()> {
        let array: PyReadonlyArray1<'_, f32> = flat.extract()?;
        let values = array.as_slice()?;
        if values.len() != self.obs.len() {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "the adapter returned {} observed values, the agents have {}",
                values.len(),
                self.obs.len()
            )));
        }
        if array.len() > 0 {
            self.obs.copy_from_slice(values);
        }
        Ok(())
    }
}

fn task_error(e: impl std::fmt::Display) -> EnvError {
    EnvError::Task {
        message: e.to_string(),
    }
}

impl MultiAgentEnv for PythonTask {
    fn agents(&self) -> &[AgentSpec] {
        &self.agents
    }

    fn reset(&mut self, seed: Option<u64>) {
        self.success = None;
        self.failed = Python::attach(|py| -> PyResult<()> {
            let flat = self.adapter.call_method1(py, "reset", (seed,))?;
            self.take_obs(flat.bind(py))
        })
        .err()
        .map(|e| format!("reset: {e}"));
    }

    fn observe(&self, agent: usize, out: &mut [f32]) {
        let at = self.offsets[agent];
        out.copy_from_slice(&self.obs[at..at + out.len()]);
    }

    fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
        if let Some(why) = self.failed.take() {
            return Err(task_error(why));
        }
        let n = self.agents.len();
        if actions.len() != n {
            return Err(EnvError::WrongArity {
                expected: n,
                got: actions.len(),
            });
        }
        for (k, (&a, spec)) in actions.iter().zip(&self.agents).enumerate() {
            if a >= spec.action_count {
                return Err(EnvError::InvalidAction {
                    agent: k,
                    action: a,
                    count: spec.action_count,
                });
            }
            self.actions[k] = a as i64;
        }
        let (status, success) = Python::attach(|py| -> PyResult<(StepStatus, Option<bool>)> {
            let actions = pyo3::types::PyTuple::new(py, &self.actions)?;
            let result = self.step.call1(py, (actions,))?;
            let (flat, paid, terminated, truncated, success): (
                Bound<'_, PyAny>,
                Vec<f64>,
                bool,
                bool,
                Option<bool>,
            ) = result.bind(py).extract()?;
            self.take_obs(&flat)?;
            if paid.len() != n {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "the adapter returned {} rewards for {n} agents",
                    paid.len()
                )));
            }
            rewards[..n].copy_from_slice(&paid);
            Ok((
                StepStatus {
                    terminated,
                    truncated: truncated && !terminated,
                },
                success,
            ))
        })
        .map_err(|e| task_error(format!("step: {e}")))?;
        if status.done() {
            self.success = success;
        }
        Ok(status)
    }

    fn outcome(&self) -> Outcome {
        Outcome {
            success: self.success,
            conditions: None,
        }
    }

    fn state_spec(&self) -> Option<&StateSpec> {
        self.state.as_ref()
    }

    fn state(&self, out: &mut [f32]) -> Result<(), EnvError> {
        Python::attach(|py| -> PyResult<()> {
            let value = self.adapter.call_method0(py, "state")?;
            let array: PyReadonlyArray1<'_, f32> = value.bind(py).extract()?;
            let values = array.as_slice()?;
            if values.len() != out.len() {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "the adapter returned {} state values, the state holds {}",
                    values.len(),
                    out.len()
                )));
            }
            out.copy_from_slice(values);
            Ok(())
        })
        .map_err(|e| task_error(format!("state: {e}")))
    }
}

/// Builds a [`PythonTask`] per call from a Python callable `make(seed) -> Adapter`.
pub struct PythonFactory {
    /// The callable.
    pub make: Py<PyAny>,
}

impl EnvFactory for PythonFactory {
    /// The adapter `make(seed)` returns, given the observation and state scales the run
    /// recorded where `slicc.train` estimated them (`task.args.observation_scales`,
    /// `task.args.state_scale`), so every environment of a run, resumed, evaluated or swept,
    /// has the scales it trained with.
    fn build(&self, args: &TaskArgs, seed: u64) -> Result<Box<dyn MultiAgentEnv>, ConfigError> {
        Python::attach(|py| {
            let adapter = self
                .make
                .call1(py, (seed,))
                .map_err(|e| ConfigError::Inconsistent {
                    field: "env".into(),
                    reason: format!("building the Python environment failed: {e}"),
                })?;
            for (key, method) in [
                ("observation_scales", "use_recorded_scales"),
                ("state_scale", "use_recorded_state_scale"),
            ] {
                let Some(scales) = args.get(key) else {
                    continue;
                };
                let field = |reason: String| ConfigError::Inconsistent {
                    field: format!("task.args.{key}"),
                    reason,
                };
                let json = serde_json::to_string(scales).map_err(|e| field(e.to_string()))?;
                py.import("json")
                    .and_then(|m| m.call_method1("loads", (json,)))
                    .and_then(|v| adapter.call_method1(py, method, (v,)))
                    .map_err(|e| field(e.to_string()))?;
            }
            Ok(Box::new(PythonTask::new(py, adapter)?) as Box<dyn MultiAgentEnv>)
        })
    }
}

/// The crossing's cost, for `python -m slicc.bench --env`: `steps` steps of the Python
/// environment `make(seed)` builds, driven from Rust as the trainer drives it (the GIL
/// released between steps) with uniformly random joint actions, a reset (seeded from
/// `seed` and the episode) at the end of each episode. Returns `(steps, seconds)`.
#[pyfunction]
#[pyo3(signature = (make, steps, seed=0))]
pub fn task_random_steps(
    py: Python<'_>,
    make: Py<PyAny>,
    steps: usize,
    seed: u64,
) -> PyResult<(usize, f64)> {
    let factory = PythonFactory { make };
    let mut task = factory
        .build(&TaskArgs::new(), seed)
        .map_err(crate::config_error)?;
    py.detach(|| {
        let counts: Vec<usize> = task.agents().iter().map(|a| a.action_count).collect();
        let mut obs: Vec<Vec<f32>> = task
            .agents()
            .iter()
            .map(|a| vec![0.0; a.observation_size])
            .collect();
        let mut rng = slicc::rng::stream(seed, slicc::rng::Stream::Exploration);
        let (mut actions, mut rewards) = (vec![0usize; counts.len()], vec![0.0f64; counts.len()]);
        let start = std::time::Instant::now();
        let mut episode = 0;
        task.reset(Some(slicc::rng::episode_seed(seed, episode)));
        for _ in 0..steps {
            for (a, &n) in actions.iter_mut().zip(&counts) {
                *a = slicc::rng::index(&mut rng, n);
            }
            let status = task
                .step(&actions, &mut rewards)
                .map_err(crate::slicc_error)?;
            for (k, o) in obs.iter_mut().enumerate() {
                task.observe(k, o);
            }
            if status.done() {
                episode += 1;
                task.reset(Some(slicc::rng::episode_seed(seed, episode)));
            }
        }
        Ok((steps, start.elapsed().as_secs_f64()))
    })
}
