//! VDN, value decomposition (Sunehag et al., AAMAS 2018): the team's value is the sum of the
//! robots' own, each over its own action and observation, learnt from the team reward `r^g`
//! (`env.reward = "global"`):
//!
//! ```text
//! Q_tot(o, a) = Q^P(o^P, a^P) + Q^I(o^I, a^I)                 (+ Σ_j Q^I_j with k followers)
//! ℓ = r^g + γ (max_u Q^P(o^P', u) + max_u Q^I(o^I', u))     (+ Σ_j max_u Q^I_j(o^I_j', u))
//! loss(ℓ - Q_tot(o, a))
//! ```
//!
//! The loss's gradient for each network is that of `loss((ℓ - Q^others) - Q^k)` with the other
//! networks' values held at their current ones, so each network takes its own step
//! (`QNetwork::fit`) on that target; with `learn.grad_clip` each network's gradient is clipped
//! on its own, not the pair's together. Each robot acts greedily on its own `Q^k`, so
//! execution needs no message at all.

use super::config::LearnConfig;
use super::decision::{Decision, Table};
use super::experience::Experience;
use super::learner::{LearnError, LearnStats, Learner, LearnerKind};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;

// Named as a variant, as `LearnerKind` was an enum: `LearnerKind::Vdn` reads on.
#[allow(non_upper_case_globals)]
impl LearnerKind {
    /// VDN: the team value as the sum of the robots' own, on the global reward.
    pub const Vdn: Self = Self::new("vdn");
}

/// The VDN learner.
#[derive(Debug, Clone)]
pub struct Vdn {
    config: LearnConfig,
    /// `[Q^P, Q^I]` (`[Q^P, Q^I_1, .., Q^I_k]`), each over its robot's own actions.
    nets: Vec<QNetwork>,
    experience: Experience,
    next_max: Vec<f32>,
    next_total: Vec<f32>,
    targets: Vec<f32>,
    /// Each network's online `Q^k(o^k, a^k)` before the update.
    taken: Vec<Vec<f32>>,
    /// `ℓ - Σ_{m ≠ k} Q^m(o^m, a^m)`, network k's own target.
    own_targets: Vec<f32>,
}

impl Vdn {
    /// A new learner for agents `[P, I]` (`[P, I_1, .., I_k]`), all randomness from `seed`.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let specs: Vec<NetworkSpec> = if agents.len() == 2 {
            vec![NetworkSpec::own("P", 0), NetworkSpec::own("I", 1)]
        } else {
            (0..agents.len())
                .map(|k| NetworkSpec::own(agents[k].name, k))
                .collect()
        };
        let (nets, experience) = parts::build_all(config, agents, seed, &specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            taken: vec![vec![0.0; b]; nets.len()],
            nets,
            experience,
            next_max: vec![0.0; b],
            next_total: vec![0.0; b],
            targets: vec![0.0; b],
            own_targets: vec![0.0; b],
        }
    }

    /// The team target `ℓ` of every row of `batch`; read it with [`Vdn::targets`].
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        for (k, net) in self.nets.iter_mut().enumerate() {
            net.next_max(batch, k, &mut self.next_max, None)?; // max_u Q^k(o^k', u)
            if k == 0 {
                self.next_total.copy_from_slice(&self.next_max);
            } else {
                for (t, m) in self.next_total.iter_mut().zip(&self.next_max) {
                    *t += m;
                }
            }
        }
        // r^g is every agent's reward under env.reward = "global".
        let (r, done, gamma) = (
            &batch.rewards[0],
            &batch.terminated,
            self.config.gamma as f32,
        );
        td_targets(r, done, &self.next_total, gamma, &mut self.targets);
        Ok(())
    }

    /// The team targets `ℓ` of the last [`Vdn::compute_targets`].
    pub fn targets(&self) -> &[f32] {
        &self.targets
    }
}

impl Learner for Vdn {
    fn kind(&self) -> LearnerKind {
        LearnerKind::Vdn
    }

    fn act(
        &mut self,
        obs: &[&[f32]],
        epsilon: f64,
        actions: &mut [usize],
    ) -> Result<(), LearnError> {
        let rng = &mut self.experience.explore_rng;
        parts::own_actions(&mut self.nets, obs, epsilon, rng, actions) // each robot on its own term
    }

    fn explain(&mut self, obs: &[&[f32]]) -> Result<Decision, LearnError> {
        let (joint, q): (Vec<usize>, Vec<Vec<f32>>) = parts::own_decisions(&mut self.nets, obs)?
            .into_iter()
            .unzip();
        let total: f32 = q.iter().zip(&joint).map(|(q, &a)| q[a]).sum();
        let reason = if joint.len() == 2 {
            format!("Q_tot = Q^P + Q^I = {total:.4}")
        } else {
            format!("Q_tot = Σ_k Q^k = {total:.4}")
        };
        let tables = if joint.len() == 2 {
            let mut q = q.into_iter();
            let (q_p, q_i) = (q.next().unwrap_or_default(), q.next().unwrap_or_default());
            vec![
                Table::actions(
                    "q_p",
                    "Q^P(o^P, a^P)  (* = greedy on its term)",
                    q_p,
                    joint[0],
                ),
                Table::actions(
                    "q_i",
                    "Q^I(o^I, a^I)  (* = greedy on its term)",
                    q_i,
                    joint[1],
                ),
            ]
        } else {
            Table::own_values(q, &joint)
        };
        Ok(Decision {
            learner: LearnerKind::Vdn.name(),
            joint,
            tables,
            facts: vec![],
            reason,
        })
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        self.compute_targets(batch)?;
        let (bsz, obs, a) = (batch.len, &batch.obs, &batch.actions);
        let n = self.nets.len();
        // Each network's target is ℓ minus the others' current Q at their actions, all taken
        // before any step. The last network fits first; its own values are what its fit
        // evaluates before its step. (For the pair: I on ℓ - Q^P, then P on ℓ - Q^I.)
        for k in 0..n - 1 {
            self.nets[k].online_values_at(&obs[k], bsz, &a[k], &mut self.taken[k]);
        }
        let mut stats = LearnStats::default();
        for k in (0..n).rev() {
            self.own_targets.copy_from_slice(&self.targets);
            for (m, values) in self.taken.iter().enumerate() {
                if m != k {
                    for (t, q) in self.own_targets.iter_mut().zip(values) {
                        *t -= q;
                    }
                }
            }
            let loss = self.nets[k].fit(&obs[k], bsz, &a[k], &self.own_targets)?;
            if k == n - 1 {
                self.taken[k].copy_from_slice(self.nets[k].fitted_values());
            }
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
