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
//! The learner is [`JointTables`] with this rule. Each robot plays its most probable action of
//! the equilibrium at the current observations, exploring with probability ε. Executing this needs both tables in one place (I's or P's
//! sent to the other), unlike SLiCC's one-way message.

use super::decision::{Decision, Fact, FactValue, Table};
use super::joint_tables::{JointRule, JointTables, RuleChoice};
use super::learner::{LearnError, LearnerKind};
use crate::game::{Equilibrium, GameError, NashSolver};

// Named as a variant, as `LearnerKind` was an enum: `LearnerKind::NashDqn` reads on.
#[allow(non_upper_case_globals)]
impl LearnerKind {
    /// GT-RL / Nash-DQN: joint-action payoffs of both robots, a Nash equilibrium per step.
    pub const NashDqn: Self = Self::new("nash-dqn");
}

/// The Nash-DQN learner.
pub type NashDqn = JointTables<NashRule>;

/// A Nash equilibrium of the two tables (`game::nash`'s selection rule); the values are
/// `xᵀ Q^P y` and `xᵀ Q^I y`.
#[derive(Debug, Clone)]
pub struct NashRule {
    solver: NashSolver,
}

impl JointRule for NashRule {
    const KIND: LearnerKind = LearnerKind::NashDqn;

    fn new(n_p: usize, n_i: usize) -> Self {
        Self {
            solver: NashSolver::new(n_p, n_i),
        }
    }

    fn choose(&mut self, q_p: &[f32], q_i: &[f32]) -> Result<RuleChoice, GameError> {
        let e = self.solver.solve(q_p, q_i)?;
        Ok(RuleChoice {
            joint: e.joint(),
            values: [e.value_p as f32, e.value_i as f32], // xᵀ Q^P y, xᵀ Q^I y
        })
    }

    fn follower(&self, _leader: usize, choice: &RuleChoice) -> usize {
        choice.joint.1 // I plays its part of the equilibrium, whatever P played
    }

    fn explain(&mut self, q_p: Vec<f32>, q_i: Vec<f32>) -> Result<Decision, GameError> {
        let e = self.solver.solve(&q_p, &q_i)?;
        let (joint, n_i) = (e.joint(), e.col.len());
        let title = "Q^P(o^P, a^P, a^I)  (rows: P's action, columns: I's; * = played)";
        Ok(Decision {
            learner: Self::KIND.name(),
            joint: vec![joint.0, joint.1],
            tables: vec![
                Table::joint("q_p", title, &q_p, n_i, joint),
                Table::joint("q_i", "Q^I(o^I, a^P, a^I)", &q_i, n_i, joint),
            ],
            facts: vec![
                Fact::new(
                    "strategy_p",
                    "Nash equilibrium, P's strategy",
                    FactValue::Strategy(e.row.clone()),
                ),
                Fact::new(
                    "strategy_i",
                    "Nash equilibrium, I's strategy",
                    FactValue::Strategy(e.col.clone()),
                ),
            ],
            reason: "each robot's most probable action".into(),
        })
    }
}

impl NashDqn {
    /// The equilibrium at one observation pair, with the tables it was solved on:
    /// `(equilibrium, Q^P, Q^I)`, both tables row-major `n_P x n_I`.
    pub fn decide(
        &mut self,
        obs: &[&[f32]],
    ) -> Result<(Equilibrium, Vec<f32>, Vec<f32>), LearnError> {
        let (_, q_p, q_i) = self.tables(obs)?;
        Ok((self.rule().solver.last().clone(), q_p, q_i))
    }
}
