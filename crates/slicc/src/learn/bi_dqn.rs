//! Bi-DQN: the structure of Bi-level Actor-Critic (Zhang et al., AAAI 2020, arXiv
//! 1909.03510) with Q-learning. P is the leader and learns `Q^P(o^P, u^P, u^I)`; I is the
//! follower and learns `Q^I(o^I, u^P, u^I)`, from its own observation, over the joint action,
//! so that it can best-respond to the leader's action; the leader picks the action whose
//! response pays it most (the Stackelberg leader's choice):
//!
//! ```text
//! BR(u^P) = argmax_u Q^I(o^I, u^P, u)
//! a^P = argmax_{u^P} Q^P(o^P, u^P, BR(u^P)),    a^I = BR(a^P)
//! ℓ^k = r^k + γ Q^k(o^k', a^P', BR'(a^P'))      (a^P', BR' at the next observations, target networks)
//! ```
//!
//! From Bi-AC: the leader's Q over joint actions, a follower conditioned on the leader's
//! action, the bi-level choice both in acting and in the targets. Adapted to DQN: the
//! follower's actor is the argmax of its own Q (as in Bi-AC's tabular form, bi-level
//! Q-learning), both are deep Q-networks with replay and target networks, and ties go to the
//! lowest index. Unlike SLiCC, the follower's choice depends on the leader's action, so
//! executing it needs a message each way (I's responses to P, P's action to I).

use super::config::LearnConfig;
use super::experience::{Experience, joint_columns};
use super::learner::{Decision, LearnError, LearnStats, Learner, LearnerKind, explore};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;
use crate::game::{GameError, argmax};

/// The Bi-DQN learner.
#[derive(Debug, Clone)]
pub struct BiDqn {
    config: LearnConfig,
    n_p: usize,
    n_i: usize,
    /// `[Q^P, Q^I]`, both over the joint action.
    nets: [QNetwork; 2],
    experience: Experience,
    /// `BR(u^P)` for each leader action, at the observation being decided.
    responses: Vec<usize>,
    next_value: [Vec<f32>; 2],
    targets: [Vec<f32>; 2],
    joint_cols: Vec<usize>,
}

/// The bi-level choice on one pair of tables (row-major `n_P x n_I`): the follower's response
/// to every leader action into `responses`, and the joint action `(a^P, BR(a^P))`.
pub fn bilevel_choice(
    q_p: &[f32],
    q_i: &[f32],
    n_p: usize,
    n_i: usize,
    responses: &mut [usize],
) -> Result<(usize, usize), GameError> {
    for (u, br) in responses.iter_mut().enumerate().take(n_p) {
        *br = argmax(&q_i[u * n_i..(u + 1) * n_i], "Q^I")?; // BR(u^P)
    }
    let mut leader = 0;
    for u in 0..n_p {
        let (value, best) = (
            q_p[u * n_i + responses[u]],
            q_p[leader * n_i + responses[leader]],
        );
        if value.is_nan() {
            return Err(GameError::NotANumber {
                which: "Q^P",
                index: u * n_i + responses[u],
            });
        }
        if value > best {
            leader = u; // argmax_u Q^P(u, BR(u)), lowest index on ties
        }
    }
    Ok((leader, responses[leader]))
}

impl BiDqn {
    /// A new learner for agents `[P, I]`, all randomness from `seed`.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let (n_p, n_i) = (agents[0].action_count, agents[1].action_count);
        let specs = [NetworkSpec::joint("P", 0), NetworkSpec::joint("I", 1)];
        let (nets, experience) = parts::build(config, agents, seed, specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            n_p,
            n_i,
            nets,
            experience,
            responses: vec![0; n_p],
            next_value: [vec![0.0; b], vec![0.0; b]],
            targets: [vec![0.0; b], vec![0.0; b]],
            joint_cols: vec![0; b],
        }
    }

    /// The bi-level decision at one observation pair: `(joint action, the follower's response
    /// to each leader action, Q^P, Q^I)`.
    #[allow(clippy::type_complexity)]
    pub fn decide(
        &mut self,
        obs: [&[f32]; 2],
    ) -> Result<((usize, usize), Vec<usize>, Vec<f32>, Vec<f32>), LearnError> {
        let [p, i] = &mut self.nets;
        let (q_p, q_i) = (p.q_values(obs[0]), i.q_values(obs[1]));
        let joint = bilevel_choice(q_p, q_i, self.n_p, self.n_i, &mut self.responses)
            .map_err(|e| LearnError::from_game("P", e))?;
        Ok((joint, self.responses.clone(), q_p.to_vec(), q_i.to_vec()))
    }

    /// The targets `ℓ^P`, `ℓ^I` of every row of `batch`; read them with [`BiDqn::targets`].
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        let (bsz, gamma) = (batch.len, self.config.gamma as f32);
        let (n_p, n_i) = (self.n_p, self.n_i);
        let [p, i] = &mut self.nets;
        let q_p = p.next_values(&batch.next_obs[0], bsz);
        let q_i = i.next_values(&batch.next_obs[1], bsz);
        let table = n_p * n_i;
        for r in 0..bsz {
            let rows = r * table..(r + 1) * table;
            let (qp, qi) = (&q_p[rows.clone()], &q_i[rows]);
            let (a, br) = bilevel_choice(qp, qi, n_p, n_i, &mut self.responses)
                .map_err(|e| LearnError::from_game("P", e))?;
            self.next_value[0][r] = qp[a * n_i + br]; // Q^P(o^P', a^P', BR'(a^P'))
            self.next_value[1][r] = qi[a * n_i + br]; // Q^I(o^I', a^P', BR'(a^P'))
        }
        for k in 0..2 {
            let (r, done) = (&batch.rewards[k], &batch.terminated);
            td_targets(r, done, &self.next_value[k], gamma, &mut self.targets[k]);
        }
        Ok(())
    }

    /// The targets `(ℓ^P, ℓ^I)` of the last [`BiDqn::compute_targets`].
    pub fn targets(&self) -> (&[f32], &[f32]) {
        (&self.targets[0], &self.targets[1])
    }
}

impl Learner for BiDqn {
    fn kind(&self) -> LearnerKind {
        LearnerKind::BiDqn
    }

    fn act(&mut self, obs: [&[f32]; 2], epsilon: f64) -> Result<[usize; 2], LearnError> {
        let [p, i] = &mut self.nets;
        let (q_p, q_i) = (p.q_values(obs[0]), i.q_values(obs[1]));
        let (leader, _) = bilevel_choice(q_p, q_i, self.n_p, self.n_i, &mut self.responses)
            .map_err(|e| LearnError::from_game("P", e))?;
        let rng = &mut self.experience.explore_rng;
        let a_p = explore(rng, epsilon, self.n_p, leader);
        // The follower responds to the leader's action as played (explored or not), then
        // explores on its own.
        let a_i = explore(rng, epsilon, self.n_i, self.responses[a_p]);
        Ok([a_p, a_i])
    }

    fn explain(&mut self, obs: [&[f32]; 2]) -> Result<Decision, LearnError> {
        let (joint, responses, q_p, q_i) = self.decide(obs)?;
        Ok(Decision::BiLevel {
            q_p,
            q_i,
            responses,
            joint,
        })
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        self.compute_targets(batch)?;
        let (bsz, a) = (batch.len, &batch.actions);
        joint_columns(&a[0], &a[1], self.n_i, &mut self.joint_cols);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_leader_commits_to_the_row_whose_response_pays_it_most() {
        // Leader A = [[2, 4], [1, 3]], follower B = [[1, 0], [0, 1]]: row 0 dominates for P,
        // but I answers row 0 with column 0 (P gets 2) and row 1 with column 1 (P gets 3).
        let (a, b) = ([2.0, 4.0, 1.0, 3.0], [1.0, 0.0, 0.0, 1.0]);
        let mut br = [0; 2];
        assert_eq!(bilevel_choice(&a, &b, 2, 2, &mut br), Ok((1, 1)));
        assert_eq!(br, [0, 1]);
        let nan = [2.0, f32::NAN, 1.0, 3.0];
        assert!(bilevel_choice(&nan, &[0.0, 1.0, 0.0, 1.0], 2, 2, &mut br).is_err());
    }
}
