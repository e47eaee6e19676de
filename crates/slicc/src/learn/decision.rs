//! One greedy decision as its learner describes it: named tables and named facts. Each
//! learner fills one in its own `explain`; `slicc inspect` (text and `--json`) and the Python
//! package's `Policy.decide` print any learner's from this file alone, so they say the same
//! thing in the same words and a new learner needs no front-end code.

use serde_json::{Value, json};

use crate::env::ActionSet;

/// One greedy decision with everything that led to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// The learner's name, as configs write it (`"scripted"` for the reference controller).
    pub learner: &'static str,
    /// The joint action played greedily, one entry per agent, P's first.
    pub joint: Vec<usize>,
    /// The Q-values behind it, in the order to print them.
    pub tables: Vec<Table>,
    /// The reasoning from the tables to the joint action, in the order to print it.
    pub facts: Vec<Fact>,
    /// Why this joint action, for the text only (empty when the facts say it).
    pub reason: String,
}

/// How a table's rows read: what `slicc inspect` prints and how JSON nests them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// One row over one agent's actions (JSON: a list).
    Actions,
    /// A pair's joint table: rows P's actions, columns the follower's (JSON: a list of rows).
    Joint,
    /// Row `k` over the own actions of agent `first + k` (JSON: a list of rows).
    PerAgent {
        /// The agent of the first row (0 = P).
        first: usize,
    },
    /// One row over a team's joint action, index `game::team::joint_index`: too long to
    /// print, so the text gives its size and marked value (JSON: a list).
    Flat,
}

/// A named table of Q-values (or any per-action numbers).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Its JSON key (`"q_p"`).
    pub name: &'static str,
    /// Its heading in the text, with what the marks mean.
    pub title: String,
    /// How its rows read.
    pub layout: Layout,
    /// The values, row by row.
    pub rows: Vec<Vec<f32>>,
    /// The `(row, column)` entries the text marks with `*`.
    pub marks: Vec<(usize, usize)>,
}

impl Table {
    /// A vector over one agent's actions, `mark` starred.
    pub fn actions(name: &'static str, title: impl Into<String>, q: Vec<f32>, mark: usize) -> Self {
        Self::of(name, title, Layout::Actions, vec![q], vec![(0, mark)])
    }

    /// A pair's joint table from row-major `q` with `columns` columns, `mark` starred.
    pub fn joint(
        name: &'static str,
        title: impl Into<String>,
        q: &[f32],
        columns: usize,
        mark: (usize, usize),
    ) -> Self {
        let rows = q.chunks(columns).map(<[f32]>::to_vec).collect();
        Self::of(name, title, Layout::Joint, rows, vec![mark])
    }

    /// One row per agent from `first` on, each starring its entry of `marks`.
    pub fn per_agent(
        name: &'static str,
        title: impl Into<String>,
        first: usize,
        rows: Vec<Vec<f32>>,
        marks: &[usize],
    ) -> Self {
        let marks = marks.iter().copied().enumerate().collect();
        Self::of(name, title, Layout::PerAgent { first }, rows, marks)
    }

    /// Each agent's values over its own actions, `joint` its greedy actions (independent
    /// DQN, QMIX): `q_p` and `q_i` for the pair, one `q` row per agent for a team.
    pub fn own_values(mut q: Vec<Vec<f32>>, joint: &[usize]) -> Vec<Self> {
        if joint.len() == 2 {
            let q_i = q.pop().expect("I's Q");
            let q_p = q.pop().expect("P's Q");
            vec![
                Self::actions("q_p", "Q^P(o^P, a^P)  (* = greedy)", q_p, joint[0]),
                Self::actions("q_i", "Q^I(o^I, a^I)  (* = greedy)", q_i, joint[1]),
            ]
        } else {
            let title = "each agent's Q^k(o^k, a)  (* = greedy)";
            vec![Self::per_agent("q", title, 0, q, joint)]
        }
    }

    /// A team's flat joint table, `mark` (a joint index) starred.
    pub fn flat(name: &'static str, title: impl Into<String>, q: Vec<f32>, mark: usize) -> Self {
        Self::of(name, title, Layout::Flat, vec![q], vec![(0, mark)])
    }

    fn of(
        name: &'static str,
        title: impl Into<String>,
        layout: Layout,
        rows: Vec<Vec<f32>>,
        marks: Vec<(usize, usize)>,
    ) -> Self {
        Self {
            name,
            title: title.into(),
            layout,
            rows,
            marks,
        }
    }

    fn to_json(&self) -> Value {
        match self.layout {
            Layout::Actions | Layout::Flat => json!(self.rows[0]),
            Layout::Joint | Layout::PerAgent { .. } => json!(self.rows),
        }
    }
}

/// One step of the reasoning: a named value with its label.
#[derive(Debug, Clone, PartialEq)]
pub struct Fact {
    /// Its JSON key (`"leader_action"`).
    pub name: &'static str,
    /// What it is, in the text (`"eq. 6  P's action a^P"`).
    pub label: String,
    /// Its value.
    pub value: FactValue,
}

impl Fact {
    /// The fact `name` = `value`, labelled `label` in the text.
    pub fn new(name: &'static str, label: impl Into<String>, value: FactValue) -> Self {
        Self {
            name,
            label: label.into(),
            value,
        }
    }
}

/// A fact's value; the text prints actions by name.
#[derive(Debug, Clone, PartialEq)]
pub enum FactValue {
    /// One action.
    Action(usize),
    /// Actions, one per agent (or a joint action's parts).
    Actions(Vec<usize>),
    /// A follower's response to each of P's actions.
    Responses(Vec<usize>),
    /// A number.
    Number(f32),
    /// A mixed strategy: a probability per action.
    Strategy(Vec<f64>),
}

impl FactValue {
    fn to_json(&self) -> Value {
        match self {
            Self::Action(a) => json!(a),
            Self::Actions(a) | Self::Responses(a) => json!(a),
            Self::Number(x) => json!(x),
            Self::Strategy(p) => json!(p),
        }
    }

    fn to_text(&self, name: &dyn Fn(usize) -> String) -> String {
        let names = |a: &[usize]| a.iter().map(|&k| name(k)).collect::<Vec<_>>().join(", ");
        match self {
            Self::Action(a) => name(*a),
            Self::Actions(a) => format!("({})", names(a)),
            Self::Responses(r) => r
                .iter()
                .enumerate()
                .map(|(u, &b)| format!("{} -> {}", name(u), name(b)))
                .collect::<Vec<_>>()
                .join(", "),
            Self::Number(x) => format!("{x:.4}"),
            Self::Strategy(p) => p
                .iter()
                .enumerate()
                .filter(|(_, v)| **v > 0.0)
                .map(|(k, v)| format!("{} {v:.3}", name(k)))
                .collect::<Vec<_>>()
                .join(", "),
        }
    }
}

impl Decision {
    /// The table named `name`.
    pub fn table(&self, name: &str) -> Option<&Table> {
        self.tables.iter().find(|t| t.name == name)
    }

    /// The fact named `name`.
    pub fn fact(&self, name: &str) -> Option<&FactValue> {
        self.facts.iter().find(|f| f.name == name).map(|f| &f.value)
    }

    /// The decision as `slicc inspect --json` prints it: `learner`, every table and fact
    /// under its name, `joint_action`, `action_names`, and for a team (more than two
    /// `agents`) `agents`.
    pub fn to_json(&self, agents: &[&str], actions: &ActionSet) -> Value {
        let names = (0..actions.count()).map(|k| actions.name(k)).collect();
        self.to_json_named(agents, names)
    }

    /// [`Decision::to_json`] for a task of the user's own: `action_names` are the actions'
    /// names (their indices, for a task that has none).
    pub fn to_json_named(&self, agents: &[&str], action_names: Vec<String>) -> Value {
        let mut v = json!({ "learner": self.learner });
        for t in &self.tables {
            v[t.name] = t.to_json();
        }
        for f in &self.facts {
            v[f.name] = f.value.to_json();
        }
        if agents.len() > 2 {
            v["agents"] = json!(agents);
        }
        v["joint_action"] = json!(self.joint);
        v["action_names"] = json!(action_names);
        v
    }

    /// The decision as `slicc inspect` prints it: every table, every fact, then the joint
    /// action played. `agents` are the agents' names, P's first; `name` an action's.
    pub fn to_text(&self, agents: &[&str], name: &dyn Fn(usize) -> String) -> String {
        let mut s = String::new();
        for t in &self.tables {
            s.push('\n');
            s.push_str(&table_text(t, agents, name));
        }
        if !self.facts.is_empty() {
            s.push('\n');
        }
        let width = self.facts.iter().map(|f| f.label.chars().count()).max();
        for f in &self.facts {
            let pad = width.unwrap_or(0) - f.label.chars().count();
            let value = f.value.to_text(name);
            s.push_str(&format!("{}{} = {value}\n", f.label, " ".repeat(pad)));
        }
        let joint: Vec<String> = self.joint.iter().map(|&a| name(a)).collect();
        let reason = if self.reason.is_empty() {
            String::new()
        } else {
            format!("  ({})", self.reason)
        };
        s.push_str(&format!(
            "played: (a^{}) = ({}){reason}\n",
            agents.join(", a^"),
            joint.join(", ")
        ));
        s
    }
}

fn table_text(t: &Table, agents: &[&str], name: &dyn Fn(usize) -> String) -> String {
    let starred = |r: usize, c: usize| t.marks.contains(&(r, c));
    let vector = |r: usize| {
        t.rows[r]
            .iter()
            .enumerate()
            .map(|(c, v)| format!("{}{}={v:.3}", if starred(r, c) { "*" } else { "" }, name(c)))
            .collect::<Vec<_>>()
            .join("  ")
    };
    let mut s = format!("{}\n", t.title);
    match t.layout {
        Layout::Actions => s.push_str(&format!("  {}\n", vector(0))),
        Layout::PerAgent { first } => {
            for r in 0..t.rows.len() {
                let a = agents.get(first + r).copied().unwrap_or("?");
                s.push_str(&format!("  Q^{a}(o^{a}, a)  {}\n", vector(r)));
            }
        }
        Layout::Joint => {
            let columns = t.rows.first().map_or(0, Vec::len);
            s.push_str(&format!("{:>8}", format!("{} \\ {}", agents[0], agents[1])));
            for c in 0..columns {
                s.push_str(&format!("{:>9}", name(c)));
            }
            s.push('\n');
            for (r, row) in t.rows.iter().enumerate() {
                s.push_str(&format!("{:>8}", name(r)));
                for (c, v) in row.iter().enumerate() {
                    let star = if starred(r, c) { "*" } else { " " };
                    s.push_str(&format!("{v:>8.3}{star}"));
                }
                s.push('\n');
            }
        }
        Layout::Flat => {
            let marked: Vec<String> = t
                .marks
                .iter()
                .map(|&(_, c)| format!("{:.4}", t.rows[0][c]))
                .collect();
            s.push_str(&format!(
                "  {} values (all in --json); * = {}\n",
                t.rows[0].len(),
                marked.join(", ")
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a new learner gets for free: its tables and facts in the JSON under their names
    /// and in the text with actions by name, from nothing but its `explain`.
    #[test]
    fn any_learner_s_tables_and_facts_print_without_front_end_code() {
        let d = Decision {
            learner: "new",
            joint: vec![1, 0],
            tables: vec![
                Table::joint("q_p", "Q^P", &[1.0, 2.0, 3.0, 4.0], 2, (1, 0)),
                Table::actions("q_i", "Q^I", vec![0.5, -0.5], 0),
            ],
            facts: vec![Fact::new(
                "mix",
                "a mix",
                FactValue::Strategy(vec![0.0, 1.0]),
            )],
            reason: "because".into(),
        };
        let v = d.to_json_named(&["P", "I"], vec!["a".into(), "b".into()]);
        assert_eq!(v["learner"], "new");
        assert_eq!(v["q_p"], json!([[1.0, 2.0], [3.0, 4.0]]));
        assert_eq!(v["q_i"], json!([0.5, -0.5]));
        assert_eq!(v["mix"], json!([0.0, 1.0]));
        assert_eq!(v["joint_action"], json!([1, 0]));
        assert!(v.get("agents").is_none());
        let text = d.to_text(&["P", "I"], &|k| ["a", "b"][k].to_string());
        assert!(text.contains("   3.000*"), "{text}");
        assert!(text.contains("*a=0.500  b=-0.500"), "{text}");
        assert!(text.contains("a mix = b 1.000"), "{text}");
        assert!(
            text.ends_with("played: (a^P, a^I) = (b, a)  (because)\n"),
            "{text}"
        );
        assert_eq!(d.fact("mix"), Some(&FactValue::Strategy(vec![0.0, 1.0])));
        assert_eq!(d.table("q_i").map(|t| t.layout), Some(Layout::Actions));
    }
}
