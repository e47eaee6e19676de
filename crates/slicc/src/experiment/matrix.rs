//! One-state games where the rule that picks a joint action decides the outcome: the fast,
//! sharp test of a learner. Each game's answers (the optimal joint actions, the pure Nash
//! equilibria, the Stackelberg outcome with P leading) are computed from its payoffs here and
//! written out in the tests; `slicc experiment matrix` trains every learner on every game over
//! many seeds and counts where each ends.
//!
//! The games (rows: P's action, columns: I's):
//! - **climbing** (Claus and Boutilier, 1998), a team game: the optimum (0, 0) pays 11 but
//!   sits beside a -30 penalty; (1, 1) is a safer equilibrium.
//! - **penalty** with k = -10 and k = -100 (Claus and Boutilier), a team game: two optima,
//!   (0, 2) and (2, 0), whose miscoordination costs k; (1, 1) pays 2 safely.
//! - **stag hunt**, symmetric: both hunting the stag (0, 0) pays each 4; hare (1) pays 3
//!   whatever the other does, stag alone 0. Two pure equilibria, (0, 0) and the safe (1, 1).
//! - **commitment**, general-sum: row 0 dominates for P, so the only Nash equilibrium is
//!   (0, 0) with (2, 1); a leader committed to row 1 is answered with column 1 and gets 3,
//!   the Stackelberg outcome (1, 1), which differs from every Nash equilibrium.

use crate::env::{MatrixGame, MultiAgentEnv};
use crate::game::pure_equilibria;
use crate::learn::{LearnConfig, LearnerKind, build};
use crate::train::EpisodeRunner;
use crate::train::episode::EpisodeError;

use super::sweep::parallel_map;

/// A one-state game of the suite.
#[derive(Debug, Clone, PartialEq)]
pub struct SuiteGame {
    /// Its name in tables.
    pub name: &'static str,
    /// P's actions.
    pub n_p: usize,
    /// I's actions.
    pub n_i: usize,
    /// P's payoffs, row-major `n_p x n_i`.
    pub reward_p: Vec<f64>,
    /// I's payoffs.
    pub reward_i: Vec<f64>,
}

/// A game's analytic answers.
#[derive(Debug, Clone, PartialEq)]
pub struct Answers {
    /// The joint actions of largest total payoff `r^P + r^I`.
    pub optimal: Vec<(usize, usize)>,
    /// The pure Nash equilibria.
    pub nash: Vec<(usize, usize)>,
    /// P leads, I best-responds to P's action (lowest index on ties), P picks the action
    /// whose response pays it most.
    pub stackelberg: (usize, usize),
}

impl SuiteGame {
    fn team(name: &'static str, n: usize, r: Vec<f64>) -> Self {
        Self {
            name,
            n_p: n,
            n_i: n,
            reward_p: r.clone(),
            reward_i: r,
        }
    }

    /// The game's answers, from its payoffs.
    pub fn answers(&self) -> Answers {
        let (n_p, n_i) = (self.n_p, self.n_i);
        let total: Vec<f64> = (0..n_p * n_i)
            .map(|k| self.reward_p[k] + self.reward_i[k])
            .collect();
        let best = total.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let optimal = (0..n_p * n_i)
            .filter(|&k| total[k] == best)
            .map(|k| (k / n_i, k % n_i))
            .collect();
        // The leader-follower choice written out again on the true payoffs, on purpose: the
        // answer key does not share code with the learner it grades (`learn::bi_dqn`).
        let response = |u: usize| {
            let row = &self.reward_i[u * n_i..(u + 1) * n_i];
            (0..n_i).fold(0, |b, j| if row[j] > row[b] { j } else { b })
        };
        let leader = (0..n_p).fold(0, |b, u| {
            if self.reward_p[u * n_i + response(u)] > self.reward_p[b * n_i + response(b)] {
                u
            } else {
                b
            }
        });
        Answers {
            optimal,
            nash: pure_equilibria(&self.reward_p, &self.reward_i, n_p, n_i),
            stackelberg: (leader, response(leader)),
        }
    }

    /// The game as an environment, its rewards as `kind` learns them: the team's `r^P + r^I`
    /// to both robots for a learner of the team reward, each robot's own otherwise.
    pub fn env(&self, kind: LearnerKind) -> MatrixGame {
        let (p, i) = if kind.learns_team_reward() {
            let total: Vec<f64> = self
                .reward_p
                .iter()
                .zip(&self.reward_i)
                .map(|(p, i)| p + i)
                .collect();
            (total.clone(), total)
        } else {
            (self.reward_p.clone(), self.reward_i.clone())
        };
        MatrixGame::new(self.n_p, self.n_i, p, i)
    }
}

/// The suite, in the order reports list it.
pub fn suite() -> Vec<SuiteGame> {
    let penalty = |k: f64| crate::env::matrix_task::penalty(k).to_vec();
    vec![
        SuiteGame::team("climbing", 3, crate::env::matrix_task::CLIMBING.to_vec()),
        SuiteGame::team("penalty k=-10", 3, penalty(-10.0)),
        SuiteGame::team("penalty k=-100", 3, penalty(-100.0)),
        SuiteGame {
            name: "stag hunt",
            n_p: 2,
            n_i: 2,
            reward_p: vec![4.0, 0.0, 3.0, 3.0],
            reward_i: vec![4.0, 3.0, 0.0, 3.0],
        },
        SuiteGame {
            name: "commitment",
            n_p: 2,
            n_i: 2,
            reward_p: vec![2.0, 4.0, 1.0, 3.0],
            reward_i: vec![1.0, 0.0, 0.0, 1.0],
        },
    ]
}

/// How the learners are trained on a game.
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixConfig {
    /// Seeds per learner and game: 0, 1, ..., `seeds - 1`.
    pub seeds: u64,
    /// One-step episodes per run.
    pub episodes: usize,
    /// ε after episode `e` is `max(epsilon_min, epsilon_decay^e)`.
    pub epsilon_decay: f64,
    /// The floor of ε.
    pub epsilon_min: f64,
    /// The networks and their updates: small, as one state needs.
    pub learn: LearnConfig,
}

impl Default for MatrixConfig {
    /// 50 seeds of 1000 episodes, ε from 1 down by 0.995 per episode to 0.05 (about 600
    /// episodes of exploration), 16 hidden units, minibatches of 16, step size 0.01, no target
    /// network (a one-step episode never bootstraps).
    fn default() -> Self {
        Self {
            seeds: 50,
            episodes: 1000,
            epsilon_decay: 0.995,
            epsilon_min: 0.05,
            learn: LearnConfig {
                hidden: 16,
                batch_size: 16,
                replay_capacity: 2000,
                learning_rate: 1e-2,
                target_sync: 0,
                policy_average: 0.0,
                ..LearnConfig::default()
            },
        }
    }
}

/// Where one run ended: its greedy joint action.
pub fn train_one(
    game: &SuiteGame,
    kind: LearnerKind,
    seed: u64,
    config: &MatrixConfig,
) -> Result<(usize, usize), EpisodeError> {
    let mut env = game.env(kind);
    let mut learner = build(kind, &config.learn, env.agents(), seed);
    let mut runner = EpisodeRunner::new(&env);
    for e in 0..config.episodes {
        let epsilon = config.epsilon_decay.powi(e as i32).max(config.epsilon_min);
        runner.run(&mut env, learner.as_mut(), epsilon, true, |_, _, _| {})?;
    }
    let sizes = [0, 1].map(|k| env.agents()[k].observation_size);
    let (mut o_p, mut o_i) = (vec![0.0; sizes[0]], vec![0.0; sizes[1]]);
    env.observe(0, &mut o_p);
    env.observe(1, &mut o_i);
    let joint = learner.explain(&[&o_p, &o_i])?.joint;
    Ok((joint[0], joint[1]))
}

/// One learner's results on one game.
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixResult {
    /// The game's name.
    pub game: &'static str,
    /// The learner.
    pub learner: LearnerKind,
    /// Each seed's greedy joint action.
    pub outcomes: Vec<(usize, usize)>,
    /// The share of seeds at an optimal joint action.
    pub optimal: f64,
    /// The share at a pure Nash equilibrium.
    pub nash: f64,
    /// The share at the Stackelberg outcome.
    pub stackelberg: f64,
    /// The most common outcome and its share (the lowest joint index on ties).
    pub mode: ((usize, usize), f64),
}

/// Every learner of `learners` on every game, `config.seeds` seeds each, on `jobs` threads;
/// each run is a pure function of (game, learner, seed, config), so the table does not
/// depend on `jobs`.
pub fn run(
    learners: &[LearnerKind],
    config: &MatrixConfig,
    jobs: usize,
    on_done: &(dyn Fn() + Sync),
) -> Result<Vec<MatrixResult>, EpisodeError> {
    let games = suite();
    let seeds = config.seeds as usize;
    let cells: Vec<(usize, usize)> = (0..games.len())
        .flat_map(|g| (0..learners.len()).map(move |l| (g, l)))
        .collect();
    let outcomes = parallel_map(cells.len() * seeds, jobs, |k| {
        let (g, l) = cells[k / seeds];
        let result = train_one(&games[g], learners[l], (k % seeds) as u64, config);
        on_done();
        result
    });
    let mut outcomes = outcomes.into_iter();
    let mut out = Vec::new();
    for &(g, l) in &cells {
        let runs = outcomes
            .by_ref()
            .take(seeds)
            .collect::<Result<Vec<_>, _>>()?;
        out.push(score(&games[g], learners[l], runs));
    }
    Ok(out)
}

fn score(game: &SuiteGame, learner: LearnerKind, outcomes: Vec<(usize, usize)>) -> MatrixResult {
    let a = game.answers();
    let n = outcomes.len().max(1) as f64;
    let share =
        |f: &dyn Fn(&(usize, usize)) -> bool| outcomes.iter().filter(|o| f(o)).count() as f64 / n;
    let mut counts = vec![0usize; game.n_p * game.n_i];
    for &(p, i) in &outcomes {
        counts[p * game.n_i + i] += 1;
    }
    let top = (0..counts.len()).fold(0, |b, k| if counts[k] > counts[b] { k } else { b });
    MatrixResult {
        game: game.name,
        learner,
        optimal: share(&|o| a.optimal.contains(o)),
        nash: share(&|o| a.nash.contains(o)),
        stackelberg: share(&|o| *o == a.stackelberg),
        mode: ((top / game.n_i, top % game.n_i), counts[top] as f64 / n),
        outcomes,
    }
}

/// `matrix.csv`: one row per game, learner and seed.
pub fn csv(results: &[MatrixResult]) -> String {
    let mut s = String::from("game,learner,seed,a_p,a_i\n");
    for r in results {
        for (seed, (p, i)) in r.outcomes.iter().enumerate() {
            s.push_str(&format!("{},{},{seed},{p},{i}\n", r.game, r.learner.name()));
        }
    }
    s
}

/// `matrix.md`: the games with their answers, then per game a table of where each learner's
/// seeds ended.
pub fn markdown(results: &[MatrixResult], config: &MatrixConfig) -> String {
    let mut s = format!(
        "# Matrix games: where each learner ends\n\n\
         Every learner trained on each one-state game for {} one-step episodes (ε from 1 down \
         by {} per episode to {}; {} hidden units, minibatches of {}, step size {}), {} seeds \
         each; the greedy joint action at the end is the run's outcome. Rows: P's action, \
         columns: I's. Learners of the team reward (centralized, vdn) learn `r^P + r^I`.\n",
        config.episodes,
        config.epsilon_decay,
        config.epsilon_min,
        config.learn.hidden,
        config.learn.batch_size,
        config.learn.learning_rate,
        config.seeds,
    );
    let pairs = |v: &[(usize, usize)]| {
        v.iter()
            .map(|(p, i)| format!("({p}, {i})"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for game in suite() {
        let a = game.answers();
        s.push_str(&format!(
            "\n## {}\n\nP's payoffs {:?}, I's {:?} ({} x {}). Optimal: {}. Pure Nash equilibria: \
             {}. Stackelberg outcome (P leads): ({}, {}).\n\n\
             | learner | optimal | a Nash equilibrium | the Stackelberg outcome | most common |\n\
             |---|---|---|---|---|\n",
            game.name,
            game.reward_p,
            game.reward_i,
            game.n_p,
            game.n_i,
            pairs(&a.optimal),
            pairs(&a.nash),
            a.stackelberg.0,
            a.stackelberg.1,
        ));
        for r in results.iter().filter(|r| r.game == game.name) {
            s.push_str(&format!(
                "| {} | {:.0}% | {:.0}% | {:.0}% | ({}, {}) {:.0}% |\n",
                r.learner.name(),
                100.0 * r.optimal,
                100.0 * r.nash,
                100.0 * r.stackelberg,
                r.mode.0.0,
                r.mode.0.1,
                100.0 * r.mode.1
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_suites_answers_are_the_known_ones() {
        let games = suite();
        let answers: Vec<Answers> = games.iter().map(SuiteGame::answers).collect();
        // Climbing: optimum (0, 0); equilibria (0, 0) and (1, 1); a leader picks (0, 0).
        assert_eq!(answers[0].optimal, [(0, 0)]);
        assert_eq!(answers[0].nash, [(0, 0), (1, 1)]);
        assert_eq!(answers[0].stackelberg, (0, 0));
        // Penalty, both k: optima (0, 2) and (2, 0); equilibria those and (1, 1).
        for a in &answers[1..3] {
            assert_eq!(a.optimal, [(0, 2), (2, 0)]);
            assert_eq!(a.nash, [(0, 2), (1, 1), (2, 0)]);
            assert_eq!(a.stackelberg, (0, 2));
        }
        // Stag hunt: both hunting the stag is optimal, and a leader hunts it; both
        // equilibria are pure.
        assert_eq!(answers[3].optimal, [(0, 0)]);
        assert_eq!(answers[3].nash, [(0, 0), (1, 1)]);
        assert_eq!(answers[3].stackelberg, (0, 0));
        // Commitment: the Stackelberg outcome is no Nash equilibrium (and, with (0, 1), pays
        // the most in total).
        assert_eq!(answers[4].nash, [(0, 0)]);
        assert_eq!(answers[4].stackelberg, (1, 1));
        assert_eq!(answers[4].optimal, [(0, 1), (1, 1)]);
        assert!(!answers[4].nash.contains(&answers[4].stackelberg));
    }

    #[test]
    fn a_table_is_the_same_on_any_number_of_threads() {
        let config = MatrixConfig {
            seeds: 3,
            episodes: 120,
            ..MatrixConfig::default()
        };
        let learners = [LearnerKind::Slicc, LearnerKind::NashDqn];
        let one = run(&learners, &config, 1, &|| {}).unwrap();
        let two = run(&learners, &config, 2, &|| {}).unwrap();
        assert_eq!(one, two);
        assert_eq!(one.len(), suite().len() * learners.len());
        assert!(markdown(&one, &config).contains("| nash-dqn |"));
        assert_eq!(
            csv(&one).lines().count(),
            1 + suite().len() * learners.len() * 3
        );
    }
}
