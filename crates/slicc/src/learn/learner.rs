//! The interface every learner implements, so the training driver treats SLiCC, centralized
//! and independent DQN alike, and a new learner is a new file.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::decision::Decision;
use super::experience::Experience;
use super::parts::{Parts, PartsMut};
use super::qnet::QNetwork;
use super::registry::{self, LearnerInfo};
use super::replay::{Batch, Transition};
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::env::MAX_ROBOTS;
use crate::game::GameError;
use crate::nn::Mlp;
use crate::rng::{self, Rng64};

/// Which algorithm a learner runs: the name of a line of [`registry::LEARNERS`], which
/// holds what the learner is and takes. Each learner's file defines its constant
/// (`LearnerKind::Slicc` in `slicc.rs`); configs write the name (`learner = "slicc"`).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct LearnerKind(&'static str);

impl LearnerKind {
    /// The kind named `name`, for a learner's own constant; the registry's test checks that
    /// every learner's kind has its line.
    pub(crate) const fn new(name: &'static str) -> Self {
        Self(name)
    }

    /// The registered learner named `name` (as configs write it). Names are spelled with
    /// hyphens (`nash-dqn`); the underscore spelling (`nash_dqn`, what configs wrote before
    /// one spelling was chosen) is accepted as an alias.
    pub fn from_name(name: &str) -> Option<Self> {
        let name = name.replace('_', "-");
        registry::LEARNERS
            .iter()
            .map(|l| l.kind)
            .find(|k| k.0 == name)
    }

    /// Name as written in configs.
    pub const fn name(self) -> &'static str {
        self.0
    }

    /// Its line of the registry.
    pub fn info(self) -> &'static LearnerInfo {
        registry::LEARNERS
            .iter()
            .find(|l| l.kind == self)
            .expect("every LearnerKind has a line in learn::registry::LEARNERS")
    }

    /// Every learner, in the order reports list them (the registry's).
    pub const ALL: [LearnerKind; registry::LEARNERS.len()] = {
        let mut all = [Self(""); registry::LEARNERS.len()];
        let mut k = 0;
        while k < all.len() {
            all[k] = registry::LEARNERS[k].kind;
            k += 1;
        }
        all
    };

    /// Whether it handles a team of more than two robots (`env.followers > 1`).
    pub fn supports_followers(self) -> bool {
        self.info().supports_followers
    }

    /// Whether it learns the team's reward `r^g` (`env.reward = "global"`) rather than each
    /// robot's own.
    pub fn learns_team_reward(self) -> bool {
        self.info().learns_team_reward
    }

    /// Whether it trains on a task's global state where the task has one (QMIX's mixer), so
    /// its replay stores the state with each transition.
    pub fn trains_on_state(self) -> bool {
        self.info().trains_on_state
    }

    /// Whether P's view is, by default, the task's global state where the task has one (the
    /// centralized learner: `task.leader_observes = "auto"`).
    pub fn observes_state(self) -> bool {
        self.info().observes_state
    }

    /// One line on what it learns and how it acts.
    pub fn summary(self) -> &'static str {
        self.info().summary
    }
}

impl std::fmt::Debug for LearnerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.0)
    }
}

impl std::fmt::Display for LearnerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.0)
    }
}

impl Serialize for LearnerKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

impl<'de> Deserialize<'de> for LearnerKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Self::from_name(&name)
            .ok_or_else(|| serde::de::Error::unknown_variant(&name, registry::names()))
    }
}

/// A learner could not act or learn.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LearnError {
    /// A loss, a weight or a Q-value stopped being finite.
    #[error(
        "network {network} diverged: {what} is not finite (try a lower learning_rate, loss = \"huber\" or grad_clip > 0)"
    )]
    Diverged {
        /// Which network (`"P"`, `"I"`, `"C"`).
        network: &'static str,
        /// What was found.
        what: String,
    },
}

impl LearnError {
    pub(crate) fn from_game(network: &'static str, e: GameError) -> Self {
        // Phrased to complete "... diverged: {what} is not finite".
        let what = match e {
            GameError::NotANumber { which, index } => format!("{which} at index {index}"),
            e => e.to_string(),
        };
        Self::Diverged { network, what }
    }
}

/// Mean TD loss of one update, per network in the order of [`Learner::networks`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LearnStats {
    /// Loss per network (unused slots are `None`).
    pub losses: [Option<f32>; MAX_ROBOTS],
}

/// A multi-agent Q-learner for the transport task: P and its followers (`I` for the paper's
/// pair). A learner implements what is its own (acting, explaining, learning) and names its
/// parts; the rest is provided. Observations and actions have one entry per agent, P's first.
pub trait Learner: Send {
    /// Which algorithm this is.
    fn kind(&self) -> LearnerKind;

    /// Writes the joint action `(a^P, a^I)` for observations `(o^P, o^I)` into `actions`, each
    /// agent exploring with probability `epsilon` (a uniformly random action instead of its
    /// own choice; P's draw first).
    fn act(
        &mut self,
        obs: &[&[f32]],
        epsilon: f64,
        actions: &mut [usize],
    ) -> Result<(), LearnError>;

    /// The greedy decision at `(o^P, o^I)` with the Q-values behind it.
    fn explain(&mut self, obs: &[&[f32]]) -> Result<Decision, LearnError>;

    /// One gradient step per network on `batch`, a minibatch from the replay buffer: the
    /// learner's targets and fit (Algorithm 1, lines 9-12, for SLiCC).
    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError>;

    /// The learner's Q-networks and experience, which the provided methods below handle
    /// alike for every learner.
    fn parts(&self) -> Parts<'_>;

    /// [`Learner::parts`], mutable.
    fn parts_mut(&mut self) -> PartsMut<'_>;

    /// The Q-networks (online, target and policy average of each), in the order of
    /// [`Learner::networks`]; their bootstrap-cache statistics are
    /// [`QNetwork::cache_hits_of`] of these.
    fn q_networks(&self) -> &[QNetwork] {
        self.parts().networks
    }

    /// Samples a minibatch (Algorithm 1, line 8) and makes one [`Learner::update`] on it,
    /// once the buffer holds one; `None` before that and for a learner without experience.
    fn learn(&mut self) -> Result<Option<LearnStats>, LearnError> {
        let Some(batch) = self.parts_mut().experience.and_then(Experience::sample) else {
            return Ok(None);
        };
        let stats = self.update(&batch);
        if let Some(experience) = self.parts_mut().experience {
            experience.recycle(batch);
        }
        stats.map(Some)
    }

    /// Whether the learner trains on the task's global state, so each stored transition must
    /// carry it ([`Transition::state`]): QMIX built for a task with a state. `false` by
    /// default.
    fn uses_state(&self) -> bool {
        false
    }

    /// Adds a transition to the replay buffer (Algorithm 1, line 7).
    fn remember(&mut self, transition: &Transition) {
        if let Some(experience) = self.parts_mut().experience {
            experience.remember(transition);
        }
    }

    /// The policy networks, named (`"P"`, `"I"`, `"C"`), for saving and inspection: the
    /// online networks, or their running averages with `learn.policy_average > 0`.
    fn networks(&self) -> Vec<(&'static str, &Mlp)> {
        let nets = self.parts().networks;
        nets.iter().map(|n| (n.name(), n.policy())).collect()
    }

    /// The online networks, mutable, for loading (then call [`Learner::sync_targets`]).
    fn networks_mut(&mut self) -> Vec<(&'static str, &mut Mlp)> {
        let nets = self.parts_mut().networks;
        nets.iter_mut()
            .map(|n| (n.name(), n.online_mut()))
            .collect()
    }

    /// Makes every target network and policy average equal to its online network (after
    /// loading weights).
    fn sync_targets(&mut self) {
        self.parts_mut()
            .networks
            .iter_mut()
            .for_each(QNetwork::sync_to_online);
    }

    /// Whether [`Learner::act`] uses the policy networks (greedy evaluation: `true`) or the
    /// online ones (training: `false`, the default). The same without a policy average.
    fn act_with_policy(&mut self, on: bool) {
        for n in self.parts_mut().networks {
            n.act_with_policy(on);
        }
    }

    /// Sets every network's step size for the updates that follow (the trainer calls it
    /// before each episode with `LearnConfig::learning_rate_at`).
    fn set_learning_rate(&mut self, learning_rate: f64) {
        for n in self.parts_mut().networks {
            n.set_learning_rate(learning_rate);
        }
    }

    /// Saves everything needed to continue exactly: networks, optimiser states, replay
    /// buffer, generator states.
    fn save_state(&self, w: &mut StateWriter) {
        let parts = self.parts();
        for n in parts.networks {
            n.save_state(w);
        }
        if let Some(experience) = parts.experience {
            experience.save_state(w);
        }
    }

    /// Restores what [`Learner::save_state`] saved.
    fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        let parts = self.parts_mut();
        for n in parts.networks {
            n.load_state(r)?;
        }
        match parts.experience {
            Some(experience) => experience.load_state(r),
            None => Ok(()),
        }
    }
}

/// Epsilon-greedy for one agent: a uniform action with probability `epsilon`, else `greedy`.
/// With `epsilon <= 0` nothing is drawn, so greedy evaluation leaves the stream untouched.
pub fn explore(rng: &mut Rng64, epsilon: f64, action_count: usize, greedy: usize) -> usize {
    if epsilon > 0.0 && rng::chance(rng, epsilon) {
        rng::index(rng, action_count)
    } else {
        greedy
    }
}
