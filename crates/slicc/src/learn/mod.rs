//! The learners of paper section IV-D (SLiCC, Algorithm 1) and section V (the centralized
//! baseline, and independent learners), and the baselines a comparison needs besides: the
//! game-theoretic GT-RL / Nash-DQN, the leader-follower Bi-DQN and value-decomposing VDN, all
//! behind one [`Learner`] trait.

pub mod bi_dqn;
pub(crate) mod bootstrap_cache;
pub mod centralized;
pub mod config;
pub mod decision;
pub mod experience;
pub mod independent;
pub mod joint_tables;
pub mod learner;
pub mod nash_dqn;
pub mod one_way;
pub mod parts;
pub mod qmix;
pub mod qnet;
pub mod registry;
pub mod replay;
pub mod scripted;
pub mod slicc;
pub mod vdn;

pub use bi_dqn::BiDqn;
pub use centralized::Centralized;
pub use config::{FollowerSource, LeaderChoice, LearnConfig, Optimizer};
pub use decision::{Decision, Fact, FactValue, Layout, Table};
pub use experience::Experience;
pub use independent::Independent;
pub use learner::{LearnError, LearnStats, Learner, LearnerKind, explore};
pub use nash_dqn::NashDqn;
pub use parts::{Parts, PartsMut};
pub use qmix::Qmix;
pub use qnet::QNetwork;
pub use registry::{LEARNERS, LearnerInfo};
pub use replay::{Batch, ReplayBuffer, Transition};
pub use scripted::Scripted;
pub use slicc::Slicc;
pub use vdn::Vdn;

use crate::env::{AgentSpec, StateSpec};

/// A boxed learner of the given kind (its registry line's constructor), for a task without a
/// global state.
pub fn build(
    kind: LearnerKind,
    config: &LearnConfig,
    agents: &[AgentSpec],
    seed: u64,
) -> Box<dyn Learner> {
    build_with_state(kind, config, agents, None, seed)
}

/// [`build`] for a task whose global state is `state` (`MultiAgentEnv::state_spec`): QMIX's
/// mixer trains on it; the other learners do not read it.
pub fn build_with_state(
    kind: LearnerKind,
    config: &LearnConfig,
    agents: &[AgentSpec],
    state: Option<&StateSpec>,
    seed: u64,
) -> Box<dyn Learner> {
    (kind.info().build)(config, agents, state, seed)
}
