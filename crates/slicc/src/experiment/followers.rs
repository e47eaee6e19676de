//! One leader, several followers, measured: the paper says SLiCC extends "by adding more
//! introspective agents" and shows two robots. This study trains SLiCC, centralized Q-learning
//! and independent DQN with k = 1, 2, 3 followers (`env.followers`, docs/task.md) over seeds,
//! and sets their success and cost side by side (docs/results/followers/).

use std::path::Path;

use super::Sweep;
use super::report::{Estimate, GroupSummary};
use crate::train::ConfigFileError;

/// The learners compared, by their built-in config names (`experiment::paper`).
pub const LEARNERS: [&str; 3] = ["slicc-rp-alpha", "centralized", "independent"];

/// The team sizes, in followers.
pub const FOLLOWERS: [usize; 3] = [1, 2, 3];

/// What every run of the study sets beyond its learner's config, for every k alike (docs/
/// learning.md, "More than one follower"): with 9^(k+1) outputs, P's and the centralized
/// network's dense Adam step, its policy average and eq. 6 over the whole table each touch
/// every output every step, and would make a k = 3 run take hours. `sparse_adam` updates the
/// rows a minibatch took, `best_reply` takes SLiCC's action from one column (the same action
/// as eq. 6), and the policy is the online network, as in the paper. Checkpoints every 500
/// episodes keep P's 100 MB state (k = 3) from being written every 100, and greedy
/// evaluations every 100 episodes halve what acting on a 6561-output table costs there (they
/// do not change the training).
pub const STUDY_SETTINGS: [&str; 5] = [
    "learn.optimizer=sparse_adam",
    "learn.leader_choice=best_reply",
    "learn.policy_average=0",
    "output.checkpoint_every=500",
    "eval.every=100",
];

/// The group name of `learner` with `followers` followers: `slicc-rp-alpha-k2`.
pub fn label(learner: &str, followers: usize) -> String {
    format!("{learner}-k{followers}")
}

/// The learner and team size of a [`label`], if it is one.
pub fn split_label(label: &str) -> Option<(&str, usize)> {
    let (learner, k) = label.rsplit_once("-k")?;
    Some((learner, k.parse().ok()?))
}

/// The study's grid: every learner of `learners` with every team size of `followers`, the
/// largest teams first (their runs take longest, so a parallel grid starts them first), for
/// seeds `0..seeds`, `episodes` each, into `<out>/<learner>-k<k>/seed<s>`. `sets` apply
/// after [`STUDY_SETTINGS`].
pub fn sweep(
    out: &Path,
    learners: &[&str],
    followers: &[usize],
    seeds: u64,
    episodes: usize,
    sets: &[String],
) -> Result<Sweep, ConfigFileError> {
    super::paper::refuse_axis(sets, &["env.followers"], "the team sizes (--followers)")?;
    let mut sizes = followers.to_vec();
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    let mut configs = Vec::new();
    for &k in &sizes {
        let mut all: Vec<String> = STUDY_SETTINGS.iter().map(|s| s.to_string()).collect();
        all.push(format!("env.followers={k}"));
        all.extend(sets.iter().cloned());
        for (name, config) in super::paper::configs(learners, &all)? {
            configs.push((label(&name, k), config));
        }
    }
    let seeds: Vec<u64> = (0..seeds).collect();
    Sweep::grid(out, configs, &seeds, Some(episodes))
}

/// One learner with one team size, from its group's summary.
#[derive(Debug, Clone)]
pub struct TeamRow {
    /// The learner's config name.
    pub learner: String,
    /// Followers `k`.
    pub followers: usize,
    /// Seeds aggregated.
    pub seeds: usize,
    /// Episodes aggregated.
    pub episodes: usize,
    /// Training success over the final window, with its interval.
    pub final_success: Estimate,
    /// Greedy success at the last common evaluation, with its interval.
    pub final_eval_success: Option<Estimate>,
    /// Per seed, the first episode whose smoothed training success reaches 0.5.
    pub reach_half: Vec<Option<usize>>,
    /// Mean environment steps per second of its runs.
    pub steps_per_second: f64,
}

impl TeamRow {
    /// The (lower) median over seeds of the episode that first reached 0.5, counting a seed
    /// that never did as later than any that did; `None` where that median is such a seed.
    pub fn median_reach_half(&self) -> Option<usize> {
        let mut reached: Vec<usize> = self.reach_half.iter().flatten().copied().collect();
        reached.sort_unstable();
        let n = self.reach_half.len();
        let lower_median = n.saturating_sub(1) / 2;
        (n > 0 && reached.len() > lower_median).then(|| reached[lower_median])
    }
}

/// The study's rows from the report's groups: those named by [`label`], by learner (in the
/// order of [`LEARNERS`]) and team size.
pub fn rows(groups: &[GroupSummary]) -> Vec<TeamRow> {
    let mut out: Vec<TeamRow> = groups
        .iter()
        .filter_map(|g| {
            let (learner, followers) = split_label(&g.label)?;
            let n = g.steps_per_second.len().max(1) as f64;
            Some(TeamRow {
                learner: learner.to_owned(),
                followers,
                seeds: g.seeds.len(),
                episodes: g.episodes,
                final_success: g.final_success,
                final_eval_success: g.final_eval_success,
                reach_half: g.reach_half.clone(),
                steps_per_second: g.steps_per_second.iter().sum::<f64>() / n,
            })
        })
        .collect();
    let order = |l: &str| {
        LEARNERS
            .iter()
            .position(|x| *x == l)
            .unwrap_or(LEARNERS.len())
    };
    out.sort_by(|a, b| {
        (order(&a.learner), &a.learner, a.followers).cmp(&(
            order(&b.learner),
            &b.learner,
            b.followers,
        ))
    });
    out
}

/// The study's table and what it says about the paper's claim, as markdown.
pub fn markdown(rows: &[TeamRow], window: usize) -> String {
    let mut s = String::from(
        "| learner | k | seeds | episodes | training success (last {w}) | greedy success (last eval) | episodes to 0.5 (median; seeds reaching) | env steps/s |\n|---|---|---|---|---|---|---|---|\n",
    )
    .replace("{w}", &window.to_string());
    for r in rows {
        let greedy = r
            .final_eval_success
            .map_or("-".to_owned(), |e| format!("{e:.2}"));
        let reached = r.reach_half.iter().flatten().count();
        let median = r
            .median_reach_half()
            .map_or("never".to_owned(), |e| e.to_string());
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.2} | {greedy} | {median} ({reached} of {}) | {:.0} |\n",
            r.learner,
            r.followers,
            r.seeds,
            r.episodes,
            r.final_success,
            r.reach_half.len(),
            r.steps_per_second
        ));
    }
    s.push_str(&scaling(rows));
    s
}

/// Per learner, the change from its smallest to its largest team: final success and speed.
fn scaling(rows: &[TeamRow]) -> String {
    let mut s = String::from("\nFrom the smallest team to the largest, per learner:\n\n");
    let mut learners: Vec<&str> = rows.iter().map(|r| r.learner.as_str()).collect();
    learners.dedup();
    for l in learners {
        let of: Vec<&TeamRow> = rows.iter().filter(|r| r.learner == l).collect();
        let (Some(first), Some(last)) = (of.first(), of.last()) else {
            continue;
        };
        if first.followers == last.followers {
            continue;
        }
        s.push_str(&format!(
            "- {l}: training success {:.2} (k = {}) to {:.2} (k = {}); {:.0} to {:.0} env steps/s ({:.1}x slower)\n",
            first.final_success.mean,
            first.followers,
            last.final_success.mean,
            last.followers,
            first.steps_per_second,
            last.steps_per_second,
            first.steps_per_second / last.steps_per_second.max(1e-9)
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_round_trip_and_the_grid_starts_with_the_largest_team() {
        assert_eq!(label("slicc-rp-alpha", 2), "slicc-rp-alpha-k2");
        assert_eq!(
            split_label("slicc-rp-alpha-k2"),
            Some(("slicc-rp-alpha", 2))
        );
        assert_eq!(split_label("centralized"), None);
        let s = sweep(
            Path::new("out"),
            &["slicc-rp-alpha", "independent"],
            &[1, 3],
            2,
            7,
            &["learn.hidden=32".into()],
        )
        .unwrap();
        assert_eq!(s.runs.len(), 8);
        let first = &s.runs[0].config;
        assert_eq!(first.env.followers, 3);
        assert_eq!(first.learn.hidden, 32);
        assert_eq!(first.learn.optimizer, crate::learn::Optimizer::SparseAdam);
        assert_eq!(s.runs.last().unwrap().config.env.followers, 1);
        // A learner written for the pair is refused with followers, naming the field.
        let e = sweep(Path::new("out"), &["nash-dqn"], &[2], 1, 7, &[]).unwrap_err();
        assert!(e.to_string().contains("env.followers"), "{e}");
    }

    #[test]
    fn the_median_episode_to_half_counts_seeds_that_never_got_there() {
        let row = |reach: Vec<Option<usize>>| TeamRow {
            learner: "x".into(),
            followers: 1,
            seeds: reach.len(),
            episodes: 10,
            final_success: Estimate {
                mean: 0.0,
                lo: 0.0,
                hi: 0.0,
            },
            final_eval_success: None,
            reach_half: reach,
            steps_per_second: 1.0,
        };
        assert_eq!(
            row(vec![Some(300), None, Some(100), Some(200), None]).median_reach_half(),
            Some(300)
        );
        assert_eq!(
            row(vec![Some(300), None, None, Some(1)]).median_reach_half(),
            Some(300)
        );
        assert_eq!(row(vec![Some(3), None, None]).median_reach_half(), None);
    }
}
