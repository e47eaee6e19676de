//! What Nash-DQN and Bi-DQN share: both robots learn payoffs over the joint action, P's
//! `Q^P(o^P, u^P, u^I)` from its observation and I's `Q^I(o^I, u^P, u^I)` from its own, and a
//! rule ([`JointRule`]: a Nash equilibrium, the leader-follower choice) picks the joint action
//! from the two tables, both to act and, at the next observations under the target networks,
//! to bootstrap:
//!
//! ```text
//! ℓ^k = r^k + γ v^k(Q^P(o^P', ·, ·), Q^I(o^I', ·, ·))     v^k: robot k's value under the rule
//! ```
//!
//! and each network is fitted at the joint action taken (`n_I a^P + a^I`).

use super::config::LearnConfig;
use super::decision::Decision;
use super::experience::{Experience, joint_columns};
use super::learner::{LearnError, LearnStats, Learner, LearnerKind, explore};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;
use crate::game::GameError;

/// What a rule makes of one pair of tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RuleChoice {
    /// The joint action `(a^P, a^I)` to play.
    pub joint: (usize, usize),
    /// `[v^P, v^I]`, each robot's value of the pair of tables under the rule.
    pub values: [f32; 2],
}

/// A rule that picks a joint action from P's and I's joint-action tables (row-major
/// `n_P x n_I`).
pub trait JointRule: std::fmt::Debug + Clone + Send {
    /// The learner this rule makes.
    const KIND: LearnerKind;
    /// The rule for games of `n_p x n_i` joint actions, with any buffers it needs.
    fn new(n_p: usize, n_i: usize) -> Self;
    /// The joint action and each robot's value (no allocation).
    fn choose(&mut self, q_p: &[f32], q_i: &[f32]) -> Result<RuleChoice, GameError>;
    /// I's action when P plays `leader` (its choice, or an exploring action) after `choice`.
    fn follower(&self, leader: usize, choice: &RuleChoice) -> usize;
    /// The decision with everything that led to it, for `slicc inspect`.
    fn explain(&mut self, q_p: Vec<f32>, q_i: Vec<f32>) -> Result<Decision, GameError>;
}

/// A learner of two joint-action tables with the rule `R`.
#[derive(Debug, Clone)]
pub struct JointTables<R> {
    config: LearnConfig,
    n_p: usize,
    n_i: usize,
    /// `[Q^P, Q^I]`, both over the joint action.
    nets: [QNetwork; 2],
    experience: Experience,
    rule: R,
    /// `v^P`, `v^I` at each row's next observations.
    next_value: [Vec<f32>; 2],
    targets: [Vec<f32>; 2],
    joint_cols: Vec<usize>,
}

impl<R: JointRule> JointTables<R> {
    /// A new learner for agents `[P, I]`, all randomness from `seed`.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let (n_p, n_i) = (agents[0].action_count, agents[1].action_count);
        let specs = [NetworkSpec::joint("P", 0), NetworkSpec::joint("I", 1)];
        // A row's bootstrap value depends on both networks' whole tables, which a
        // per-network cache cannot hold: `learn.bootstrap_cache` does not apply.
        let uncached = LearnConfig {
            bootstrap_cache: false,
            ..config.clone()
        };
        let (nets, experience) = parts::build(&uncached, agents, seed, specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            n_p,
            n_i,
            nets,
            experience,
            rule: R::new(n_p, n_i),
            next_value: [vec![0.0; b], vec![0.0; b]],
            targets: [vec![0.0; b], vec![0.0; b]],
            joint_cols: vec![0; b],
        }
    }

    /// The rule, as the last choice left it.
    pub fn rule(&self) -> &R {
        &self.rule
    }

    /// Both tables at one observation pair, `(Q^P, Q^I)`, and the rule's choice on them.
    pub fn tables(
        &mut self,
        obs: &[&[f32]],
    ) -> Result<(RuleChoice, Vec<f32>, Vec<f32>), LearnError> {
        let [p, i] = &mut self.nets;
        let (q_p, q_i) = (p.q_values(obs[0]), i.q_values(obs[1]));
        let choice = self
            .rule
            .choose(q_p, q_i)
            .map_err(|e| LearnError::from_game("P", e))?;
        Ok((choice, q_p.to_vec(), q_i.to_vec()))
    }

    /// The targets `ℓ^P`, `ℓ^I` of every row of `batch`; read them with
    /// [`JointTables::targets`].
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        let (bsz, gamma) = (batch.len, self.config.gamma as f32);
        let table = self.n_p * self.n_i;
        let [p, i] = &mut self.nets;
        let q_p = p.next_values(&batch.next_obs[0], bsz);
        let q_i = i.next_values(&batch.next_obs[1], bsz);
        for r in 0..bsz {
            let rows = r * table..(r + 1) * table;
            let choice = self
                .rule
                .choose(&q_p[rows.clone()], &q_i[rows])
                .map_err(|e| LearnError::from_game("P", e))?;
            for k in 0..2 {
                self.next_value[k][r] = choice.values[k]; // v^k(o')
            }
        }
        for k in 0..2 {
            let (r, done) = (&batch.rewards[k], &batch.terminated);
            td_targets(r, done, &self.next_value[k], gamma, &mut self.targets[k]);
        }
        Ok(())
    }

    /// The targets `(ℓ^P, ℓ^I)` of the last [`JointTables::compute_targets`].
    pub fn targets(&self) -> (&[f32], &[f32]) {
        (&self.targets[0], &self.targets[1])
    }
}

impl<R: JointRule> Learner for JointTables<R> {
    fn kind(&self) -> LearnerKind {
        R::KIND
    }

    fn act(
        &mut self,
        obs: &[&[f32]],
        epsilon: f64,
        actions: &mut [usize],
    ) -> Result<(), LearnError> {
        let [p, i] = &mut self.nets;
        let (q_p, q_i) = (p.q_values(obs[0]), i.q_values(obs[1]));
        let choice = self
            .rule
            .choose(q_p, q_i)
            .map_err(|e| LearnError::from_game("P", e))?;
        let rng = &mut self.experience.explore_rng;
        let a_p = explore(rng, epsilon, self.n_p, choice.joint.0);
        let a_i = explore(rng, epsilon, self.n_i, self.rule.follower(a_p, &choice));
        actions[..2].copy_from_slice(&[a_p, a_i]);
        Ok(())
    }

    fn explain(&mut self, obs: &[&[f32]]) -> Result<Decision, LearnError> {
        let [p, i] = &mut self.nets;
        let (q_p, q_i) = (p.q_values(obs[0]).to_vec(), i.q_values(obs[1]).to_vec());
        self.rule
            .explain(q_p, q_i)
            .map_err(|e| LearnError::from_game("P", e))
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        self.compute_targets(batch)?;
        let (bsz, a) = (batch.len, &batch.actions);
        joint_columns(a, &[self.n_p, self.n_i], &mut self.joint_cols);
        let mut stats = LearnStats::default();
        for (k, net) in self.nets.iter_mut().enumerate() {
            let loss = net.fit(&batch.obs[k], bsz, &self.joint_cols, &self.targets[k])?;
            stats.losses[k] = Some(loss);
        }
        Ok(stats)
    }

    fn parts(&self) -> Parts<'_> {
        Parts::of(&self.nets, &self.experience)
    }

    fn parts_mut(&mut self) -> PartsMut<'_> {
        PartsMut::of(&mut self.nets, &mut self.experience)
    }
}
