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
//! lowest index. The learner is [`JointTables`] with this rule. Unlike SLiCC, the follower's choice depends on the leader's action, so
//! executing it needs a message each way (I's responses to P, P's action to I).

use super::decision::{Decision, Fact, FactValue, Table};
use super::joint_tables::{JointRule, JointTables, RuleChoice};
use super::learner::{LearnError, LearnerKind};
use crate::game::{GameError, argmax};

// Named as a variant, as `LearnerKind` was an enum: `LearnerKind::BiDqn` reads on.
#[allow(non_upper_case_globals)]
impl LearnerKind {
    /// Bi-DQN: Bi-level Actor-Critic's leader-follower structure with Q-learning.
    pub const BiDqn: Self = Self::new("bi-dqn");
}

/// The Bi-DQN learner.
pub type BiDqn = JointTables<BiLevelRule>;

/// The leader-follower choice: I's best response to each of P's actions, P's action whose
/// response pays it most; the values are both tables at that pair.
#[derive(Debug, Clone)]
pub struct BiLevelRule {
    n_p: usize,
    n_i: usize,
    /// `BR(u^P)` for each leader action, of the last choice.
    responses: Vec<usize>,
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

impl JointRule for BiLevelRule {
    const KIND: LearnerKind = LearnerKind::BiDqn;

    fn new(n_p: usize, n_i: usize) -> Self {
        Self {
            n_p,
            n_i,
            responses: vec![0; n_p],
        }
    }

    fn choose(&mut self, q_p: &[f32], q_i: &[f32]) -> Result<RuleChoice, GameError> {
        let (a, br) = bilevel_choice(q_p, q_i, self.n_p, self.n_i, &mut self.responses)?;
        let j = a * self.n_i + br;
        Ok(RuleChoice {
            joint: (a, br),
            values: [q_p[j], q_i[j]], // Q^k(o, a^P, BR(a^P))
        })
    }

    fn follower(&self, leader: usize, _choice: &RuleChoice) -> usize {
        // I responds to P's action as played, explored or not.
        self.responses[leader]
    }

    fn explain(&mut self, q_p: Vec<f32>, q_i: Vec<f32>) -> Result<Decision, GameError> {
        let joint = bilevel_choice(&q_p, &q_i, self.n_p, self.n_i, &mut self.responses)?;
        let title = "Q^P(o^P, a^P, a^I)  (rows: P's action, columns: I's; * = played)";
        Ok(Decision {
            learner: Self::KIND.name(),
            joint: vec![joint.0, joint.1],
            tables: vec![
                Table::joint("q_p", title, &q_p, self.n_i, joint),
                Table::joint("q_i", "Q^I(o^I, a^P, a^I)", &q_i, self.n_i, joint),
            ],
            facts: vec![Fact::new(
                "responses",
                "I's best response to each of P's actions",
                FactValue::Responses(self.responses.clone()),
            )],
            reason: "P's action whose response pays it most".into(),
        })
    }
}

impl BiDqn {
    /// The bi-level decision at one observation pair: `(joint action, the follower's response
    /// to each leader action, Q^P, Q^I)`.
    #[allow(clippy::type_complexity)]
    pub fn decide(
        &mut self,
        obs: &[&[f32]],
    ) -> Result<((usize, usize), Vec<usize>, Vec<f32>, Vec<f32>), LearnError> {
        let (choice, q_p, q_i) = self.tables(obs)?;
        Ok((choice.joint, self.rule().responses.clone(), q_p, q_i))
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
