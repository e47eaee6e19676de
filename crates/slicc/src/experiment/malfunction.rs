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
//!   episodes is back at `before` (`None`: not within the run);
//! - **recovery to the control**, when the same config and seed also ran healthy: the fewest
//!   `k >= w` after which the broken run's last `w` episodes average at least the healthy
//!   run's same `w` episodes. Unlike `before`, this allows for the learning a healthy run
//!   would have done meanwhile.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use thiserror::Error;

use super::report::{self, Estimate, ReportConfig, RunData, Verdict, estimate};
use super::stats::{Band, mean};
use super::sweep::Sweep;
use crate::env::{MalfunctionConfig, Robot};
use crate::learn::LearnerKind;
use crate::rng::{self, Stream};
use crate::train::{ConfigFileError, RunConfig};

/// The learners compared: SLiCC with RP_alpha (whose `r^P + r^I` is the centralized `r^g`),
/// centralized Q-learning and independent DQN. RP_beta is left out: it learns to drop the
/// object early (docs/results/paper), so it has no level to fall from.
pub const LEARNERS: [&str; 3] = ["slicc-rp-alpha", "centralized", "independent"];

/// Bootstrap resamples behind the report's intervals and verdict.
pub const RESAMPLES: usize = 1000;

/// Healthy episodes shown before the failure in the figures (earlier training would squash
/// their scale).
pub const SHOWN_BEFORE: usize = 500;

/// What a healthy control's label adds to its algorithm's: `centralized-healthy`.
pub const HEALTHY_SUFFIX: &str = "-healthy";

/// The label of `algorithm`'s healthy control.
pub fn healthy_label(algorithm: &str) -> String {
    format!("{algorithm}{HEALTHY_SUFFIX}")
}

/// A run label's algorithm, and whether it is a healthy control.
pub fn split_label(label: &str) -> (&str, bool) {
    match label.strip_suffix(HEALTHY_SUFFIX) {
        Some(algorithm) => (algorithm, true),
        None => (label, false),
    }
}

/// The experiment could not be set up as asked. Messages name the [`Design`] fields in
/// backticks (`` `after` ``), so a front end can put its own names for them.
#[derive(Debug, Error)]
pub enum DesignError {
    /// A setting is out of its range.
    #[error("{0}")]
    Invalid(String),
    /// A built-in config with the overrides is not valid.
    #[error(transparent)]
    Config(#[from] ConfigFileError),
}

/// The experiment as a user sets it up: what breaks, when, and how it is scored.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Seeds per algorithm: 0, 1, ..., `seeds - 1` (5 or more to decide the verdict).
    pub seeds: u64,
    /// Training episodes per run, healthy and broken together.
    pub episodes: usize,
    /// Healthy episodes before the robot breaks.
    pub after: usize,
    /// The robot that breaks.
    pub robot: Robot,
    /// Chosen action to performed action, by name; empty: the turns swapped
    /// ([`MalfunctionConfig::swapped_turns`]).
    pub remap: Vec<(String, String)>,
    /// Episodes of the before / drop / recovery means and of the curves.
    pub window: usize,
    /// `key=value` overrides of every config (`env.malfunction` is the experiment's own).
    pub set: Vec<String>,
}

impl Default for Design {
    /// I breaks after 1500 of 3000 episodes, its turns swapped; 5 seeds, a 100-episode window.
    fn default() -> Self {
        Self {
            seeds: 5,
            episodes: 3000,
            after: 1500,
            robot: Robot::Introspective,
            remap: Vec::new(),
            window: 100,
            set: Vec::new(),
        }
    }
}

impl Design {
    /// One remapping written `FROM=TO` (`w+1=w-1`).
    pub fn parse_remap(text: &str) -> Result<(String, String), DesignError> {
        let (from, to) = text.split_once('=').ok_or_else(|| {
            DesignError::Invalid(format!("`remap` {text}: expected FROM=TO, e.g. w+1=w-1"))
        })?;
        Ok((from.trim().to_owned(), to.trim().to_owned()))
    }

    /// The configs of [`LEARNERS`] with the overrides, and the malfunction, after checking
    /// that the schedule leaves a window on each side of the failure and that the remapping
    /// names actions of the task.
    pub fn plan(&self) -> Result<(Vec<(String, RunConfig)>, MalfunctionConfig), DesignError> {
        let invalid = |m: String| Err(DesignError::Invalid(m));
        if self.seeds == 0 {
            return invalid("`seeds` must be at least 1 (5 or more to decide the verdict)".into());
        }
        if let Some(s) = self
            .set
            .iter()
            .find(|s| s.trim_start().starts_with("env.malfunction"))
        {
            return invalid(format!(
                "`set` {s}: the experiment sets env.malfunction itself; use `after`, `robot` \
                 and `remap`"
            ));
        }
        let (after, episodes, window) = (self.after, self.episodes, self.window);
        if window == 0 || after < window || after.checked_add(window).is_none_or(|e| episodes < e) {
            return invalid(format!(
                "`after` {after} and `episodes` {episodes} must leave at least `window` \
                 {window} episodes on each side of the failure (e.g. `after` 1500 `episodes` \
                 3000 `window` 100)"
            ));
        }
        let configs = super::paper::configs(&LEARNERS, &self.set)?;
        let actions = configs[0].1.env.actions;
        let mut broken = MalfunctionConfig::swapped_turns(self.robot, after, &actions);
        if !self.remap.is_empty() {
            broken.remap = self.remap.iter().cloned().collect();
        }
        if let Err(e) = broken.validate(&actions) {
            return invalid(format!("`remap`: {}", e.within("env.malfunction")));
        }
        Ok((configs, broken))
    }

    /// The runs: [`plan`](Design::plan)'s configs broken, under `out`, and with
    /// `controls = Some(root)` the same configs healthy under `root` ([`sweep`]).
    pub fn sweep(&self, out: &Path, controls: Option<&Path>) -> Result<Sweep, DesignError> {
        let (configs, broken) = self.plan()?;
        let seeds: Vec<u64> = (0..self.seeds).collect();
        Ok(sweep(
            out,
            configs,
            &seeds,
            self.episodes,
            &broken,
            controls,
        )?)
    }
}

/// What the malfunction did to one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunRecovery {
    /// Mean reward of the `w` episodes before the failure.
    pub before: f64,
    /// Mean reward of the first `w` broken episodes, minus `before`.
    pub drop: f64,
    /// Broken episodes until the trailing `w`-episode mean is back at `before`.
    pub recovered_after: Option<usize>,
    /// Broken episodes until the trailing mean reaches the healthy control's over the same
    /// episodes (`None` without a control or if never; see [`GroupRecovery::controlled`]).
    pub recovered_to_control: Option<usize>,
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
    if w == 0 || a < w || a.checked_add(w).is_none_or(|end| n < end) {
        return None;
    }
    let before = mean(&reward[a - w..a]);
    Some(RunRecovery {
        before,
        drop: mean(&reward[a..a + w]) - before,
        recovered_after: first_level_window(a, w, n, |e| reward[e] - before),
        recovered_to_control: None,
        last: mean(&reward[n - w..n]),
        success_before: mean(&success[a - w..a]),
        success_last: mean(&success[n - w..n]),
    })
}

/// The fewest broken episodes `k >= window` after which the mean of `reward`'s last `window`
/// episodes is at least `control`'s over the same episodes (the runs are the same config and
/// seed, healthy in `control`); `None` if never within both runs.
pub fn recovery_to_control(
    reward: &[f64],
    control: &[f64],
    after_episode: usize,
    window: usize,
) -> Option<usize> {
    let (a, w, n) = (after_episode, window, reward.len().min(control.len()));
    if w == 0 || a.checked_add(w).is_none_or(|end| n < end) {
        return None;
    }
    first_level_window(a, w, n, |e| reward[e] - control[e])
}

/// The fewest episodes `k >= w` after the failure (after episode `a`, of `n`) at which the
/// last `w` episodes' `gap` (reward minus its reference) sums to at least 0, with a running
/// sum over the window. The caller checks `a + w <= n`.
fn first_level_window(a: usize, w: usize, n: usize, gap: impl Fn(usize) -> f64) -> Option<usize> {
    let mut sum: f64 = (a..a + w).map(&gap).sum();
    for k in w..=n - a {
        if k > w {
            sum += gap(a + k - 1) - gap(a + k - 1 - w);
        }
        if sum >= 0.0 {
            return Some(k);
        }
    }
    None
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
    /// Every run had its healthy control, so `recovered_to_control` is measured.
    pub controlled: bool,
    /// Mean `before` with its 95% interval.
    pub before: Estimate,
    /// Mean `drop` with its 95% interval.
    pub drop: Estimate,
    /// Mean `last` with its 95% interval.
    pub last: Estimate,
}

impl GroupRecovery {
    /// Per seed, the recovery the verdict uses: to the healthy control when every run has
    /// one, else to the run's own level before; a run that never recovered is `+∞`, slower
    /// than any that did.
    pub fn recoveries(&self) -> Vec<f64> {
        self.runs
            .iter()
            .map(|(_, x)| {
                let r = if self.controlled {
                    x.recovered_to_control
                } else {
                    x.recovered_after
                };
                r.map_or(f64::INFINITY, |k| k as f64)
            })
            .collect()
    }

    /// The lower median of [`GroupRecovery::recoveries`] (`None`: the median run never
    /// recovered).
    pub fn median_recovery(&self) -> Option<usize> {
        let m = lower_median(&self.recoveries());
        m.is_finite().then_some(m as usize)
    }

    /// Seeds that recovered (by the measure of [`GroupRecovery::recoveries`]).
    pub fn recovered(&self) -> usize {
        self.recoveries().iter().filter(|r| r.is_finite()).count()
    }
}

/// The lower median (`+∞` sorts last; NaN for an empty slice).
fn lower_median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len().saturating_sub(1) / 2)
        .copied()
        .unwrap_or(f64::NAN)
}

/// In what share of `resamples` bootstrap resamples of the seeds (each group resampled on its
/// own) `a`'s lower median is below `b`'s, and in what share above.
fn median_order(a: &[f64], b: &[f64], resamples: usize, rng: &mut rng::Rng64) -> (f64, f64) {
    let (mut below, mut above) = (0usize, 0usize);
    let draw = |xs: &[f64], rng: &mut rng::Rng64| {
        let s: Vec<f64> = (0..xs.len())
            .map(|_| xs[rng::index(rng, xs.len())])
            .collect();
        lower_median(&s)
    };
    for _ in 0..resamples {
        let (ma, mb) = (draw(a, rng), draw(b, rng));
        if ma < mb {
            below += 1;
        } else if ma > mb {
            above += 1;
        }
    }
    let n = resamples.max(1) as f64;
    (below as f64 / n, above as f64 / n)
}

/// Groups the runs that had a malfunction by label and scores each group. A run without one
/// labelled `<label>-healthy` with the same seed is that run's control. `resamples` sizes the
/// bootstrap intervals.
pub fn summarize(runs: &[RunData], window: usize, resamples: usize) -> Vec<GroupRecovery> {
    let mut groups: BTreeMap<&str, Vec<&RunData>> = BTreeMap::new();
    for r in runs.iter().filter(|r| !r.config.env.malfunction.is_none()) {
        groups.entry(&r.label).or_default().push(r);
    }
    let control_of = |r: &RunData| {
        let label = healthy_label(&r.label);
        runs.iter().find(|c| {
            c.label == label && c.config.seed == r.config.seed && c.config.env.malfunction.is_none()
        })
    };
    let mut rng = rng::stream(0, Stream::Evaluation);
    let mut out = Vec::new();
    for (label, mut rs) in groups {
        rs.sort_by_key(|r| r.config.seed);
        let malfunction = rs[0].config.env.malfunction.clone();
        let after = malfunction.after_episode;
        let mut controlled = true;
        let scored: Vec<(u64, RunRecovery)> = rs
            .iter()
            .filter_map(|r| {
                let mut x = recovery(&r.reward, &r.success, after, window)?;
                match control_of(r) {
                    Some(c) => {
                        x.recovered_to_control =
                            recovery_to_control(&r.reward, &c.reward, after, window)
                    }
                    None => controlled = false,
                }
                Some((r.config.seed, x))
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
            controlled,
        });
    }
    out
}

/// "median (recovered/seeds)" of per-seed recoveries (`None`: never).
fn median_text(r: &[Option<usize>], broken: usize) -> String {
    let v: Vec<f64> = r
        .iter()
        .map(|k| k.map_or(f64::INFINITY, |k| k as f64))
        .collect();
    let got = r.iter().flatten().count();
    let m = lower_median(&v);
    if m.is_finite() {
        format!("{m} ({got}/{} seeds)", r.len())
    } else {
        format!("not within {broken} ({got}/{} seeds)", r.len())
    }
}

/// The recovery the verdict uses, as text.
fn recovery_text(g: &GroupRecovery) -> String {
    let r: Vec<Option<usize>> = g
        .recoveries()
        .iter()
        .map(|k| k.is_finite().then_some(*k as usize))
        .collect();
    median_text(&r, g.broken_episodes)
}

/// The paper's claim that SLiCC adapts to a malfunction faster than centralized learning,
/// tested on the seeds' recovery times ([`GroupRecovery::recoveries`], a never-recovered
/// seed slower than any): it holds if SLiCC's median is below centralized's in at least 97.5%
/// of bootstrap resamples of the seeds, fails if above in 97.5%, and is undecided otherwise
/// or with fewer than 2 seeds in either group.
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
    let measure = if s.controlled && c.controlled {
        "to the healthy control's reward"
    } else {
        "to its own pre-failure reward"
    };
    let mut evidence = format!(
        "Episodes to recover {measure}, median over seeds: {} {}, {} {}. Reward drop {:.2} vs \
         {:.2}",
        s.label,
        recovery_text(s),
        c.label,
        recovery_text(c),
        s.drop,
        c.drop
    );
    let (rs, rc) = (s.recoveries(), c.recoveries());
    if rs.len() < 2 || rc.len() < 2 {
        evidence.push_str(". One seed per group cannot decide it: run --seeds 5 or more");
        return Verdict {
            claim,
            holds: None,
            evidence,
        };
    }
    let mut rng = rng::stream(1, Stream::Evaluation);
    let (faster, slower) = median_order(&rs, &rc, resamples, &mut rng);
    evidence.push_str(&format!(
        ". Over {resamples} bootstrap resamples of the seeds SLiCC's median is lower in {:.1}% \
         and higher in {:.1}% (a seed that never recovered counts as slower than any)",
        100.0 * faster,
        100.0 * slower
    ));
    let holds = if faster >= 0.975 {
        Some(true)
    } else if slower >= 0.975 {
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
             trains on for {} episodes with the broken robot.\n\n\
             - *before*: the mean episode reward of the {window} episodes before the failure;\n\
             - *drop*: the mean of the first {window} broken episodes, minus *before*;\n\
             - *recovery, own level*: broken episodes until the mean of the last {window} is \
             back at *before*;\n\
             - *recovery, control*: broken episodes until the mean of the last {window} is at \
             least that of the same seed's healthy run over the same episodes (it allows for \
             the learning a healthy run does meanwhile; `-` without `--controls`).\n\n\
             Recoveries are medians over seeds, a seed that never recovers counting as slower \
             than any that does; means have 95% percentile-bootstrap intervals.\n\n",
            m.after_episode,
            m.robot.name(),
            remap.join(", "),
            g.broken_episodes,
        ));
    }
    let own = |g: &GroupRecovery| -> Vec<Option<usize>> {
        g.runs.iter().map(|(_, x)| x.recovered_after).collect()
    };
    let control = |g: &GroupRecovery| -> String {
        if g.controlled {
            let r: Vec<Option<usize>> =
                g.runs.iter().map(|(_, x)| x.recovered_to_control).collect();
            median_text(&r, g.broken_episodes)
        } else {
            "-".into()
        }
    };
    s.push_str(
        "| algorithm | seeds | before | drop | recovery, own level | recovery, control | last reward |\n",
    );
    s.push_str("|---|---|---|---|---|---|---|\n");
    for g in groups {
        s.push_str(&format!(
            "| {} | {} | {:.2} | {:.2} | {} | {} | {:.2} |\n",
            g.label,
            g.runs.len(),
            g.before,
            g.drop,
            median_text(&own(g), g.broken_episodes),
            control(g),
            g.last
        ));
    }
    let k = |r: Option<usize>| r.map_or_else(|| "never".into(), |k| k.to_string());
    s.push_str("\n### Per seed\n\n");
    s.push_str(
        "| algorithm | seed | before | drop | recovery, own level | recovery, control | last reward | success before | last |\n",
    );
    s.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for g in groups {
        for (seed, x) in &g.runs {
            s.push_str(&format!(
                "| {} | {seed} | {:.2} | {:.2} | {} | {} | {:.2} | {:.2} | {:.2} |\n",
                g.label,
                x.before,
                x.drop,
                k(x.recovered_after),
                if g.controlled {
                    k(x.recovered_to_control)
                } else {
                    "-".into()
                },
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

/// The experiment's grid: every config with `malfunction` applied, crossed with `seeds`,
/// under `out`; with `controls = Some(root)` also the same configs healthy, as
/// `<root>/<name>-healthy/seed<k>`. A healthy run does not depend on the malfunction, so
/// experiments breaking different things can share one `root` (finished runs are skipped).
pub fn sweep(
    out: &Path,
    configs: Vec<(String, RunConfig)>,
    seeds: &[u64],
    episodes: usize,
    malfunction: &MalfunctionConfig,
    controls: Option<&Path>,
) -> Result<Sweep, ConfigFileError> {
    let mut healthy = Vec::new();
    let mut broken = Vec::new();
    for (name, mut c) in configs {
        healthy.push((healthy_label(&name), c.clone()));
        c.env.malfunction = malfunction.clone();
        broken.push((name, c));
    }
    let mut runs = Sweep::grid(out, broken, seeds, Some(episodes))?.runs;
    if let Some(root) = controls {
        runs.extend(Sweep::grid(root, healthy, seeds, Some(episodes))?.runs);
    }
    for (i, r) in runs.iter_mut().enumerate() {
        r.index = i;
    }
    Ok(Sweep { runs })
}

/// One figure of the report: its file stem (`.svg` beside `malfunction.md`) and title.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Figure {
    /// File name without `.svg`.
    pub stem: &'static str,
    /// Heading and alt text in the report.
    pub title: &'static str,
}

/// The report's figures: reward and training success around the failure.
pub const FIGURES: [Figure; 2] = [
    Figure {
        stem: "malfunction-reward",
        title: "Episode reward around the malfunction",
    },
    Figure {
        stem: "malfunction-success",
        title: "Success ratio around the malfunction",
    },
];

/// One group's curves around the failure, for the figures.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveAroundFailure {
    /// The group's label (`centralized`, `centralized-healthy`).
    pub label: String,
    /// Its algorithm (the label without [`HEALTHY_SUFFIX`]): a control and its broken runs
    /// share a colour.
    pub algorithm: String,
    /// A healthy control (drawn dashed).
    pub healthy: bool,
    /// Episodes counted from the failure (the first broken episode is 1).
    pub x: Vec<f64>,
    /// Smoothed episode reward with its interval.
    pub reward: Band,
    /// Smoothed training success with its interval.
    pub success: Band,
}

/// The malfunction report of a set of runs: the scores, the markdown and the curves of its
/// [`FIGURES`].
#[derive(Debug, Clone)]
pub struct Report {
    /// What loading the runs warned about (runs skipped or merged).
    pub warnings: Vec<String>,
    /// Per algorithm, the recovery of its broken runs.
    pub groups: Vec<GroupRecovery>,
    /// `malfunction.md`, referring to the figures by [`Figure::stem`]`.svg`.
    pub markdown: String,
    /// Every group's curves (broken and healthy), from [`SHOWN_BEFORE`] episodes before the
    /// failure.
    pub curves: Vec<CurveAroundFailure>,
}

/// Loads the run directories `dirs` and scores them with a `window`-episode window.
pub fn report(dirs: &[PathBuf], window: usize) -> Result<Report, report::ReportError> {
    let loaded = dirs
        .iter()
        .map(|d| report::load_run(d))
        .collect::<Result<Vec<_>, _>>()?;
    let prepared = report::prepare(loaded);
    let data = prepared.runs;
    let groups = summarize(&data, window, RESAMPLES);
    let Some(first_group) = groups.first() else {
        return Err(report::ReportError {
            path: dirs
                .first()
                .map(|d| d.display().to_string())
                .unwrap_or_default(),
            message: "none of the runs had enough episodes on both sides of the failure".into(),
        });
    };
    let after = first_group.malfunction.after_episode;
    let first = after.saturating_sub(SHOWN_BEFORE);
    let crop = |b: &Band| Band {
        mean: b.mean.get(first..).unwrap_or_default().to_vec(),
        lo: b.lo.get(first..).unwrap_or_default().to_vec(),
        hi: b.hi.get(first..).unwrap_or_default().to_vec(),
    };
    let curves = report::summarize(
        &data,
        ReportConfig {
            window,
            resamples: RESAMPLES,
        },
    )
    .iter()
    .map(|g| {
        let (algorithm, healthy) = split_label(&g.label);
        let reward = crop(&g.reward);
        CurveAroundFailure {
            label: g.label.clone(),
            algorithm: algorithm.to_owned(),
            healthy,
            x: (1..=reward.mean.len())
                .map(|e| (first + e) as f64 - after as f64)
                .collect(),
            success: crop(&g.success),
            reward,
        }
    })
    .collect();
    let figures: Vec<(&str, String)> = FIGURES
        .iter()
        .map(|f| (f.title, format!("{}.svg", f.stem)))
        .collect();
    let figures: Vec<(&str, &str)> = figures.iter().map(|(t, f)| (*t, f.as_str())).collect();
    let markdown = markdown(&groups, window, &figures);
    Ok(Report {
        warnings: prepared.warnings,
        groups,
        markdown,
        curves,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_design_breaks_every_learner_alike_and_names_what_is_out_of_range() {
        let (configs, broken) = Design::default().plan().unwrap();
        let names: Vec<&str> = configs.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, LEARNERS);
        assert_eq!(
            (broken.robot, broken.after_episode),
            (Robot::Introspective, 1500)
        );
        assert_eq!(broken.remap.get("w+1").map(String::as_str), Some("w-1"));
        assert_eq!(broken.remap.len(), 4, "the four turns swapped");

        let remapped = Design {
            remap: vec![Design::parse_remap(" v+1 = none").unwrap()],
            robot: Robot::Prosocial,
            ..Design::default()
        };
        let (_, broken) = remapped.plan().unwrap();
        assert_eq!(broken.robot, Robot::Prosocial);
        assert_eq!(
            broken.remap.into_iter().collect::<Vec<_>>(),
            [("v+1".into(), "none".into())]
        );

        let error = |d: Design| d.plan().unwrap_err().to_string();
        assert!(Design::parse_remap("w+1").is_err());
        let short = error(Design {
            after: 50,
            ..Design::default()
        });
        assert!(
            short.contains("`after` 50") && short.contains("`window` 100"),
            "{short}"
        );
        let late = error(Design {
            after: 2950,
            ..Design::default()
        });
        assert!(late.contains("`episodes` 3000"), "{late}");
        let unknown = error(Design {
            remap: vec![("w+3".into(), "none".into())],
            ..Design::default()
        });
        assert!(unknown.contains("\"w+3\""), "{unknown}");
        let own = error(Design {
            set: vec!["env.malfunction.after_episode=3".into()],
            ..Design::default()
        });
        assert!(own.starts_with("`set`"), "{own}");
        assert!(
            error(Design {
                seeds: 0,
                ..Design::default()
            })
            .contains("`seeds`")
        );
    }

    #[test]
    fn a_control_is_its_algorithm_with_the_healthy_suffix() {
        assert_eq!(healthy_label("centralized"), "centralized-healthy");
        assert_eq!(split_label("centralized-healthy"), ("centralized", true));
        assert_eq!(split_label("slicc-rp-alpha"), ("slicc-rp-alpha", false));
    }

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
            recovered_to_control: None,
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
            controlled: false,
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
        assert_eq!(
            verdict_of(&fast[..1], &slow[..1]),
            None,
            "one seed decides nothing"
        );
        // Never-recovered seeds are slower than any: one fast seed of four is not enough to
        // call SLiCC faster (nor slower), and never recovering is slower than always.
        let stuck = [Some(10), None, None, None];
        assert_eq!(verdict_of(&stuck, &slow), None);
        assert_eq!(verdict_of(&[None; 4], &fast), Some(false));
        let g = group("slicc", LearnerKind::Slicc, &slow);
        assert_eq!(g.median_recovery(), Some(450));
        assert!(g.recoveries()[1].is_infinite());
        let none = group("c", LearnerKind::Centralized, &[None, None, Some(5)]);
        assert_eq!(
            none.median_recovery(),
            None,
            "the median seed never recovered"
        );
    }

    #[test]
    fn recovery_to_the_control_allows_for_what_a_healthy_run_learns_meanwhile() {
        // The healthy run climbs by 1 an episode; the broken one falls 5 below it at the
        // failure (after episode 5), then climbs by 2 until it is back on the healthy curve.
        let control: Vec<f64> = (0..20).map(|e| e as f64).collect();
        let mut broken = control.clone();
        for e in 5..20 {
            broken[e] = (control[e] - 5.0 + (e - 5) as f64).min(control[e]);
        }
        // broken[5..] = 0, 2, 4, 6, 8, 10, 11, ...: back on the control from index 10, so a
        // window of 2 is level from k = 7 (indices 10 and 11).
        assert_eq!(recovery_to_control(&broken, &control, 5, 2), Some(7));
        // Its own level before (indices 3 and 4, mean 3.5) is passed sooner: at k = 4 the
        // window (indices 7, 8) averages 5.
        let r = recovery(&broken, &[0.0; 20], 5, 2).unwrap();
        assert_eq!(r.recovered_after, Some(4));
        assert_eq!(recovery_to_control(&broken, &control, 25, 2), None);
        assert_eq!(recovery_to_control(&broken, &control, usize::MAX, 2), None);
    }

    #[test]
    fn no_harm_is_recovered_after_one_window() {
        let reward = [1.0, 2.0, 3.0, 3.0, 3.0];
        let r = recovery(&reward, &[0.0; 5], 2, 2).unwrap();
        assert_eq!(r.recovered_after, Some(2));
        assert!(r.drop > 0.0);
    }
}
