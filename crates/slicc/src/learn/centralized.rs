//! Centralized DQN, the paper's baseline (section V-B, Fig. 4b): one network over `o^P` whose
//! 9x9 output is a Q-table over joint actions; both robots play its joint argmax, and it learns
//! from the shared reward `r^g` (`env.reward = "global"`).

use super::config::LearnConfig;
use super::experience::{Experience, joint_columns};
use super::learner::{Decision, LearnError, LearnStats, Learner, LearnerKind, explore};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;
use crate::game::{PayoffMatrix, joint_argmax};

/// The centralized learner.
#[derive(Debug, Clone)]
pub struct Centralized {
    config: LearnConfig,
    n_p: usize,
    n_i: usize,
    /// `[Q]`, over the joint action.
    nets: [QNetwork; 1],
    experience: Experience,
    next_max: Vec<f32>,
    targets: Vec<f32>,
    joint_cols: Vec<usize>,
}

impl Centralized {
    /// A new learner; it observes agent 0's observation (`o^P`, the full state).
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let (n_p, n_i) = (agents[0].action_count, agents[1].action_count);
        let specs = [NetworkSpec::joint("C", 0)];
        let (nets, experience) = parts::build(config, agents, seed, specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            n_p,
            n_i,
            nets,
            experience,
            next_max: vec![0.0; b],
            targets: vec![0.0; b],
            joint_cols: vec![0; b],
        }
    }

    /// The joint Q-table at `o^P` and its argmax.
    pub fn decide(&mut self, obs_p: &[f32]) -> Result<((usize, usize), Vec<f32>), LearnError> {
        let q = self.nets[0].q_values(obs_p).to_vec();
        let m =
            PayoffMatrix::new(&q, self.n_p, self.n_i).map_err(|e| LearnError::from_game("C", e))?;
        let a = joint_argmax(&m).map_err(|e| LearnError::from_game("C", e))?;
        Ok((a, q))
    }

    /// `ℓ = r^g + γ max_{u^P, u^I} Q(o^P', u^P, u^I)`, the reward alone on a terminal
    /// transition; `r^g` is agent 0's reward (both agents get `r^g` under `reward = "global"`).
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        self.nets[0].next_max(batch, 0, &mut self.next_max, None)?;
        let gamma = self.config.gamma as f32;
        td_targets(
            &batch.rewards[0],
            &batch.terminated,
            &self.next_max,
            gamma,
            &mut self.targets,
        );
        Ok(())
    }

    /// The targets of the last [`Centralized::compute_targets`].
    pub fn targets(&self) -> &[f32] {
        &self.targets
    }
}

impl Learner for Centralized {
    fn kind(&self) -> LearnerKind {
        LearnerKind::Centralized
    }

    fn act(&mut self, obs: [&[f32]; 2], epsilon: f64) -> Result<[usize; 2], LearnError> {
        let q = self.nets[0].q_values(obs[0]);
        let m =
            PayoffMatrix::new(q, self.n_p, self.n_i).map_err(|e| LearnError::from_game("C", e))?;
        let (a_p, a_i) = joint_argmax(&m).map_err(|e| LearnError::from_game("C", e))?;
        // Exploration is per robot, as for the other learners.
        let rng = &mut self.experience.explore_rng;
        Ok([
            explore(rng, epsilon, self.n_p, a_p),
            explore(rng, epsilon, self.n_i, a_i),
        ])
    }

    fn explain(&mut self, obs: [&[f32]; 2]) -> Result<Decision, LearnError> {
        let (joint, q) = self.decide(obs[0])?;
        Ok(Decision::Centralized { q, joint })
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        self.compute_targets(batch)?;
        let a = &batch.actions;
        joint_columns(&a[0], &a[1], self.n_i, &mut self.joint_cols);
        let (obs, cols) = (&batch.obs[0], &self.joint_cols);
        let loss = self.nets[0].fit(obs, batch.len, cols, &self.targets)?;
        Ok(LearnStats {
            losses: [Some(loss), None],
        })
    }

    fn parts(&self) -> Parts<'_> {
        Parts::of(&self.nets, &self.experience)
    }

    fn parts_mut(&mut self) -> PartsMut<'_> {
        PartsMut::of(&mut self.nets, &mut self.experience)
    }
}
