//! GT-RL / Nash-DQN, the game-theoretic baseline of the authors' earlier work (Ding, Koh et
//! al., AAMAS 2020, arXiv 2003.09540; Nash-Q of Hu and Wellman, 2003, with deep networks):
//! both robots learn payoffs over the joint action, P `Q^P(o^P, u^P, u^I)` and I
//! `Q^I(o^I, u^P, u^I)` (from its own observation), and every step is the bimatrix game
//! `(Q^P, Q^I)` solved for a Nash equilibrium (`game::nash`: the pure equilibrium of largest
//! total payoff, else the one Lemke-Howson reaches). With `(x, y)` the equilibrium at the next
//! observations under the target networks:
//!
//! ```text
//! ℓ^P = r^P + γ xᵀ Q^P(o^P', ·, ·) y
//! ℓ^I = r^I + γ xᵀ Q^I(o^I', ·, ·) y
//! ```
//!
//! Each robot plays its most probable action of the equilibrium at the current observations,
//! exploring with probability ε. Executing this needs both tables in one place (I's or P's
//! sent to the other), unlike SLiCC's one-way message.

use super::config::LearnConfig;
use super::experience::{Experience, joint_columns};
use super::learner::{Decision, LearnError, LearnStats, Learner, LearnerKind, explore};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;
use crate::game::{Equilibrium, NashSolver};

/// The Nash-DQN learner.
#[derive(Debug, Clone)]
pub struct NashDqn {
    config: LearnConfig,
    n_i: usize,
    /// `[Q^P, Q^I]`, both over the joint action.
    nets: [QNetwork; 2],
    experience: Experience,
    solver: NashSolver,
    /// The equilibrium values `xᵀ Q^k y` at each row's next observations.
    next_value: [Vec<f32>; 2],
    targets: [Vec<f32>; 2],
    joint_cols: Vec<usize>,
}

impl NashDqn {
    /// A new learner for agents `[P, I]`, all randomness from `seed`.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let (n_p, n_i) = (agents[0].action_count, agents[1].action_count);
        let specs = [NetworkSpec::joint("P", 0), NetworkSpec::joint("I", 1)];
        let (nets, experience) = parts::build(config, agents, seed, specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            n_i,
            nets,
            experience,
            solver: NashSolver::new(n_p, n_i),
            next_value: [vec![0.0; b], vec![0.0; b]],
            targets: [vec![0.0; b], vec![0.0; b]],
            joint_cols: vec![0; b],
        }
    }

    /// The equilibrium at one observation pair, with the tables it was solved on:
    /// `(equilibrium, Q^P, Q^I)`, both tables row-major `n_P x n_I`.
    pub fn decide(
        &mut self,
        obs: [&[f32]; 2],
    ) -> Result<(Equilibrium, Vec<f32>, Vec<f32>), LearnError> {
        let [p, i] = &mut self.nets;
        let (q_p, q_i) = (p.q_values(obs[0]), i.q_values(obs[1]));
        let e = self
            .solver
            .solve(q_p, q_i)
            .map_err(|e| LearnError::from_game("P", e))?
            .clone();
        Ok((e, q_p.to_vec(), q_i.to_vec()))
    }

    /// The targets `ℓ^P`, `ℓ^I` of every row of `batch`; read them with
    /// [`NashDqn::targets`].
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        let (bsz, gamma) = (batch.len, self.config.gamma as f32);
        let [p, i] = &mut self.nets;
        let q_p = p.next_values(&batch.next_obs[0], bsz);
        let q_i = i.next_values(&batch.next_obs[1], bsz);
        let table = q_p.len() / bsz.max(1);
        for r in 0..bsz {
            let rows = r * table..(r + 1) * table;
            let e = self
                .solver
                .solve(&q_p[rows.clone()], &q_i[rows])
                .map_err(|e| LearnError::from_game("P", e))?;
            self.next_value[0][r] = e.value_p as f32; // xᵀ Q^P(o^P') y
            self.next_value[1][r] = e.value_i as f32; // xᵀ Q^I(o^I') y
        }
        for k in 0..2 {
            let (r, done) = (&batch.rewards[k], &batch.terminated);
            td_targets(r, done, &self.next_value[k], gamma, &mut self.targets[k]);
        }
        Ok(())
    }

    /// The targets `(ℓ^P, ℓ^I)` of the last [`NashDqn::compute_targets`].
    pub fn targets(&self) -> (&[f32], &[f32]) {
        (&self.targets[0], &self.targets[1])
    }
}

impl Learner for NashDqn {
    fn kind(&self) -> LearnerKind {
        LearnerKind::NashDqn
    }

    fn act(&mut self, obs: [&[f32]; 2], epsilon: f64) -> Result<[usize; 2], LearnError> {
        let [p, i] = &mut self.nets;
        let (q_p, q_i) = (p.q_values(obs[0]), i.q_values(obs[1]));
        let e = self
            .solver
            .solve(q_p, q_i)
            .map_err(|e| LearnError::from_game("P", e))?;
        let (a_p, a_i) = e.joint();
        let rng = &mut self.experience.explore_rng;
        Ok([
            explore(rng, epsilon, e.row.len(), a_p),
            explore(rng, epsilon, e.col.len(), a_i),
        ])
    }

    fn explain(&mut self, obs: [&[f32]; 2]) -> Result<Decision, LearnError> {
        let (e, q_p, q_i) = self.decide(obs)?;
        Ok(Decision::Nash {
            joint: e.joint(),
            q_p,
            q_i,
            row: e.row,
            col: e.col,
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
