//! A [`Decision`] as JSON: what `slicc inspect --json` prints and what the Python package's
//! `Policy.decide` returns, so both say the same thing in the same words.

use serde_json::{Value, json};

use super::learner::Decision;
use crate::env::ActionSet;

impl Decision {
    /// P's payoffs against the followers' best responses, `Q^P(o^P, u, b_1, .., b_k)` for
    /// every action `u` of P: the row eq. 6 searches. `None` for other learners than SLiCC.
    pub fn leader_slice(&self, actions: usize) -> Option<Vec<f32>> {
        let Self::Slicc { q_p, decision, .. } = self else {
            return None;
        };
        let columns = q_p.len() / actions;
        Some(
            (0..actions)
                .map(|u| q_p[u * columns + decision.best_response])
                .collect(),
        )
    }

    /// The decision's tables and reasoning, keyed as `slicc inspect --json` prints them.
    ///
    /// For the pair (`agents` = `["P", "I"]`): `q_p` as rows of P's actions (SLiCC,
    /// Nash-DQN, Bi-DQN) and each learner's own fields (SLiCC: `q_i`, `expected_pair`,
    /// `best_response`, `leader_action`, `gap`). For a team (more than one follower), the
    /// joint tables are flat (index `game::team::joint_index`), with `best_responses` and
    /// `p_slice` ([`Decision::leader_slice`]) and `agents`. Every decision has `learner`,
    /// `joint_action` and `action_names`.
    pub fn to_json(&self, agents: &[&str], actions: &ActionSet) -> Value {
        let n = actions.count();
        let names = (0..n).map(|k| actions.name(k)).collect();
        self.to_json_named(agents, n, names)
    }

    /// [`Decision::to_json`] for a task of the user's own: `columns` is a follower's action
    /// count (the columns of P's pair table), `action_names` the actions' names (their
    /// indices, for a task that has no names).
    pub fn to_json_named(
        &self,
        agents: &[&str],
        columns: usize,
        action_names: Vec<String>,
    ) -> Value {
        let n = columns;
        let mut v = if agents.len() > 2 {
            self.team_json(n)
        } else {
            self.pair_json(n)
        };
        if agents.len() > 2 {
            v["agents"] = json!(agents);
        }
        v["joint_action"] = json!(self.joint());
        v["action_names"] = json!(action_names);
        v
    }

    fn pair_json(&self, n: usize) -> Value {
        let rows = |q: &[f32]| q.chunks(n).map(<[f32]>::to_vec).collect::<Vec<_>>();
        match self {
            Self::Slicc {
                q_p, q_i, decision, ..
            } => json!({
                "learner": "slicc",
                "q_p": rows(q_p),
                "q_i": q_i[0],
                "expected_pair": [decision.expected.0, decision.expected.1],
                "best_response": decision.best_response,
                "leader_action": decision.leader,
                "gap": decision.gap,
            }),
            Self::Centralized { q, .. } => json!({ "learner": "centralized", "q": rows(q) }),
            Self::Independent { q, .. } => json!({
                "learner": "independent",
                "q_p": q[0],
                "q_i": q[1],
            }),
            Self::Nash {
                q_p, q_i, row, col, ..
            } => json!({
                "learner": "nash_dqn",
                "q_p": rows(q_p),
                "q_i": rows(q_i),
                "strategy_p": row,
                "strategy_i": col,
            }),
            Self::BiLevel {
                q_p,
                q_i,
                responses,
                ..
            } => json!({
                "learner": "bi_dqn",
                "q_p": rows(q_p),
                "q_i": rows(q_i),
                "responses": responses,
            }),
            Self::Vdn { q_p, q_i, .. } => json!({ "learner": "vdn", "q_p": q_p, "q_i": q_i }),
            Self::Scripted { .. } => json!({ "learner": "scripted" }),
        }
    }

    fn team_json(&self, n: usize) -> Value {
        match self {
            Self::Slicc {
                q_p,
                q_i,
                decision: d,
                expected,
                responses,
            } => json!({
                "learner": "slicc",
                "q_p": q_p,
                "q_i": q_i,
                "expected": expected,
                "best_responses": responses,
                "p_slice": self.leader_slice(n),
                "leader_action": d.leader,
                "gap": d.gap,
            }),
            Self::Centralized { q, .. } => json!({ "learner": "centralized", "q": q }),
            Self::Independent { q, .. } => json!({ "learner": "independent", "q": q }),
            // Nash-DQN, Bi-DQN and VDN refuse teams (`LearnerKind::supports_followers`).
            other => other.pair_json(n),
        }
    }
}
