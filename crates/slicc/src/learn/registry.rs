//! Every learner in one table. Configs, `learn::build`, the config checks, benchmarks and
//! experiments read it, so a new learner is a file in `learn/` (declared in `learn/mod.rs`)
//! with its `Learner` impl, its `LearnerKind` constant and an `explain` that fills a generic
//! [`Decision`](super::Decision), and one line of [`LEARNERS`]. Other code names a learner
//! only where it is about that one (the paper's claims, SLiCC's one-way messages, the
//! centralized network's loss column).

use super::config::LearnConfig;
use super::learner::{Learner, LearnerKind};
use super::{BiDqn, Centralized, Independent, NashDqn, Qmix, Slicc, Vdn};
use crate::env::{AgentSpec, StateSpec};

/// A learner's constructor: its config, the agents (leader first), the task's global state
/// if it has one, and the seed.
pub type BuildLearner = fn(&LearnConfig, &[AgentSpec], Option<&StateSpec>, u64) -> Box<dyn Learner>;

/// One learner's line of the registry.
#[derive(Debug, Clone, Copy)]
pub struct LearnerInfo {
    /// Its kind; the kind's name is what configs write (`learner = "slicc"`).
    pub kind: LearnerKind,
    /// A learner for `agents` (leader first) of a task with this global state (if any), all
    /// randomness from the seed.
    pub build: BuildLearner,
    /// Whether it takes a team of more than two robots (`env.followers > 1`); the config
    /// checks refuse a team otherwise.
    pub supports_followers: bool,
    /// Whether it learns the team's reward `r^g` (`env.reward = "global"`) rather than each
    /// robot's own; the config checks hold the reward to it.
    pub learns_team_reward: bool,
    /// Whether it trains on a task's global state (`MultiAgentEnv::state_spec`) where the
    /// task has one; the others never read it.
    pub trains_on_state: bool,
    /// Whether, by default (`task.leader_observes = "auto"`), P's view is the task's global
    /// state where the task has one: the centralized learner, one controller of the whole
    /// team, acts on it, in training and in evaluation alike.
    pub observes_state: bool,
    /// One line for a reader: what it learns and how it picks the joint action.
    pub summary: &'static str,
}

/// Every learner, in the order reports and benchmarks list them.
pub const LEARNERS: &[LearnerInfo] = &[
    LearnerInfo {
        kind: LearnerKind::Slicc,
        build: |c, a, _, s| Box::new(Slicc::new(c, a, s)),
        supports_followers: true,
        learns_team_reward: false,
        trains_on_state: false,
        observes_state: false,
        summary: "SLiCC: a Stackelberg stage game between P's joint-action table and each \
                  follower's own Q (eqs. 5-7)",
    },
    LearnerInfo {
        kind: LearnerKind::Centralized,
        build: |c, a, _, s| Box::new(Centralized::new(c, a, s)),
        supports_followers: true,
        learns_team_reward: true,
        trains_on_state: false,
        observes_state: true,
        summary: "centralized DQN over the joint action on the team reward (the paper's baseline)",
    },
    LearnerInfo {
        kind: LearnerKind::Independent,
        build: |c, a, _, s| Box::new(Independent::new(c, a, s)),
        supports_followers: true,
        learns_team_reward: false,
        trains_on_state: false,
        observes_state: false,
        summary: "independent DQN: each robot learns its own Q over its own actions",
    },
    LearnerInfo {
        kind: LearnerKind::NashDqn,
        build: |c, a, _, s| Box::new(NashDqn::new(c, a, s)),
        supports_followers: false,
        learns_team_reward: false,
        trains_on_state: false,
        observes_state: false,
        summary: "GT-RL / Nash-DQN: both robots learn joint-action payoffs; a Nash equilibrium \
                  per step",
    },
    LearnerInfo {
        kind: LearnerKind::BiDqn,
        build: |c, a, _, s| Box::new(BiDqn::new(c, a, s)),
        supports_followers: false,
        learns_team_reward: false,
        trains_on_state: false,
        observes_state: false,
        summary: "Bi-DQN: Bi-level Actor-Critic's leader-follower choice with Q-learning",
    },
    LearnerInfo {
        kind: LearnerKind::Vdn,
        build: |c, a, _, s| Box::new(Vdn::new(c, a, s)),
        supports_followers: true,
        learns_team_reward: true,
        trains_on_state: false,
        observes_state: false,
        summary: "VDN: the team value as the sum of the robots' own, on the team reward",
    },
    LearnerInfo {
        kind: LearnerKind::Qmix,
        build: |c, a, state, s| Box::new(Qmix::with_state(c, a, state, s)),
        supports_followers: true,
        learns_team_reward: true,
        trains_on_state: true,
        observes_state: false,
        summary: "QMIX: the agents' values mixed monotonically by hypernetworks on the state, \
                  on the team reward",
    },
];

/// Every registered name, for the error that lists them (serde wants a `'static` slice).
pub(crate) fn names() -> &'static [&'static str] {
    static NAMES: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
    NAMES.get_or_init(|| LEARNERS.iter().map(|l| l.kind.name()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::TransportConfig;

    #[test]
    fn every_line_builds_a_learner_of_its_own_kind_under_a_unique_name() {
        let names = names();
        for (k, name) in names.iter().enumerate() {
            assert!(!names[..k].contains(name), "{name} is registered twice");
        }
        let config = LearnConfig {
            hidden: 4,
            batch_size: 2,
            replay_capacity: 4,
            ..LearnConfig::default()
        };
        let agents = crate::env::task::agent_specs(&TransportConfig::default());
        for line in LEARNERS {
            let learner = (line.build)(&config, &agents, None, 1);
            assert_eq!(learner.kind(), line.kind, "{}", line.kind.name());
            assert_eq!(LearnerKind::from_name(line.kind.name()), Some(line.kind));
        }
        assert_eq!(LearnerKind::ALL.len(), LEARNERS.len());
    }
}
