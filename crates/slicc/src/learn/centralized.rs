//! Centralized DQN, the paper's baseline (section V-B, Fig. 4b): one network over `o^P` whose
//! 9x9 output is a Q-table over joint actions (9^(k+1) with k followers); both robots play its joint argmax, and it learns
//! from the shared reward `r^g` (`env.reward = "global"`).

use super::config::LearnConfig;
use super::decision::{Decision, Table};
use super::experience::{Experience, joint_columns};
use super::learner::{LearnError, LearnStats, Learner, LearnerKind, explore};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;
use crate::game::argmax;
use crate::game::team::split_index;

// Named as a variant, as `LearnerKind` was an enum: `LearnerKind::Centralized` reads on.
#[allow(non_upper_case_globals)]
impl LearnerKind {
    /// Centralized DQN over the joint action (the paper's baseline).
    pub const Centralized: Self = Self::new("centralized");
}

/// The centralized learner.
#[derive(Debug, Clone)]
pub struct Centralized {
    config: LearnConfig,
    /// Every robot's action count, `[n_P, n_I]` (`[n_P, n_1, .., n_k]`).
    counts: Vec<usize>,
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
        let specs = [NetworkSpec::joint("C", 0)];
        let (nets, experience) = parts::build(config, agents, seed, specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            counts: agents.iter().map(|a| a.action_count).collect(),
            nets,
            experience,
            next_max: vec![0.0; b],
            targets: vec![0.0; b],
            joint_cols: vec![0; b],
        }
    }

    /// The joint Q-table at `o^P` and its argmax `(a^P, a^I)` (one action per robot).
    pub fn decide(&mut self, obs_p: &[f32]) -> Result<(Vec<usize>, Vec<f32>), LearnError> {
        let mut joint = vec![0; self.counts.len()];
        self.greedy(obs_p, &mut joint)?;
        let q = self.nets[0].q_values(obs_p).to_vec();
        Ok((joint, q))
    }

    /// `(a^P, a^I) = argmax_{u^P, u^I} Q(o^P, u^P, u^I)` (over every robot's action),
    /// lowest joint index on ties, into `joint`.
    fn greedy(&mut self, obs_p: &[f32], joint: &mut [usize]) -> Result<(), LearnError> {
        let q = self.nets[0].q_values(obs_p);
        let flat = argmax(q, "Q^central").map_err(|e| LearnError::from_game("C", e))?;
        split_index(flat, &self.counts, joint);
        Ok(())
    }

    /// `ℓ = r^g + γ max_{u^P, u^I} Q(o^P', u^P, u^I)` (the max over every robot's action),
    /// the reward alone on a terminal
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

    fn act(
        &mut self,
        obs: &[&[f32]],
        epsilon: f64,
        actions: &mut [usize],
    ) -> Result<(), LearnError> {
        self.greedy(obs[0], actions)?;
        // Exploration is per robot, as for the other learners.
        let rng = &mut self.experience.explore_rng;
        for (a, &n) in actions.iter_mut().zip(&self.counts) {
            *a = explore(rng, epsilon, n, *a);
        }
        Ok(())
    }

    fn explain(&mut self, obs: &[&[f32]]) -> Result<Decision, LearnError> {
        let (joint, q) = self.decide(obs[0])?;
        let table = if joint.len() == 2 {
            let title = "Q(o^P, a^P, a^I)  (rows: P's action, columns: I's; * = joint argmax)";
            Table::joint("q", title, &q, self.counts[1], (joint[0], joint[1]))
        } else {
            let best = crate::game::team::joint_index(&joint, &self.counts);
            let title = "Q(o^P, a^P, a^1..a^k)  (index game::team::joint_index; * = joint argmax)";
            Table::flat("q", title, q, best)
        };
        Ok(Decision {
            learner: LearnerKind::Centralized.name(),
            joint,
            tables: vec![table],
            facts: vec![],
            reason: "the joint argmax of Q".into(),
        })
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        self.compute_targets(batch)?;
        joint_columns(&batch.actions, &self.counts, &mut self.joint_cols);
        let (obs, cols) = (&batch.obs[0], &self.joint_cols);
        let loss = self.nets[0].fit(obs, batch.len, cols, &self.targets)?;
        let mut stats = LearnStats::default();
        stats.losses[0] = Some(loss);
        Ok(stats)
    }

    fn parts(&self) -> Parts<'_> {
        Parts::of(&self.nets, &self.experience)
    }

    fn parts_mut(&mut self) -> PartsMut<'_> {
        PartsMut::of(&mut self.nets, &mut self.experience)
    }
}
