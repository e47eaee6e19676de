//! A trained run's greedy policy: `slicc.load_run` wraps it.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::{PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use slicc::env::task::agent_names;
use slicc::learn::Learner;
use slicc::train::RunConfig;
use slicc::train::run::{load_trained, trained_episodes};

use crate::{config_error, slicc_error};

/// The policy of a trained run directory (`weights.safetensors`, the weights `slicc eval`
/// and `slicc inspect` use), acting greedily.
#[pyclass(module = "slicc._core")]
pub struct Policy {
    // A Mutex only to make the class `Sync` as pyo3 requires: every method holds `&mut self`.
    learner: Mutex<Box<dyn Learner>>,
    config: RunConfig,
    dir: PathBuf,
    episodes: usize,
}

impl Policy {
    fn learner(&mut self) -> &mut Box<dyn Learner> {
        self.learner.get_mut().unwrap_or_else(|p| p.into_inner())
    }

    /// The rows of one batch: every agent's observations, checked against its size and
    /// copied with each heading wrapped to `(-π, π]` as the task observes it (as `slicc
    /// inspect --obs` does), one flat `batch x size` vector per agent.
    fn rows(&self, obs: &[PyReadonlyArray2<'_, f32>]) -> PyResult<(usize, Vec<Vec<f32>>)> {
        let specs = self.config.agents();
        let agents: Vec<&str> = specs.iter().map(|s| s.name).collect();
        if obs.len() != agents.len() {
            return Err(config_error(format!(
                "this {} policy takes {} observation arrays (of {}), got {}",
                self.config.learner.name(),
                agents.len(),
                agents.join(", "),
                obs.len()
            )));
        }
        let batch = obs[0].shape()[0];
        let transport = self.config.task.is_transport();
        let mut flat = Vec::with_capacity(obs.len());
        for (k, (o, spec)) in obs.iter().zip(&specs).enumerate() {
            let shape = o.shape();
            if shape[1] != spec.observation_size || shape[0] != batch {
                return Err(config_error(format!(
                    "observation {k} ({}) has shape {shape:?}: expected ({batch}, {})",
                    agents[k], spec.observation_size
                )));
            }
            let values = o.as_array();
            let mut rows = Vec::with_capacity(batch * spec.observation_size);
            for (i, &v) in values.iter().enumerate() {
                if !v.is_finite() {
                    return Err(config_error(format!(
                        "observation {k} ({}), row {}, value {}: {v} is not finite",
                        agents[k],
                        i / spec.observation_size,
                        i % spec.observation_size,
                    )));
                }
                // The transport task observes headings wrapped; a user's task as it is.
                rows.push(if transport && i % 4 == 2 {
                    slicc::env::dynamics::wrap_angle(v as f64) as f32
                } else {
                    v
                });
            }
            flat.push(rows);
        }
        Ok((batch, flat))
    }
}

/// Row `r` of a batch: each agent's observation in it (`flat` as [`Policy::rows`] returns it).
fn row(flat: &[Vec<f32>], batch: usize, r: usize) -> Vec<&[f32]> {
    flat.iter()
        .map(|o| {
            let size = o.len() / batch;
            &o[r * size..(r + 1) * size]
        })
        .collect()
}

#[pymethods]
impl Policy {
    /// Loads the run in `run_dir` (its config.toml and weights.safetensors).
    #[new]
    fn new(run_dir: PathBuf) -> PyResult<Self> {
        let (config, mut learner) = load_trained(&run_dir).map_err(slicc_error)?;
        let episodes = trained_episodes(&run_dir, &config).map_err(slicc_error)?;
        learner.act_with_policy(true);
        Ok(Self {
            learner: Mutex::new(learner),
            config,
            dir: run_dir,
            episodes,
        })
    }

    /// The learner's name (`slicc`, `centralized`, ...).
    #[getter]
    fn learner_name(&self) -> &'static str {
        self.config.learner.name()
    }

    /// The agents' names, P's first (a user's task: its own names).
    #[getter]
    fn agents(&self) -> Vec<String> {
        if self.config.task.is_transport() {
            let names = agent_names(self.config.env.followers);
            return names.iter().map(|n| (*n).to_owned()).collect();
        }
        self.config
            .task
            .agents
            .iter()
            .map(|a| a.name.clone())
            .collect()
    }

    /// A user's task's agents as the run recorded them, P's first: `(name, role,
    /// observation size of the learner's view, actions)`; empty for the transport task.
    #[getter]
    fn task_agents(&self) -> Vec<(String, String, usize, usize)> {
        let agents = &self.config.task.agents;
        agents
            .iter()
            .map(|a| {
                (
                    a.name.clone(),
                    a.role.clone(),
                    a.observation_size,
                    a.action_count,
                )
            })
            .collect()
    }

    /// Whether P sees every agent's observation after its own (a user's task's
    /// `task.leader_observes = "all"`; the transport task's P always does).
    #[getter]
    fn leader_sees_all(&self) -> bool {
        self.config.task.leader_observes.definite() == slicc::env::LeaderObserves::All
    }

    /// The actions' names, by index (a user's task: the indices).
    #[getter]
    fn action_names(&self) -> Vec<String> {
        if !self.config.task.is_transport() {
            let most = self.config.task.agents.iter().map(|a| a.action_count).max();
            return (0..most.unwrap_or(0)).map(|k| k.to_string()).collect();
        }
        let a = self.config.env.actions;
        (0..a.count()).map(|k| a.name(k)).collect()
    }

    /// The training episodes behind the weights.
    #[getter]
    fn episodes(&self) -> usize {
        self.episodes
    }

    /// The run directory.
    #[getter]
    fn run_dir(&self) -> PathBuf {
        self.dir.clone()
    }

    /// The run's config as TOML.
    #[getter]
    fn config_toml(&self) -> String {
        self.config.to_toml()
    }

    /// The greedy joint action for each row of a batch: `obs` holds one `(batch, size)`
    /// float32 array per agent; returns a `(batch, agents)` int64 array.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: Vec<PyReadonlyArray2<'py, f32>>,
    ) -> PyResult<Bound<'py, PyArray2<i64>>> {
        let (batch, flat) = self.rows(&obs)?;
        let mut joint = vec![0usize; flat.len()];
        let learner = self.learner();
        let mut out = Vec::with_capacity(batch);
        for r in 0..batch {
            learner
                .act(&row(&flat, batch, r), 0.0, &mut joint)
                .map_err(slicc_error)?;
            out.push(joint.iter().map(|&a| a as i64).collect::<Vec<_>>());
        }
        PyArray2::from_vec2(py, &out).map_err(slicc_error)
    }

    /// The greedy decision behind each row's joint action as JSON text, keyed as `slicc
    /// inspect --json` prints it (`slicc.load_run(...).decide` turns it into numpy arrays).
    fn decide_json(&mut self, obs: Vec<PyReadonlyArray2<'_, f32>>) -> PyResult<Vec<String>> {
        let (batch, flat) = self.rows(&obs)?;
        let transport = self.config.task.is_transport();
        let agents: Vec<&str> = if transport {
            agent_names(self.config.env.followers).to_vec()
        } else {
            let roles = self.config.task.agents.iter();
            roles.map(|a| a.role.as_str()).collect()
        };
        let actions = self.config.env.actions;
        let names = self.action_names();
        let learner = self.learner.get_mut().unwrap_or_else(|p| p.into_inner());
        (0..batch)
            .map(|r| {
                let decision = learner
                    .explain(&row(&flat, batch, r))
                    .map_err(slicc_error)?;
                let v = if transport {
                    decision.to_json(&agents, &actions)
                } else {
                    decision.to_json_named(&agents, names.clone())
                };
                Ok(v.to_string())
            })
            .collect()
    }

    /// Writes each policy network as an ONNX model `{network}.onnx` into `dir`
    /// (`slicc export --onnx`); returns the files written.
    fn to_onnx(&self, dir: PathBuf) -> PyResult<Vec<PathBuf>> {
        let learner = self.learner.lock().unwrap_or_else(|p| p.into_inner());
        slicc::onnx::export(&self.config, learner.as_ref(), &dir).map_err(slicc_error)
    }
}
