//! The malfunction experiment (paper section IV-B, claimed there without a measurement): a
//! robot breaks half-way through training, and each learner is scored by how far its reward
//! falls and how many episodes it takes to win back its level from before the failure. The
//! paper expects SLiCC to adapt faster than centralized learning, because `Q^I` has only
//! `|A|` outputs to relearn where the centralized network has `|A|²`.
//!
//! Per run, with `A` healthy episodes and a window of `w` episodes:
//! - **before**: mean reward of episodes `A-w+1..=A`;
//! - **drop**: mean reward of the first `w` broken episodes minus `before`;
//! - **recovery**: the fewest broken episodes `k >= w` after which the mean of the last `w`
//!   episodes is back at `before` (`None`: not within the run).

use std::collections::BTreeMap;
use std::path::Path;

use super::report::{Estimate, RunData, Verdict, estimate};
use super::stats::{bootstrap_difference_ci, mean};
use super::sweep::Sweep;
use crate::env::{MalfunctionConfig, Robot};
use crate::learn::LearnerKind;
use crate::rng::{self, Stream};
use crate::train::{ConfigFileError, RunConfig};

/// What the malfunction did to one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunRecovery {
    /// Mean reward of the `w` episodes before the failure.
    pub before: f64,
    /// Mean reward of the first `w` broken episodes, minus `before`.
    pub drop: f64,
    /// Broken episodes until the trailing `w`-episode mean is back at `before`.
    pub recovered_after: Option<usize>,
    /// Mean reward of the run's last `w` episodes.
    pub last: f64,
    /// Success ratio of the `w` episodes before the failure.
    pub success_before: f64,
    /// Success ratio of the run's last `w` episodes.
    pub success_last: f64,
}

/// Scores one run's episode rewards and successes (`None` if the run has fewer than `w`
/// episodes on either side of the failure, or `w` is 0).
pub fn recovery(
    reward: &[f64],
    success: &[f64],
    after_episode: usize,
    window: usize,
) -> Option<RunRecovery> {
    let (a, w, n) = (after_episode, window, reward.len().min(success.len()));
    if w == 0 || a < w || n < a + w {
        return None;
    }
    let before = mean(&reward[a - w..a]);
    // A running sum over the window: the trailing mean after `k` broken episodes.
    let mut sum: f64 = reward[a..a + w].iter().sum();
    let first = sum / w as f64;
    let mut recovered_after = None;
    for k in w..=n - a {
        if k > w {
            sum += reward[a + k - 1] - reward[a + k - 1 - w];
        }
        if sum / w as f64 >= before {
            recovered_after = Some(k);
            break;
        }
    }
    Some(RunRecovery {
        before,
        drop: first - before,
        recovered_after,
        last: mean(&reward[n - w..n]),
        success_before: mean(&success[a - w..a]),
        success_last: mean(&success[n - w..n]),
    })
}

/// One learner's recovery over its seeds.
#[derive(Debug, Clone)]
pub struct GroupRecovery {
    /// The group (config name).
    pub label: String,
    /// Its learner.
    pub learner: LearnerKind,
    /// The malfunction its runs had.
    pub malfunction: MalfunctionConfig,
    /// Per seed, in seed order: the seed and its scores.
    pub runs: Vec<(u64, RunRecovery)>,
    /// Broken episodes each run had (the censoring point of `recovered_after`).
    pub broken_episodes: usize,
    /// Mean `before` with its 95% interval.
    pub before: Estimate,
    /// Mean `drop` with its 95% interval.
    pub drop: Estimate,
    /// Mean `last` with its 95% interval.
    pub last: Estimate,
}

impl GroupRecovery {
    /// The median of `recovered_after` over seeds, a run that never recovered counting as
    /// later than any that did (`None`: the median run never recovered).
    pub fn median_recovery(&self) -> Option<usize> {
        let mut r: Vec<usize> = self
            .runs
            .iter()
            .map(|(_, x)| x.recovered_after.unwrap_or(usize::MAX))
            .collect();
        r.sort();
        r.get(r.len().saturating_sub(1) / 2)
            .copied()
            .filter(|&m| m != usize::MAX)
    }

    /// Per seed, the episodes to recover, a run that never did counting as one more than it
    /// had (a lower bound on its true time).
    pub fn censored_recoveries(&self) -> Vec<f64> {
        self.runs
            .iter()
            .map(|(_, x)| x.recovered_after.unwrap_or(self.broken_episodes + 1) as f64)
            .collect()
    }

    /// Seeds that recovered.
    pub fn recovered(&self) -> usize {
        self.runs
            .iter()
            .filter(|(_, x)| x.recovered_after.is_some())
            .count()
    }
}

/// Groups the runs that had a malfunction by label and scores each group; runs without one
/// (healthy controls) are left out. `resamples` sizes the bootstrap intervals.
pub fn summarize(runs: &[RunData], window: usize, resamples: usize) -> Vec<GroupRecovery> {
    let mut groups: BTreeMap<&str, Vec<&RunData>> = BTreeMap::new();
    for r in runs.iter().filter(|r| !r.config.env.malfunction.is_none()) {
        groups.entry(&r.label).or_default().push(r);
    }
    let mut rng = rng::stream(0, Stream::Evaluation);
    let mut out = Vec::new();
    for (label, mut rs) in groups {
        rs.sort_by_key(|r| r.config.seed);
        let malfunction = rs[0].config.env.malfunction.clone();
        let scored: Vec<(u64, RunRecovery)> = rs
            .iter()
            .filter_map(|r| {
                recovery(&r.reward, &r.success, malfunction.after_episode, window)
                    .map(|x| (r.config.seed, x))
            })
            .collect();
        if scored.is_empty() {
            continue;
        }
        let broken_episodes = rs
            .iter()
            .map(|r| r.reward.len().saturating_sub(malfunction.after_episode))
            .min()
            .unwrap_or(0);
        let field =
            |f: fn(&RunRecovery) -> f64| -> Vec<f64> { scored.iter().map(|(_, x)| f(x)).collect() };
        out.push(GroupRecovery {
            label: label.to_owned(),
            learner: rs[0].config.learner,
            before: estimate(&field(|x| x.before), resamples, &mut rng),
            drop: estimate(&field(|x| x.drop), resamples, &mut rng),
            last: estimate(&field(|x| x.last), resamples, &mut rng),
            malfunction,
            runs: scored,
            broken_episodes,
        });
    }
    out
}

fn recovery_text(g: &GroupRecovery) -> String {
    match g.median_recovery() {
        Some(m) => format!("{m} ({}/{} seeds)", g.recovered(), g.runs.len()),
        None => format!(
            "not within {} ({}/{} seeds)",
            g.broken_episodes,
            g.recovered(),
            g.runs.len()
        ),
    }
}

/// The paper's claim that SLiCC adapts to a malfunction faster than centralized learning:
/// it holds if the 95% bootstrap interval of the difference of mean recovery times
/// (centralized minus the first SLiCC group, [`GroupRecovery::censored_recoveries`]) lies
/// above 0, fails if it lies below, and is undecided if it contains 0.
pub fn verdict(groups: &[GroupRecovery], resamples: usize) -> Verdict {
    let claim = "After a robot's malfunction, SLiCC adapts faster than centralized learning \
                 (section IV-B)"
        .to_owned();
    let find = |k: LearnerKind| groups.iter().find(|g| g.learner == k);
    let (Some(s), Some(c)) = (find(LearnerKind::Slicc), find(LearnerKind::Centralized)) else {
        return Verdict {
            claim,
            holds: None,
            evidence: "needs a SLiCC and a centralized group".into(),
        };
    };
    let (rs, rc) = (s.censored_recoveries(), c.censored_recoveries());
    let mut rng = rng::stream(1, Stream::Evaluation);
    let (lo, hi) = bootstrap_difference_ci(&rc, &rs, resamples, &mut rng);
    let evidence = format!(
        "Episodes to win back the pre-failure reward, median over seeds: {} {}, {} {}. Mean \
         recovery, centralized minus SLiCC: {:.0} [{lo:.0}, {hi:.0}] episodes (a seed that \
         never recovered counts as {} episodes). Reward drop {:.2} vs {:.2}",
        s.label,
        recovery_text(s),
        c.label,
        recovery_text(c),
        mean(&rc) - mean(&rs),
        s.broken_episodes.max(c.broken_episodes) + 1,
        s.drop,
        c.drop
    );
    let evidence = if lo <= 0.0 && hi >= 0.0 {
        format!("{evidence}. The interval contains 0, so these runs do not separate them")
    } else {
        evidence
    };
    let holds = if lo > 0.0 {
        Some(true)
    } else if hi < 0.0 {
        Some(false)
    } else {
        None
    };
    Verdict {
        claim,
        holds,
        evidence,
    }
}

/// The report as Markdown: what broke, the table, the per-seed numbers and the verdict.
pub fn markdown(groups: &[GroupRecovery], window: usize, figures: &[(&str, &str)]) -> String {
    let mut s = String::from("# slicc malfunction report\n\n");
    if let Some(g) = groups.first() {
        let m = &g.malfunction;
        let remap: Vec<String> = m.remap.iter().map(|(a, b)| format!("{a} → {b}")).collect();
        s.push_str(&format!(
            "After {} healthy episodes the {} robot breaks: its actions {}. Each run then \
             trains on for {} episodes with the broken robot. \"Before\" is the mean episode \
             reward of the {window} episodes before the failure; \"drop\" is the mean of the \
             first {window} broken episodes minus it; \"recovery\" is the number of broken \
             episodes until the mean of the last {window} is back at \"before\" (the median \
             over seeds; a seed that never gets there counts as slower than any that does). \
             Means have 95% percentile-bootstrap intervals.\n\n",
            m.after_episode,
            match m.robot {
                Robot::Introspective => "introspective",
                Robot::Prosocial => "prosocial",
            },
            remap.join(", "),
            g.broken_episodes,
        ));
    }
    s.push_str("| algorithm | seeds | before | drop | recovery (episodes) | last reward |\n");
    s.push_str("|---|---|---|---|---|---|\n");
    for g in groups {
        s.push_str(&format!(
            "| {} | {} | {:.2} | {:.2} | {} | {:.2} |\n",
            g.label,
            g.runs.len(),
            g.before,
            g.drop,
            recovery_text(g),
            g.last
        ));
    }
    s.push_str("\n### Per seed\n\n");
    s.push_str(
        "| algorithm | seed | before | drop | recovery | last reward | success before | last |\n",
    );
    s.push_str("|---|---|---|---|---|---|---|---|\n");
    for g in groups {
        for (seed, x) in &g.runs {
            s.push_str(&format!(
                "| {} | {seed} | {:.2} | {:.2} | {} | {:.2} | {:.2} | {:.2} |\n",
                g.label,
                x.before,
                x.drop,
                x.recovered_after
                    .map(|k| k.to_string())
                    .unwrap_or_else(|| "never".into()),
                x.last,
                x.success_before,
                x.success_last
            ));
        }
    }
    let v = verdict(groups, 1000);
    s.push_str(&format!(
        "\n## The paper's claim\n\n- **{}**: {}. {}\n",
        v.claim,
        match v.holds {
            Some(true) => "holds",
            Some(false) => "does not hold",
            None => "undecided",
        },
        v.evidence
    ));
    for (title, file) in figures {
        s.push_str(&format!("\n## {title}\n\n![{title}]({file})\n"));
    }
    s
}

/// The experiment's grid: every config with `malfunction` applied, and with `controls` the
/// same config healthy as `<name>-healthy`, crossed with `seeds`, under `out`.
pub fn sweep(
    out: &Path,
    configs: Vec<(String, RunConfig)>,
    seeds: &[u64],
    episodes: usize,
    malfunction: &MalfunctionConfig,
    controls: bool,
) -> Result<Sweep, ConfigFileError> {
    let mut grid = Vec::new();
    for (name, mut c) in configs {
        if controls {
            grid.push((format!("{name}-healthy"), c.clone()));
        }
        c.env.malfunction = malfunction.clone();
        grid.push((name, c));
    }
    Sweep::grid(out, grid, seeds, Some(episodes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovery_is_counted_from_the_failure_with_a_running_window() {
        // Healthy at 10, broken at 4, then back to 10 from the 7th broken episode on.
        let mut reward = vec![10.0; 6];
        reward.extend([4.0; 6]);
        reward.extend([10.0; 8]);
        let success = vec![0.0; reward.len()];
        let r = recovery(&reward, &success, 6, 3).unwrap();
        assert_eq!(r.before, 10.0);
        assert_eq!(r.drop, -6.0);
        // The last 3 episodes are all 10 again after 6 + 3 broken episodes.
        assert_eq!(r.recovered_after, Some(9));
        assert_eq!(r.last, 10.0);
    }

    #[test]
    fn a_run_that_never_wins_back_its_level_is_none_and_short_runs_are_not_scored() {
        let reward = [5.0, 5.0, 1.0, 1.0, 4.9, 4.9];
        let success = [1.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let r = recovery(&reward, &success, 2, 2).unwrap();
        assert_eq!(r.recovered_after, None);
        assert_eq!((r.success_before, r.success_last), (1.0, 0.5));
        assert!(
            recovery(&reward, &success, 1, 2).is_none(),
            "too few before"
        );
        assert!(recovery(&reward, &success, 5, 2).is_none(), "too few after");
    }

    fn group(label: &str, learner: LearnerKind, recoveries: &[Option<usize>]) -> GroupRecovery {
        let e = Estimate {
            mean: 0.0,
            lo: 0.0,
            hi: 0.0,
        };
        let run = |r: Option<usize>| RunRecovery {
            before: 0.0,
            drop: -1.0,
            recovered_after: r,
            last: 0.0,
            success_before: 0.0,
            success_last: 0.0,
        };
        GroupRecovery {
            label: label.into(),
            learner,
            malfunction: MalfunctionConfig::default(),
            runs: recoveries
                .iter()
                .enumerate()
                .map(|(s, &r)| (s as u64, run(r)))
                .collect(),
            broken_episodes: 1000,
            before: e,
            drop: e,
            last: e,
        }
    }

    #[test]
    fn the_verdict_needs_the_whole_interval_on_one_side() {
        let fast = [Some(100), Some(120), Some(110), Some(130)];
        let slow = [Some(400), None, Some(450), Some(500)];
        let verdict_of = |s: &[Option<usize>], c: &[Option<usize>]| {
            let groups = [
                group("centralized", LearnerKind::Centralized, c),
                group("slicc", LearnerKind::Slicc, s),
            ];
            verdict(&groups, 1000).holds
        };
        assert_eq!(verdict_of(&fast, &slow), Some(true));
        assert_eq!(verdict_of(&slow, &fast), Some(false));
        let mixed = [Some(100), Some(500), Some(120), Some(450)];
        assert_eq!(
            verdict_of(&mixed, &fast),
            None,
            "overlapping seeds decide nothing"
        );
        let g = group("slicc", LearnerKind::Slicc, &slow);
        assert_eq!(g.median_recovery(), Some(450));
        assert_eq!(g.censored_recoveries()[1], 1001.0);
        let none = group("c", LearnerKind::Centralized, &[None, None, Some(5)]);
        assert_eq!(
            none.median_recovery(),
            None,
            "the median seed never recovered"
        );
    }

    #[test]
    fn no_harm_is_recovered_after_one_window() {
        let reward = [1.0, 2.0, 3.0, 3.0, 3.0];
        let r = recovery(&reward, &[0.0; 5], 2, 2).unwrap();
        assert_eq!(r.recovered_after, Some(2));
        assert!(r.drop > 0.0);
    }
}
