//! The learners of paper section IV-D (SLiCC, Algorithm 1) and section V (the centralized
//! baseline, and independent learners), behind one [`Learner`] trait.

pub(crate) mod bootstrap_cache;
pub mod centralized;
pub mod config;
pub mod experience;
pub mod independent;
pub mod learner;
pub mod one_way;
pub mod parts;
pub mod qnet;
pub mod replay;
pub mod scripted;
pub mod slicc;

pub use centralized::Centralized;
pub use config::{FollowerSource, LearnConfig};
pub use experience::Experience;
pub use independent::Independent;
pub use learner::{Decision, LearnError, LearnStats, Learner, LearnerKind, explore};
pub use parts::{Parts, PartsMut};
pub use qnet::QNetwork;
pub use replay::{Batch, ReplayBuffer, Transition};
pub use scripted::Scripted;
pub use slicc::Slicc;

use crate::env::AgentSpec;

/// A boxed learner of the given kind.
pub fn build(
    kind: LearnerKind,
    config: &LearnConfig,
    agents: &[AgentSpec],
    seed: u64,
) -> Box<dyn Learner> {
    match kind {
        LearnerKind::Slicc => Box::new(Slicc::new(config, agents, seed)),
        LearnerKind::Centralized => Box::new(Centralized::new(config, agents, seed)),
        LearnerKind::Independent => Box::new(Independent::new(config, agents, seed)),
    }
}
