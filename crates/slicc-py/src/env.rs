//! The transport task stepped from Python: `slicc.parallel_env` (PettingZoo) wraps it.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use slicc::env::TransportTask;
use slicc::env::task::{EpisodeOutcome, StepInfo, agent_names};
use slicc::train::RunConfig;

use crate::{config_error, slicc_error};

/// The cooperative-transport task of a run config: P and its followers (I for the pair), a
/// joint action of discrete actions per step, the configured reward prototype.
///
/// Built from a config file (or the defaults) with `--set`-style overrides; the same config
/// and seed give the same episodes as the Rust trainer's environment, bit for bit.
#[pyclass(module = "slicc._core")]
pub struct TransportEnv {
    // A Mutex only to make the class `Sync` as pyo3 requires: every method holds `&mut self`.
    task: Mutex<Box<dyn TransportTask>>,
    config: RunConfig,
    obs: Vec<Vec<f32>>,
    rewards: Vec<f64>,
    over: bool,
}

/// Every agent's observation, P's first.
type Observations<'py> = Vec<Bound<'py, PyArray1<f32>>>;

/// The task inside its Mutex (taken by field, so the other fields stay borrowable).
fn task_of(task: &mut Mutex<Box<dyn TransportTask>>) -> &mut Box<dyn TransportTask> {
    task.get_mut().unwrap_or_else(|p| p.into_inner())
}

impl TransportEnv {
    fn task(&mut self) -> &mut Box<dyn TransportTask> {
        task_of(&mut self.task)
    }

    /// Every agent's observation, as fresh numpy arrays.
    fn observations<'py>(&mut self, py: Python<'py>) -> Observations<'py> {
        let task = task_of(&mut self.task);
        for (k, o) in self.obs.iter_mut().enumerate() {
            task.observe(k, o);
        }
        self.obs
            .iter()
            .map(|o| PyArray1::from_slice(py, o))
            .collect()
    }
}

/// A step's diagnostics as a dict: `t`, `distance_error`, the reward terms (`r_int`,
/// `r_goal` and `r_ap` per robot), each agent's reward, and on the last step `outcome`.
fn info_dict<'py>(py: Python<'py>, info: &StepInfo, robots: usize) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", info.t)?;
    d.set_item("distance_error", info.distance_error)?;
    d.set_item("r_int", info.terms.interaction)?;
    d.set_item("r_goal", info.terms.goal[..robots].to_vec())?;
    d.set_item("r_ap", info.terms.preference[..robots].to_vec())?;
    d.set_item("rewards", info.rewards[..robots].to_vec())?;
    match &info.outcome {
        Some(o) => d.set_item("outcome", outcome_dict(py, o)?)?,
        None => d.set_item("outcome", py.None())?,
    }
    Ok(d)
}

/// The paper's three success conditions and how the episode ended (dropped, or through a
/// doorway a wall touched).
fn outcome_dict<'py>(py: Python<'py>, o: &EpisodeOutcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("success", o.success())?;
    d.set_item("kept_formation", o.kept_formation)?;
    d.set_item("reached_target", o.reached_target)?;
    d.set_item("long_enough", o.long_enough)?;
    d.set_item("terminated", o.terminated)?;
    d.set_item("dropped", o.dropped)?;
    d.set_item("touched_wall", o.touched_wall)?;
    d.set_item("length", o.length)?;
    Ok(d)
}

#[pymethods]
impl TransportEnv {
    /// `config`: a run config (TOML) or None for the paper's defaults; `overrides`:
    /// `key=value` strings as `slicc train --set` takes them; `seed`: the environment's seed
    /// (default: the config's `seed`).
    #[new]
    #[pyo3(signature = (config=None, overrides=Vec::new(), seed=None))]
    fn new(config: Option<PathBuf>, overrides: Vec<String>, seed: Option<u64>) -> PyResult<Self> {
        let config = RunConfig::resolve(config.as_deref(), &overrides).map_err(config_error)?;
        let seed = seed.unwrap_or(config.seed);
        let task = slicc_physics::simulators()
            .build(&config.env, seed)
            .map_err(config_error)?;
        let obs = task
            .agents()
            .iter()
            .map(|a| vec![0.0; a.observation_size])
            .collect();
        let rewards = vec![0.0; task.agents().len()];
        Ok(Self {
            task: Mutex::new(task),
            config,
            obs,
            rewards,
            over: true,
        })
    }

    /// The agents' names in the task's order: `["P", "I"]`, or `["P", "I1", .., "Ik"]`.
    #[getter]
    fn agents(&self) -> Vec<&'static str> {
        agent_names(self.config.env.followers).to_vec()
    }

    /// Each agent's observation length (P: 4 per robot; a follower: 4).
    #[getter]
    fn observation_sizes(&mut self) -> Vec<usize> {
        self.task()
            .agents()
            .iter()
            .map(|a| a.observation_size)
            .collect()
    }

    /// The number of discrete actions of every agent (9).
    #[getter]
    fn action_count(&self) -> usize {
        self.config.env.actions.count()
    }

    /// The actions' names, by index (`none`, `v-2`, .., `w+2`).
    #[getter]
    fn action_names(&self) -> Vec<String> {
        let a = self.config.env.actions;
        (0..a.count()).map(|k| a.name(k)).collect()
    }

    /// The time limit in steps (episodes truncate there).
    #[getter]
    fn max_steps(&self) -> usize {
        self.config.env.episode.max_steps
    }

    /// The resolved run config as TOML (what `slicc train` would write as config.toml).
    #[getter]
    fn config_toml(&self) -> String {
        self.config.to_toml()
    }

    /// Starts an episode; `seed` reseeds the environment first (as Gymnasium's `reset`),
    /// None continues its random streams. Returns every agent's observation.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<(Observations<'py>, Bound<'py, PyDict>)> {
        self.task().reset(seed);
        self.over = false;
        let robots = self.obs.len();
        let info = info_dict(py, self.task().info(), robots)?;
        Ok((self.observations(py), info))
    }

    /// Applies one joint action (one action index per agent, P's first). Returns
    /// `(observations, rewards, terminated, truncated, info)`: terminated when the object was
    /// dropped, truncated at the time limit.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: Vec<usize>,
    ) -> PyResult<(Observations<'py>, Vec<f64>, bool, bool, Bound<'py, PyDict>)> {
        if self.over {
            return Err(slicc_error(
                "the episode is over (or was never started): call reset() before step()",
            ));
        }
        let status = task_of(&mut self.task)
            .step(&actions, &mut self.rewards)
            .map_err(config_error)?;
        self.over = status.done();
        let robots = self.obs.len();
        let info = info_dict(py, self.task().info(), robots)?;
        Ok((
            self.observations(py),
            self.rewards.clone(),
            status.terminated,
            status.truncated,
            info,
        ))
    }

    /// The robots' states `[x, y, θ, v]`, one row per robot (P first), as observed before
    /// noise.
    fn robots<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<Vec<f64>> = self
            .task()
            .robots()
            .iter()
            .map(|r| vec![r.x, r.y, r.theta, r.v])
            .collect();
        PyArray2::from_vec2(py, &rows).expect("rows of four")
    }
}

/// The Rust environment's own rate, for `python -m slicc.bench`: `steps` steps of the task of
/// `config`/`overrides` with uniformly random joint actions, resetting at the end of each
/// episode, all in Rust. Returns `(steps, seconds)`.
#[pyfunction]
#[pyo3(signature = (steps, config=None, overrides=Vec::new(), seed=0))]
pub fn native_random_steps(
    py: Python<'_>,
    steps: usize,
    config: Option<PathBuf>,
    overrides: Vec<String>,
    seed: u64,
) -> PyResult<(usize, f64)> {
    let config = RunConfig::resolve(config.as_deref(), &overrides).map_err(config_error)?;
    let mut task = slicc_physics::simulators()
        .build(&config.env, seed)
        .map_err(config_error)?;
    let agents = task.agents().len();
    let n = config.env.actions.count();
    py.detach(|| {
        let mut rng = slicc::rng::stream(seed, slicc::rng::Stream::Exploration);
        let mut obs: Vec<Vec<f32>> = task
            .agents()
            .iter()
            .map(|a| vec![0.0; a.observation_size])
            .collect();
        let (mut actions, mut rewards) = (vec![0usize; agents], vec![0.0f64; agents]);
        let start = std::time::Instant::now();
        task.reset(Some(seed));
        for _ in 0..steps {
            for a in actions.iter_mut() {
                *a = slicc::rng::index(&mut rng, n);
            }
            let status = task.step(&actions, &mut rewards).map_err(slicc_error)?;
            // The observations a Python caller gets, so both loops do the same work.
            for (k, o) in obs.iter_mut().enumerate() {
                task.observe(k, o);
            }
            if status.done() {
                task.reset(None);
            }
        }
        Ok((steps, start.elapsed().as_secs_f64()))
    })
}
