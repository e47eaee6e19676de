//! SLiCC, paper Algorithm 1. P learns a payoff matrix `Q^P(o^P, u^P, u^I)` (output
//! `n_I * u^P + u^I`), I a payoff vector `Q^I(o^I, u^I)`; every step is the Stackelberg stage
//! game of eqs. 5-7, and each network is fitted to its own target (eqs. 10-12).

use super::config::{FollowerSource, LearnConfig};
use super::experience::{Experience, joint_columns};
use super::learner::{Decision, LearnError, LearnStats, Learner, LearnerKind, explore};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;
use crate::game::{PayoffMatrix, StackelbergDecision, solve};

/// The SLiCC learner: prosocial P and introspective I.
#[derive(Debug, Clone)]
pub struct Slicc {
    config: LearnConfig,
    n_p: usize,
    n_i: usize,
    /// `[Q^P, Q^I]`.
    nets: [QNetwork; 2],
    experience: Experience,
    next_max_p: Vec<f32>,
    next_max_i: Vec<f32>,
    follower_next: Vec<usize>,
    targets_p: Vec<f32>,
    targets_i: Vec<f32>,
    joint_cols: Vec<usize>,
}

impl Slicc {
    /// A new learner for agents `[P, I]`, all randomness from `seed`.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let (n_p, n_i) = (agents[0].action_count, agents[1].action_count);
        // Algorithm 1, line 1: P outputs |A^P| x |A^I|, I outputs |A^I|.
        let specs = [NetworkSpec::joint("P", 0), NetworkSpec::own("I", 1)];
        let (nets, experience) = parts::build(config, agents, seed, specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            n_p,
            n_i,
            nets,
            experience,
            next_max_p: vec![0.0; b],
            next_max_i: vec![0.0; b],
            follower_next: vec![0; b],
            targets_p: vec![0.0; b],
            targets_i: vec![0.0; b],
            joint_cols: vec![0; b],
        }
    }

    /// The stage game at one observation, without exploration (eqs. 5-7), plus the payoffs it
    /// was solved on: `(decision, Q^P (n_P x n_I, row-major), Q^I)`.
    pub fn decide(
        &mut self,
        obs: [&[f32]; 2],
    ) -> Result<(StackelbergDecision, Vec<f32>, Vec<f32>), LearnError> {
        let [p, i] = &mut self.nets;
        let q_p = p.q_values(obs[0]).to_vec();
        let q_i = i.q_values(obs[1]).to_vec();
        let m = PayoffMatrix::new(&q_p, self.n_p, self.n_i)
            .map_err(|e| LearnError::from_game("P", e))?;
        let d = solve(&m, &q_i).map_err(|e| LearnError::from_game("P", e))?;
        Ok((d, q_p, q_i))
    }

    /// Algorithm 1, lines 9-10, for every row of `batch`; read them with [`Slicc::targets`].
    ///
    /// ```text
    /// F^I(o^I') = argmax_u Q^I(o^I', u)               (eq. 12)
    /// ℓ^P = r^P + γ max_u Q^P(o^P', u, F^I(o^I'))     (eq. 10)
    /// ℓ^I = r^I + γ max_u Q^I(o^I', u)                (eq. 11)
    /// ```
    /// and the reward alone on a terminal transition.
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        let (n_p, n_i, gamma) = (self.n_p, self.n_i, self.config.gamma as f32);
        let [p, i] = &mut self.nets;
        // max_u Q^I(o^I', u) of eq. 11; F^I of eq. 12 is its argmax (I's target network), or
        // the argmax of I's online network (`learn.follower_source = "online"`).
        let (max_i, f_i) = (&mut self.next_max_i, &mut self.follower_next);
        match self.config.follower_source {
            FollowerSource::Target => i.next_max(batch, 1, max_i, Some(f_i))?,
            FollowerSource::Online => {
                i.next_max(batch, 1, max_i, None)?;
                i.online_argmax(&batch.next_obs[1], batch.len, f_i)?;
            }
        }
        // max_u Q^P(o^P', u, F^I(o^I')) of eq. 10: only P's outputs in column F^I.
        let column = |f_i: usize, u: usize| n_i * u + f_i;
        let (max_p, f_i) = (&mut self.next_max_p, &self.follower_next);
        p.next_max_over(batch, 0, f_i, n_p, column, max_p)?;
        let (r, done) = (&batch.rewards, &batch.terminated);
        td_targets(&r[0], done, &self.next_max_p, gamma, &mut self.targets_p);
        td_targets(&r[1], done, &self.next_max_i, gamma, &mut self.targets_i);
        Ok(())
    }

    /// The targets `(ℓ^P, ℓ^I)` of the last [`Slicc::compute_targets`].
    pub fn targets(&self) -> (&[f32], &[f32]) {
        (&self.targets_p, &self.targets_i)
    }

    /// Line 12: one gradient step of `(ℓ^k - Q^k)²` for each network, `Q^P` at the joint
    /// action taken (`n_I a^P + a^I`), `Q^I` at I's action.
    fn fit_targets(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        let (bsz, a) = (batch.len, &batch.actions);
        let [p, i] = &mut self.nets;
        joint_columns(&a[0], &a[1], self.n_i, &mut self.joint_cols);
        let loss_p = p.fit(&batch.obs[0], bsz, &self.joint_cols, &self.targets_p)?;
        let loss_i = i.fit(&batch.obs[1], bsz, &a[1], &self.targets_i)?;
        Ok(LearnStats {
            losses: [Some(loss_p), Some(loss_i)],
        })
    }
}

impl Learner for Slicc {
    fn kind(&self) -> LearnerKind {
        LearnerKind::Slicc
    }

    fn act(&mut self, obs: [&[f32]; 2], epsilon: f64) -> Result<[usize; 2], LearnError> {
        // Algorithm 1, lines 5-6: the stage game, then each agent epsilon-greedily.
        let [p, i] = &mut self.nets;
        let q_i = i.q_values(obs[1]);
        let b = crate::game::best_response(q_i).map_err(|e| LearnError::from_game("I", e))?; // eq. 7
        let q_p = p.q_values(obs[0]);
        let m = PayoffMatrix::new(q_p, self.n_p, self.n_i)
            .map_err(|e| LearnError::from_game("P", e))?;
        let (e_p, e_i) =
            crate::game::expected_pair(&m).map_err(|e| LearnError::from_game("P", e))?; // eq. 5
        let (leader, _) = crate::game::leader_action(&m, b, m.get(e_p, e_i))
            .map_err(|e| LearnError::from_game("P", e))?; // eq. 6
        let rng = &mut self.experience.explore_rng;
        let a_p = explore(rng, epsilon, self.n_p, leader);
        let a_i = explore(rng, epsilon, self.n_i, b);
        Ok([a_p, a_i])
    }

    fn explain(&mut self, obs: [&[f32]; 2]) -> Result<Decision, LearnError> {
        let (decision, q_p, q_i) = self.decide(obs)?;
        Ok(Decision::Slicc { q_p, q_i, decision })
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        // Lines 9-12 on line 8's minibatch.
        self.compute_targets(batch)?;
        self.fit_targets(batch)
    }

    fn parts(&self) -> Parts<'_> {
        Parts::of(&self.nets, &self.experience)
    }

    fn parts_mut(&mut self) -> PartsMut<'_> {
        PartsMut::of(&mut self.nets, &mut self.experience)
    }
}
