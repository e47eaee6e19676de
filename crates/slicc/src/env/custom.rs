//! A task of the user's own: the run config's `[task]` section, and the factory a program
//! hands the trainer to build it. The built-in transport task needs neither (its settings are
//! `[env]`); any other [`MultiAgentEnv`] is trained, checkpointed, resumed, evaluated,
//! inspected and exported the same way once a factory builds it
//! (`crates/slicc/examples/custom_task.rs`).

use serde::{Deserialize, Serialize};

use super::api::{AgentSpec, MultiAgentEnv, StateSpec};
use super::formation::MAX_ROBOTS;
use crate::error::ConfigError;

/// A user's task's arguments (`task.args`): a TOML table, as written in the config or set
/// with `--set task.args.NAME=VALUE`.
pub type TaskArgs = toml::Table;

/// The name of the built-in transport task in `task.name`.
pub const TRANSPORT: &str = "transport";

/// What the leader P observes of a user's task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeaderObserves {
    /// The default, chosen when the run starts ([`LeaderObserves::resolve`]): `State` for a
    /// learner that acts on the global state (the centralized learner) where the task has
    /// one, else `All`. The run's `config.toml` records the choice.
    #[default]
    Auto,
    /// Its own observation followed by each follower's, in the followers' order: as in the
    /// paper, where P sees both robots.
    All,
    /// Its own observation only.
    Own,
    /// The task's global state (`MultiAgentEnv::state`), for a task that has one.
    State,
}

impl LeaderObserves {
    /// `Auto` made definite for `learner` on a task with (`has_state`) or without a global
    /// state; the other choices are kept as given.
    pub fn resolve(self, learner: crate::learn::LearnerKind, has_state: bool) -> Self {
        match self {
            Self::Auto if has_state && learner.observes_state() => Self::State,
            Self::Auto => Self::All,
            chosen => chosen,
        }
    }

    /// What P observes where no run resolved the choice: `Auto` read as `All` (a transport
    /// run's config, whose P sees both robots, or a config not yet recorded).
    pub fn definite(self) -> Self {
        match self {
            Self::Auto => Self::All,
            chosen => chosen,
        }
    }
}

/// Which reward each agent of a user's task learns from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskReward {
    /// Each agent its own reward, as the task pays it (the default).
    #[default]
    Own,
    /// Every agent the team reward `r^g`, the sum of all agents' rewards of the step (as
    /// EPyMARL's common reward): what the centralized, VDN and QMIX learners learn.
    Team,
}

/// One agent of a user's task as the run recorded it, so that a run can be inspected and
/// exported without the program that built its task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedAgent {
    /// The agent's name in the task.
    pub name: String,
    /// Its role: `P`, or `I` (`I1`, `I2`, ..) for a follower.
    pub role: String,
    /// Length of the observation the learner gets (for P, with the followers' if it sees
    /// them).
    pub observation_size: usize,
    /// Number of discrete actions.
    pub action_count: usize,
    /// A typical magnitude of each observed value (`learn.scale_inputs`).
    pub observation_scale: Vec<f32>,
}

/// The `[task]` section of a run config: which task a run trains and how its agents map to
/// the leader and the followers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskConfig {
    /// `"transport"`, the built-in task (its settings are `[env]`), or the name of a task a
    /// program's factory builds (passed to `Trainer::with_factory` and `Run::create_with`).
    pub name: String,
    /// Which agent of a user's task is the leader P (its name); empty: the first agent.
    pub leader: String,
    /// What P observes of a user's task: `"all"` (its own observation, then each
    /// follower's) or `"own"`.
    pub leader_observes: LeaderObserves,
    /// Which reward each agent of a user's task learns: `"own"` or `"team"` (the sum).
    pub reward: TaskReward,
    /// The longest episode of a task other than transport: an episode still running after
    /// this many steps is truncated there (a time limit, so its last state is bootstrapped).
    /// A task that never ends its episodes would otherwise train forever. The transport
    /// task's limit is `env.episode.max_steps`.
    pub max_steps: usize,
    /// Arguments for the user's factory, as it defines them.
    pub args: TaskArgs,
    /// The agents as the learner sees them, leader first; written when the run starts (leave
    /// it out of a config you write: it is checked against the task on resume).
    pub agents: Vec<RecordedAgent>,
    /// The task's global state (`MultiAgentEnv::state_spec`), where it has one: recorded
    /// with the agents (`[task.state]`), so QMIX's mixer is rebuilt in its shape on resume.
    pub state: Option<StateSpec>,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            name: TRANSPORT.to_owned(),
            leader: String::new(),
            leader_observes: LeaderObserves::Auto,
            reward: TaskReward::Own,
            max_steps: DEFAULT_TASK_MAX_STEPS,
            args: TaskArgs::new(),
            agents: Vec::new(),
            state: None,
        }
    }
}

/// `task.max_steps` by default: far beyond the benchmarks' episodes (MPE 25, LBF 50).
pub const DEFAULT_TASK_MAX_STEPS: usize = 10_000;

impl TaskConfig {
    /// Whether this is the built-in transport task.
    pub fn is_transport(&self) -> bool {
        self.name == TRANSPORT
    }

    /// Checks the fields that need no task to check.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.name.trim().is_empty() {
            return Err(ConfigError::Inconsistent {
                field: "task.name".into(),
                reason: "is empty: use \"transport\" (the built-in task) or your task's name"
                    .into(),
            });
        }
        if self.is_transport() {
            let set = [
                ("task.leader", !self.leader.is_empty()),
                (
                    "task.leader_observes",
                    !matches!(
                        self.leader_observes,
                        LeaderObserves::Auto | LeaderObserves::All
                    ),
                ),
                ("task.reward", self.reward != TaskReward::Own),
                ("task.max_steps", self.max_steps != DEFAULT_TASK_MAX_STEPS),
                ("task.args", !self.args.is_empty()),
                ("task.agents", !self.agents.is_empty()),
                ("task.state", self.state.is_some()),
            ];
            if let Some((field, _)) = set.iter().find(|(_, s)| *s) {
                return Err(ConfigError::Inconsistent {
                    field: (*field).into(),
                    reason: "applies to a task of your own; the transport task's leader is P, \
                             who sees both robots, and its settings are [env]"
                        .into(),
                });
            }
        }
        if !(1..=10_000_000).contains(&self.max_steps) {
            return Err(ConfigError::out_of_range(
                "task.max_steps",
                self.max_steps,
                "an integer in [1, 10000000]",
            ));
        }
        if !self.agents.is_empty() && !(2..=MAX_ROBOTS).contains(&self.agents.len()) {
            return Err(ConfigError::out_of_range(
                "task.agents",
                self.agents.len(),
                &format!("2..={MAX_ROBOTS} agents"),
            ));
        }
        if let Some(s) = &self.state {
            if !(1..=1_000_000).contains(&s.size) {
                return Err(ConfigError::out_of_range(
                    "task.state.size",
                    s.size,
                    "an integer in [1, 1000000]",
                ));
            }
            if s.scale.len() != s.size {
                return Err(ConfigError::Inconsistent {
                    field: "task.state.scale".into(),
                    reason: format!(
                        "holds {} values for a state of {}: one per state value",
                        s.scale.len(),
                        s.size
                    ),
                });
            }
            if let Some(bad) = s.scale.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return Err(ConfigError::out_of_range(
                    "task.state.scale",
                    bad,
                    "finite numbers > 0",
                ));
            }
        }
        Ok(())
    }

    /// The agents recorded in the config as the learners' [`AgentSpec`]s.
    pub fn recorded_specs(&self) -> Vec<AgentSpec> {
        let names = super::task::agent_names(self.agents.len().saturating_sub(1).max(1));
        self.agents
            .iter()
            .zip(names)
            .map(|(a, role)| AgentSpec {
                name: role,
                observation_size: a.observation_size,
                action_count: a.action_count,
                observation_scale: a.observation_scale.clone(),
            })
            .collect()
    }
}

/// What builds a user's task: given `task.args` of the run's config and a seed for the
/// task's randomness (the trainer's, or evaluation's own). A closure
/// `|args: &TaskArgs, seed: u64| -> Result<Box<dyn MultiAgentEnv>, ConfigError>` is one.
pub trait EnvFactory: Send + Sync {
    /// A fresh environment of the task.
    fn build(&self, args: &TaskArgs, seed: u64) -> Result<Box<dyn MultiAgentEnv>, ConfigError>;
}

impl<F> EnvFactory for F
where
    F: Fn(&TaskArgs, u64) -> Result<Box<dyn MultiAgentEnv>, ConfigError> + Send + Sync,
{
    fn build(&self, args: &TaskArgs, seed: u64) -> Result<Box<dyn MultiAgentEnv>, ConfigError> {
        self(args, seed)
    }
}
