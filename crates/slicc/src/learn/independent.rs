//! Independent DQN (paper section V-B-1): P and I (every robot of a team) each learn `Q^k(o^k, a^k)` over their own
//! actions from their own reward, each treating the other robot as part of the environment.

use super::config::LearnConfig;
use super::decision::{Decision, Table};
use super::experience::Experience;
use super::learner::{LearnError, LearnStats, Learner, LearnerKind};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;

// Named as a variant, as `LearnerKind` was an enum: `LearnerKind::Independent` reads on.
#[allow(non_upper_case_globals)]
impl LearnerKind {
    /// Independent DQN: each robot learns its own Q over its own actions.
    pub const Independent: Self = Self::new("independent");
}

/// Independent learners, one per robot, sharing nothing but the replay of joint transitions.
#[derive(Debug, Clone)]
pub struct Independent {
    config: LearnConfig,
    /// `[Q^P, Q^I]` (`[Q^P, Q^I_1, .., Q^I_k]`).
    nets: Vec<QNetwork>,
    experience: Experience,
    next_max: Vec<f32>,
    targets: Vec<f32>,
}

impl Independent {
    /// A new learner per robot.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let specs: Vec<NetworkSpec> = (0..agents.len())
            .map(|k| NetworkSpec::own(agents[k].name, k))
            .collect();
        let (nets, experience) = parts::build_all(config, agents, seed, &specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            nets,
            experience,
            next_max: vec![0.0; b],
            targets: vec![0.0; b],
        }
    }

    /// Each agent's Q-values and greedy action.
    pub fn decide(&mut self, obs: &[&[f32]]) -> Result<Vec<(usize, Vec<f32>)>, LearnError> {
        parts::own_decisions(&mut self.nets, obs)
    }

    /// Each robot's own DQN step: `ℓ^k = r^k + γ max_u Q^k(o^k', u)`, then a gradient step.
    fn fit_each(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        let mut stats = LearnStats::default();
        let gamma = self.config.gamma as f32;
        for k in 0..self.nets.len() {
            self.nets[k].next_max(batch, k, &mut self.next_max, None)?;
            let (r, done) = (&batch.rewards[k], &batch.terminated);
            td_targets(r, done, &self.next_max, gamma, &mut self.targets);
            let loss =
                self.nets[k].fit(&batch.obs[k], batch.len, &batch.actions[k], &self.targets)?;
            stats.losses[k] = Some(loss);
        }
        Ok(stats)
    }
}

impl Learner for Independent {
    fn kind(&self) -> LearnerKind {
        LearnerKind::Independent
    }

    fn act(
        &mut self,
        obs: &[&[f32]],
        epsilon: f64,
        actions: &mut [usize],
    ) -> Result<(), LearnError> {
        let rng = &mut self.experience.explore_rng;
        parts::own_actions(&mut self.nets, obs, epsilon, rng, actions)
    }

    fn explain(&mut self, obs: &[&[f32]]) -> Result<Decision, LearnError> {
        let (joint, q): (Vec<usize>, Vec<Vec<f32>>) = self.decide(obs)?.into_iter().unzip();
        let tables = Table::own_values(q, &joint);
        Ok(Decision {
            learner: LearnerKind::Independent.name(),
            joint,
            tables,
            facts: vec![],
            reason: "each robot's own greedy action".into(),
        })
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        self.fit_each(batch)
    }

    fn parts(&self) -> Parts<'_> {
        Parts::of(&self.nets, &self.experience)
    }

    fn parts_mut(&mut self) -> PartsMut<'_> {
        PartsMut::of(&mut self.nets, &mut self.experience)
    }
}
