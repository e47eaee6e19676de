//! A small multi-agent environment API in the shape of PettingZoo's parallel API: reset with an
//! optional seed, step with a joint action, per-agent observations and rewards, and termination
//! kept apart from time-limit truncation. The kinematic task, the physics simulator, the
//! matrix games and a user's own task all implement it, so learners and the trainer never know
//! which one they drive (`crates/slicc/examples/custom_task.rs` trains a task of its own).

use thiserror::Error;

use crate::checkpoint::{StateError, StateReader, StateWriter};

/// What one agent sees and can do.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSpec {
    /// Short name used in logs (`"P"`, `"I"`).
    pub name: &'static str,
    /// Length of this agent's observation vector.
    pub observation_size: usize,
    /// Number of discrete actions.
    pub action_count: usize,
    /// A typical magnitude of each observed value, in its units (for the task: 1 m for `x`
    /// and `y`, π for `θ`, `v_max` for `v`). A network with `learn.scale_inputs` divides its
    /// inputs by these, so that every input spans about one unit.
    pub observation_scale: Vec<f32>,
}

/// The environment's global state, where it has one (PettingZoo's `state()`): what QMIX's
/// mixer reads in training instead of the concatenated observations.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateSpec {
    /// Length of the state vector.
    pub size: usize,
    /// A typical magnitude of each value (`learn.scale_inputs`), as
    /// [`AgentSpec::observation_scale`].
    pub scale: Vec<f32>,
}

/// How a step ended the episode, if it did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepStatus {
    /// The episode reached a terminal state (the object was dropped): no bootstrapping.
    pub terminated: bool,
    /// The episode hit its time limit: the state is not terminal, learners still bootstrap.
    pub truncated: bool,
}

impl StepStatus {
    /// The episode is over, for either reason.
    pub fn done(self) -> bool {
        self.terminated || self.truncated
    }
}

/// A step that could not be taken.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum EnvError {
    /// An action index outside the agent's action set.
    #[error("agent {agent}: action {action} is out of range: allowed is 0..{count}")]
    InvalidAction {
        /// Agent index.
        agent: usize,
        /// The action given.
        action: usize,
        /// The agent's action count.
        count: usize,
    },
    /// The joint action has the wrong number of entries.
    #[error("a joint action needs {expected} entries, got {got}")]
    WrongArity {
        /// Number of agents.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// `step` after the episode ended, without `reset`.
    #[error("the episode is over: call reset before step")]
    EpisodeOver,
    /// A task of the user's own failed (a Python environment raised, say).
    #[error("the task failed: {message}")]
    Task {
        /// What the task said.
        message: String,
    },
}

/// How an episode ended, as far as the task can judge it: read by the trainer and by
/// evaluation on the step that ends the episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Outcome {
    /// Whether the episode succeeded, where the task defines success (`None` where it does
    /// not: `metrics.csv` then leaves the success columns empty).
    pub success: Option<bool>,
    /// The transport task's success conditions (1)-(3) of paper section V-A (the formation
    /// held, the target reached, long enough), behind `success`; `None` for other tasks.
    pub conditions: Option<[bool; 3]>,
}

/// A partially observable multi-agent environment with discrete actions.
///
/// Four methods are required (the agents, `reset`, `observe`, `step`); the rest have defaults
/// that suit a task with no notion of success, whose team return is the sum of its agents'
/// returns and whose randomness is reseeded for every episode. A task implementing
/// [`MultiAgentEnv::save_state`] and [`MultiAgentEnv::load_state`] says so with
/// [`MultiAgentEnv::continues_streams`], and its episodes are then one seeded sequence.
pub trait MultiAgentEnv: Send {
    /// The agents, in the order of joint actions, rewards and observations.
    fn agents(&self) -> &[AgentSpec];

    /// Starts an episode. `Some(seed)` reseeds the environment's randomness first (as in
    /// Gymnasium); `None` continues its streams, so a run of episodes is one seeded sequence.
    fn reset(&mut self, seed: Option<u64>);

    /// Writes agent `agent`'s current observation into `out` (length `observation_size`).
    fn observe(&self, agent: usize, out: &mut [f32]);

    /// Applies one joint action, writing each agent's reward into `rewards`.
    fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError>;

    /// The global state's shape, where the task has one; `None` (the default) where it has
    /// not, and a learner that wants a global state reads every agent's observation instead.
    fn state_spec(&self) -> Option<&StateSpec> {
        None
    }

    /// Writes the current global state into `out` (length [`StateSpec::size`]); called only
    /// where [`MultiAgentEnv::state_spec`] is `Some`, after `reset` and after every `step`,
    /// and only for a learner that trains on it. A task that cannot say (a Python
    /// environment whose `state()` raised) returns the error.
    fn state(&self, _out: &mut [f32]) -> Result<(), EnvError> {
        Ok(())
    }

    /// An error met by the last `observe` calls, returned once: a task whose observation can
    /// fail (P observing the task's `state()`, `task.leader_observes = "state"`) writes NaN
    /// and keeps the error here, and the trainer asks for it when it finds the NaN. `None` by
    /// default.
    fn observe_error(&self) -> Option<EnvError> {
        None
    }

    /// How the episode ended, once a step has ended it (success where the task has it).
    fn outcome(&self) -> Outcome {
        Outcome::default()
    }

    /// The episode's return reported for the team (`metrics.csv`'s `reward`, evaluation's
    /// mean) from each agent's summed reward: their sum by default. The transport task reports
    /// the paper's sum, or `r^g` once where every robot is paid the team reward.
    fn team_return(&self, returns: &[f64]) -> f64 {
        returns.iter().sum()
    }

    /// Called before each episode with its 0-based index among training episodes (evaluation
    /// passes the number of training episodes behind the policy): the transport task switches
    /// a configured malfunction on here. Nothing by default.
    fn begin_episode(&mut self, _episode: usize) {}

    /// Whether [`MultiAgentEnv::save_state`] and [`MultiAgentEnv::load_state`] carry the
    /// environment's randomness across a checkpoint. Then the trainer resets with `None`, so
    /// a run's episodes are one seeded sequence; otherwise (the default) it reseeds every
    /// episode from the run's seed and the episode's index, and a checkpoint at an episode's
    /// end is enough for an exact resume.
    fn continues_streams(&self) -> bool {
        false
    }

    /// Saves the state to carry across a checkpoint (taken between episodes). Nothing by
    /// default.
    fn save_state(&self, _w: &mut StateWriter) {}

    /// Restores what [`MultiAgentEnv::save_state`] saved.
    fn load_state(&mut self, _r: &StateReader) -> Result<(), StateError> {
        Ok(())
    }
}
