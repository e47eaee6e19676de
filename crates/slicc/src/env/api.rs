//! A small multi-agent environment API in the shape of PettingZoo's parallel API: reset with an
//! optional seed, step with a joint action, per-agent observations and rewards, and termination
//! kept apart from time-limit truncation. The kinematic task and the physics simulator both
//! implement it, so learners and the training driver never know which one they drive.

use thiserror::Error;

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
}

/// A partially observable multi-agent environment with discrete actions.
pub trait MultiAgentEnv {
    /// Per-step diagnostics (reward terms, distances, success).
    type Info;

    /// The agents, in the order of joint actions, rewards and observations.
    fn agents(&self) -> &[AgentSpec];

    /// Starts an episode. `Some(seed)` reseeds the environment's randomness first (as in
    /// Gymnasium); `None` continues its streams, so a run of episodes is one seeded sequence.
    fn reset(&mut self, seed: Option<u64>);

    /// Writes agent `agent`'s current observation into `out` (length `observation_size`).
    fn observe(&self, agent: usize, out: &mut [f32]);

    /// Applies one joint action, writing each agent's reward into `rewards`.
    fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError>;

    /// Diagnostics of the last step (or of the reset, before any step).
    fn info(&self) -> &Self::Info;
}
