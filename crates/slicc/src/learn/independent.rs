//! Independent DQN (paper section V-B-1): P and I each learn `Q^k(o^k, a^k)` over their own
//! actions from their own reward, each treating the other robot as part of the environment.

use super::config::LearnConfig;
use super::experience::Experience;
use super::learner::{Decision, LearnError, LearnStats, Learner, LearnerKind};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;

/// Two independent learners sharing nothing but the replay of joint transitions.
#[derive(Debug, Clone)]
pub struct Independent {
    config: LearnConfig,
    nets: [QNetwork; 2],
    experience: Experience,
    next_max: Vec<f32>,
    targets: Vec<f32>,
}

impl Independent {
    /// A new pair of learners.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let specs = [NetworkSpec::own("P", 0), NetworkSpec::own("I", 1)];
        let (nets, experience) = parts::build(config, agents, seed, specs);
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
    pub fn decide(&mut self, obs: [&[f32]; 2]) -> Result<[(usize, Vec<f32>); 2], LearnError> {
        parts::own_decisions(&mut self.nets, obs)
    }

    /// Each robot's own DQN step: `ℓ^k = r^k + γ max_u Q^k(o^k', u)`, then a gradient step.
    fn fit_both(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        let mut stats = LearnStats::default();
        let gamma = self.config.gamma as f32;
        for k in 0..2 {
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

    fn act(&mut self, obs: [&[f32]; 2], epsilon: f64) -> Result<[usize; 2], LearnError> {
        let rng = &mut self.experience.explore_rng;
        parts::own_actions(&mut self.nets, obs, epsilon, rng)
    }

    fn explain(&mut self, obs: [&[f32]; 2]) -> Result<Decision, LearnError> {
        let [(a_p, q_p), (a_i, q_i)] = self.decide(obs)?;
        Ok(Decision::Independent {
            q_p,
            q_i,
            joint: (a_p, a_i),
        })
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        self.fit_both(batch)
    }

    fn parts(&self) -> Parts<'_> {
        Parts::of(&self.nets, &self.experience)
    }

    fn parts_mut(&mut self) -> PartsMut<'_> {
        PartsMut::of(&mut self.nets, &mut self.experience)
    }
}
