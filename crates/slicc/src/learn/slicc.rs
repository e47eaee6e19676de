//! SLiCC, paper Algorithm 1. P learns a payoff matrix `Q^P(o^P, u^P, u^I)` (output
//! `n_I * u^P + u^I`), I a payoff vector `Q^I(o^I, u^I)`; every step is the Stackelberg stage
//! game of eqs. 5-7, and each network is fitted to its own target (eqs. 10-12). With k
//! followers (`env.followers`) each follower has its own `Q^I_j`, and P's table covers the
//! joint action of all robots (`game::team`).

use super::config::{FollowerSource, LeaderChoice, LearnConfig};
use super::decision::{Decision, Fact, FactValue, Table};
use super::experience::{Experience, joint_columns};
use super::learner::{LearnError, LearnStats, Learner, LearnerKind, explore};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::env::AgentSpec;
use crate::game::team::{self, split_index};
use crate::game::{PayoffMatrix, StackelbergDecision, solve};

// Named as a variant, as `LearnerKind` was an enum: `LearnerKind::Slicc` reads on.
#[allow(non_upper_case_globals)]
impl LearnerKind {
    /// SLiCC: Stackelberg stage game between P's joint table and the followers' Q-vectors.
    pub const Slicc: Self = Self::new("slicc");
}

/// The SLiCC learner: prosocial P and introspective I (or I_1 .. I_k).
#[derive(Debug, Clone)]
pub struct Slicc {
    config: LearnConfig,
    n_p: usize,
    /// Each follower's action count `n_j`.
    follower_counts: Vec<usize>,
    /// Every agent's action count, `[n_P, n_1, .., n_k]`.
    counts: Vec<usize>,
    /// `Π n_j`: the columns of P's table, one per joint action of the followers.
    columns: usize,
    /// `[Q^P, Q^I]` (`[Q^P, Q^I_1, .., Q^I_k]`).
    nets: Vec<QNetwork>,
    experience: Experience,
    next_max_p: Vec<f32>,
    /// Per follower, `max_u Q^I_j(o^I_j', u)` of each row.
    next_max_i: Vec<Vec<f32>>,
    /// Per follower, `F^I_j(o^I_j')` of each row (eq. 12).
    follower_next: Vec<Vec<usize>>,
    /// Per row, the followers' joint column `c(F^I_1, .., F^I_k)` of P's table.
    follower_column: Vec<usize>,
    targets_p: Vec<f32>,
    /// Per follower, `ℓ^I_j` of each row.
    targets_i: Vec<Vec<f32>>,
    joint_cols: Vec<usize>,
    /// The followers' best responses of the last [`Learner::act`].
    responses: Vec<usize>,
    /// P's outputs against the responses, `n_P (Π n_j) u + c` for every u
    /// (`learn.leader_choice = "best_reply"`).
    reply_cols: Vec<usize>,
    /// Their values.
    reply_values: Vec<f32>,
}

impl Slicc {
    /// A new learner for agents `[P, I]` (`[P, I_1, .., I_k]`), all randomness from `seed`.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let n_p = agents[0].action_count;
        let follower_counts: Vec<usize> = agents[1..].iter().map(|a| a.action_count).collect();
        let followers = follower_counts.len();
        // Algorithm 1, line 1: P outputs |A^P| x |A^I| (x |A^I_2| ..), each I outputs |A^I|.
        let mut specs = vec![NetworkSpec::joint("P", 0)];
        specs.extend((1..agents.len()).map(|k| NetworkSpec::own(agents[k].name, k)));
        let (nets, experience) = parts::build_all(config, agents, seed, &specs);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            n_p,
            columns: follower_counts.iter().product(),
            counts: agents.iter().map(|a| a.action_count).collect(),
            follower_counts,
            nets,
            experience,
            next_max_p: vec![0.0; b],
            next_max_i: vec![vec![0.0; b]; followers],
            follower_next: vec![vec![0; b]; followers],
            follower_column: vec![0; b],
            targets_p: vec![0.0; b],
            targets_i: vec![vec![0.0; b]; followers],
            joint_cols: vec![0; b],
            responses: vec![0; followers],
            reply_cols: vec![0; n_p],
            reply_values: vec![0.0; n_p],
        }
    }

    /// The stage game at one observation, without exploration (eqs. 5-7), plus the payoffs it
    /// was solved on: `(decision, Q^P (n_P x Π n_j, row-major), [Q^I_j])`, and each
    /// follower's best response (the decision's column, split).
    #[allow(clippy::type_complexity)]
    pub fn decide(
        &mut self,
        obs: &[&[f32]],
    ) -> Result<(StackelbergDecision, Vec<f32>, Vec<Vec<f32>>), LearnError> {
        let (p, followers) = self.nets.split_first_mut().expect("P's network");
        let q_p = p.q_values(obs[0]).to_vec();
        let q_i: Vec<Vec<f32>> = followers
            .iter_mut()
            .zip(&obs[1..])
            .map(|(net, o)| net.q_values(o).to_vec())
            .collect();
        let m = PayoffMatrix::new(&q_p, self.n_p, self.columns)
            .map_err(|e| LearnError::from_game("P", e))?;
        let d = if q_i.len() == 1 {
            solve(&m, &q_i[0]).map_err(|e| LearnError::from_game("P", e))?
        } else {
            let views: Vec<&[f32]> = q_i.iter().map(Vec::as_slice).collect();
            team::solve(&m, &views, &mut self.responses)
                .map_err(|e| LearnError::from_game("P", e))?
        };
        Ok((d, q_p, q_i))
    }

    /// Algorithm 1, lines 9-10, for every row of `batch`; read them with [`Slicc::targets`].
    ///
    /// ```text
    /// F^I(o^I') = argmax_u Q^I(o^I', u)               (eq. 12)
    /// ℓ^P = r^P + γ max_u Q^P(o^P', u, F^I(o^I'))     (eq. 10)
    /// ℓ^I = r^I + γ max_u Q^I(o^I', u)                (eq. 11)
    /// ```
    /// and the reward alone on a terminal transition. With k followers each has its own
    /// `F^I_j` and `ℓ^I_j`, and P's target takes the column of all of them:
    /// `ℓ^P = r^P + γ max_u Q^P(o^P', u, F^I_1(o^I_1'), .., F^I_k(o^I_k'))`.
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        let (n_p, gamma) = (self.n_p, self.config.gamma as f32);
        let (p, followers) = self.nets.split_first_mut().expect("P's network");
        for (j, net) in followers.iter_mut().enumerate() {
            let agent = j + 1;
            // max_u Q^I(o^I', u) of eq. 11; F^I of eq. 12 is its argmax (I's target network),
            // or the argmax of I's online network (`learn.follower_source = "online"`).
            let (max_i, f_i) = (&mut self.next_max_i[j], &mut self.follower_next[j]);
            match self.config.follower_source {
                FollowerSource::Target => net.next_max(batch, agent, max_i, Some(f_i))?,
                FollowerSource::Online => {
                    net.next_max(batch, agent, max_i, None)?;
                    net.online_argmax(&batch.next_obs[agent], batch.len, f_i)?;
                }
            }
        }
        // The followers' joint column of each row (for one follower, F^I itself).
        joint_columns(
            &self.follower_next,
            &self.follower_counts,
            &mut self.follower_column,
        );
        // max_u Q^P(o^P', u, F^I(o^I')) of eq. 10: only P's outputs in that column.
        let columns = self.columns;
        let column = |f_i: usize, u: usize| columns * u + f_i;
        let (max_p, f_i) = (&mut self.next_max_p, &self.follower_column);
        p.next_max_over(batch, 0, f_i, n_p, column, max_p)?;
        let (r, done) = (&batch.rewards, &batch.terminated);
        td_targets(&r[0], done, &self.next_max_p, gamma, &mut self.targets_p);
        for (j, targets) in self.targets_i.iter_mut().enumerate() {
            td_targets(&r[j + 1], done, &self.next_max_i[j], gamma, targets);
        }
        Ok(())
    }

    /// The targets `(ℓ^P, ℓ^I)` of the last [`Slicc::compute_targets`] (`ℓ^I` of the first
    /// follower; [`Slicc::follower_targets`] has every follower's).
    pub fn targets(&self) -> (&[f32], &[f32]) {
        (&self.targets_p, &self.targets_i[0])
    }

    /// Each follower's `ℓ^I_j` of the last [`Slicc::compute_targets`].
    pub fn follower_targets(&self) -> &[Vec<f32>] {
        &self.targets_i
    }

    /// Line 12: one gradient step of `(ℓ^k - Q^k)²` for each network, `Q^P` at the joint
    /// action taken (`n_I a^P + a^I`, with k followers `game::team`'s index), each `Q^I` at
    /// its follower's action.
    fn fit_targets(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        let (bsz, a) = (batch.len, &batch.actions);
        let mut stats = LearnStats::default();
        let (p, followers) = self.nets.split_first_mut().expect("P's network");
        joint_columns(a, &self.counts, &mut self.joint_cols);
        stats.losses[0] = Some(p.fit(&batch.obs[0], bsz, &self.joint_cols, &self.targets_p)?);
        for (j, net) in followers.iter_mut().enumerate() {
            let k = j + 1;
            stats.losses[k] = Some(net.fit(&batch.obs[k], bsz, &a[k], &self.targets_i[j])?);
        }
        Ok(stats)
    }
}

impl Learner for Slicc {
    fn kind(&self) -> LearnerKind {
        LearnerKind::Slicc
    }

    fn act(
        &mut self,
        obs: &[&[f32]],
        epsilon: f64,
        actions: &mut [usize],
    ) -> Result<(), LearnError> {
        // Algorithm 1, lines 5-6: the stage game, then each agent epsilon-greedily.
        let (p, followers) = self.nets.split_first_mut().expect("P's network");
        let mut column = 0;
        for ((net, o), (b, &n)) in followers
            .iter_mut()
            .zip(&obs[1..])
            .zip(self.responses.iter_mut().zip(&self.follower_counts))
        {
            let name = net.name();
            let q_i = net.q_values(o);
            *b = crate::game::best_response(q_i).map_err(|e| LearnError::from_game(name, e))?; // eq. 7
            column = column * n + *b;
        }
        let leader = match self.config.leader_choice {
            LeaderChoice::Eq6 => {
                let q_p = p.q_values(obs[0]);
                let m = PayoffMatrix::new(q_p, self.n_p, self.columns)
                    .map_err(|e| LearnError::from_game("P", e))?;
                // Eqs. 5-6 against the followers' column.
                crate::game::leader_decision(&m, column)
                    .map_err(|e| LearnError::from_game("P", e))?
                    .leader
            }
            LeaderChoice::BestReply => {
                // Eq. 6 as P's best reply: only the column of the followers' responses.
                for (u, c) in self.reply_cols.iter_mut().enumerate() {
                    *c = self.columns * u + column;
                }
                p.q_values_at(obs[0], &self.reply_cols, &mut self.reply_values);
                crate::game::argmax(&self.reply_values, "Q^P")
                    .map_err(|e| LearnError::from_game("P", e))?
            }
        };
        let rng = &mut self.experience.explore_rng;
        actions[0] = explore(rng, epsilon, self.n_p, leader);
        for (k, (&b, &n)) in self.responses.iter().zip(&self.follower_counts).enumerate() {
            actions[k + 1] = explore(rng, epsilon, n, b);
        }
        Ok(())
    }

    fn explain(&mut self, obs: &[&[f32]]) -> Result<Decision, LearnError> {
        let (d, q_p, q_i) = self.decide(obs)?;
        let mut expected = vec![d.expected.0; 1 + q_i.len()];
        split_index(d.expected.1, &self.follower_counts, &mut expected[1..]);
        let mut responses = vec![0; q_i.len()];
        split_index(d.best_response, &self.follower_counts, &mut responses);
        let columns = self.columns;
        let at = |(u, c): (usize, usize)| q_p[u * columns + c];
        let reason = format!(
            "Q^P {:.4} where played, {:.4} at the expected joint action",
            at((d.leader, d.best_response)),
            at(d.expected)
        );
        let gap = Fact::new(
            "gap",
            "eq. 6  its gap |Q^P(a^P, b) - Q^P(expected)|",
            FactValue::Number(d.gap),
        );
        let leader = Fact::new(
            "leader_action",
            "eq. 6  P's action a^P",
            FactValue::Action(d.leader),
        );
        let (tables, facts) = if q_i.len() == 1 {
            let tables = vec![
                Table::joint(
                    "q_p",
                    "Q^P(o^P, a^P, a^I)  (rows: P's action, columns: I's; * = expected pair, eq. 5)",
                    &q_p,
                    columns,
                    d.expected,
                ),
                Table::actions(
                    "q_i",
                    "Q^I(o^I, a^I)  (* = best response, eq. 7)",
                    q_i[0].clone(),
                    d.best_response,
                ),
            ];
            let pair = vec![d.expected.0, d.expected.1];
            let facts = vec![
                Fact::new(
                    "expected_pair",
                    "eq. 5  P's expected pair (a^P_e, a^I_e)",
                    FactValue::Actions(pair),
                ),
                Fact::new(
                    "best_response",
                    "eq. 7  I's best response a^I",
                    FactValue::Action(d.best_response),
                ),
                leader,
                gap,
            ];
            (tables, facts)
        } else {
            // Q^P(o^P, u, b_1, .., b_k) for every u: the column eq. 6 searches.
            let slice = (0..self.n_p).map(|u| at((u, d.best_response))).collect();
            let tables = vec![
                Table::per_agent(
                    "q_i",
                    "each follower's Q^j(o^j, a)  (* = best response, eq. 7)",
                    1,
                    q_i,
                    &responses,
                ),
                Table::actions(
                    "p_slice",
                    "Q^P(o^P, a^P, b_1..b_k)  (P's slice against the best responses; * = played, eq. 6)",
                    slice,
                    d.leader,
                ),
                Table::flat(
                    "q_p",
                    "Q^P(o^P, a^P, a^1..a^k)  (index game::team::joint_index; * = expected, eq. 5)",
                    q_p.clone(),
                    d.expected.0 * columns + d.expected.1,
                ),
            ];
            let facts = vec![
                Fact::new(
                    "expected",
                    "eq. 5  P's expected joint action",
                    FactValue::Actions(expected),
                ),
                Fact::new(
                    "best_responses",
                    "eq. 7  the followers' best responses",
                    FactValue::Actions(responses.clone()),
                ),
                leader,
                gap,
            ];
            (tables, facts)
        };
        Ok(Decision {
            learner: LearnerKind::Slicc.name(),
            joint: [&[d.leader][..], &responses].concat(),
            tables,
            facts,
            reason,
        })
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
