//! VDN, value decomposition (Sunehag et al., AAMAS 2018): the team's value is the sum of the
//! robots' own, each over its own action and observation, learnt from the team reward `r^g`
//! (`env.reward = "global"`):
//!
//! ```text
//! Q_tot(o, a) = Q^P(o^P, a^P) + Q^I(o^I, a^I)
//! ℓ = r^g + γ (max_u Q^P(o^P', u) + max_u Q^I(o^I', u))     (the max of a sum of separate terms)
//! loss(ℓ - Q_tot(o, a))
//! ```
//!
//! The loss's gradient for each network is that of `loss((ℓ - Q^other) - Q^k)` with the other
//! network's value held at its current one, so each network takes its own step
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
    /// `[Q^P, Q^I]`, each over its robot's own actions.
    nets: [QNetwork; 2],
    experience: Experience,
    next_max: [Vec<f32>; 2],
    next_total: Vec<f32>,
    targets: Vec<f32>,
    /// `Q^P(o^P, a^P)` of the online network before the update.
    taken_p: Vec<f32>,
    /// `ℓ - Q^other(o, a^other)`, each network's own target.
    own_targets: Vec<f32>,
}

impl Vdn {
    /// A new learner for agents `[P, I]`, all randomness from `seed`.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let specs = [NetworkSpec::own("P", 0), NetworkSpec::own("I", 1)];
        let (nets, experience) = parts::build(config, agents, seed, specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            nets,
            experience,
            next_max: [vec![0.0; b], vec![0.0; b]],
            next_total: vec![0.0; b],
            targets: vec![0.0; b],
            taken_p: vec![0.0; b],
            own_targets: vec![0.0; b],
        }
    }

    /// The team target `ℓ` of every row of `batch`; read it with [`Vdn::targets`].
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        for (k, net) in self.nets.iter_mut().enumerate() {
            net.next_max(batch, k, &mut self.next_max[k], None)?; // max_u Q^k(o^k', u)
        }
        for (t, (p, i)) in self
            .next_total
            .iter_mut()
            .zip(self.next_max[0].iter().zip(&self.next_max[1]))
        {
            *t = p + i;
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
        let mut decisions = parts::own_decisions(&mut self.nets, obs)?.into_iter();
        let (Some((a_p, q_p)), Some((a_i, q_i))) = (decisions.next(), decisions.next()) else {
            unreachable!("VDN has two networks")
        };
        let reason = format!("Q_tot = Q^P + Q^I = {:.4}", q_p[a_p] + q_i[a_i]);
        Ok(Decision {
            learner: LearnerKind::Vdn.name(),
            joint: vec![a_p, a_i],
            tables: vec![
                Table::actions("q_p", "Q^P(o^P, a^P)  (* = greedy on its term)", q_p, a_p),
                Table::actions("q_i", "Q^I(o^I, a^I)  (* = greedy on its term)", q_i, a_i),
            ],
            facts: vec![],
            reason,
        })
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        self.compute_targets(batch)?;
        let (bsz, obs, a) = (batch.len, &batch.obs, &batch.actions);
        let [p, i] = &mut self.nets;
        // Each network's target is ℓ minus the other's current Q at its action. P's comes
        // first; I's is what I's own fit evaluates before its step.
        p.online_values_at(&obs[0], bsz, &a[0], &mut self.taken_p);
        let minus = |other: &[f32], out: &mut [f32]| {
            for (t, (l, q)) in out.iter_mut().zip(self.targets.iter().zip(other)) {
                *t = l - q;
            }
        };
        minus(&self.taken_p, &mut self.own_targets);
        let loss_i = i.fit(&obs[1], bsz, &a[1], &self.own_targets)?;
        minus(i.fitted_values(), &mut self.own_targets);
        let loss_p = p.fit(&obs[0], bsz, &a[0], &self.own_targets)?;
        Ok(LearnStats {
            losses: [Some(loss_p), Some(loss_i), None, None],
        })
    }

    fn parts(&self) -> Parts<'_> {
        Parts::of(&self.nets, &self.experience)
    }

    fn parts_mut(&mut self) -> PartsMut<'_> {
        PartsMut::of(&mut self.nets, &mut self.experience)
    }
}
