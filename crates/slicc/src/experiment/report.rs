//! Aggregating finished runs into the paper's comparisons: per algorithm and episode, the mean
//! and 95% bootstrap band across seeds of the (smoothed) episode reward (paper Fig. 5), success
//! ratio (Fig. 6, training episodes and greedy evaluation) and episode length; a summary table;
//! and a verdict on each of the paper's claims, computed from the numbers.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use thiserror::Error;

use super::stats::{Band, band, bootstrap_ci, mean, trailing_mean};
use crate::env::RewardPrototype;
use crate::learn::LearnerKind;
use crate::rng::{self, Stream};
use crate::train::RunConfig;
use crate::train::csv_table::{CsvError, CsvTable};
use crate::train::run::files;

/// A run directory could not be read.
#[derive(Debug, Error)]
#[error("{path}: {message}")]
pub struct ReportError {
    /// The file.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

/// One finished (or partial) run's series.
#[derive(Debug, Clone)]
pub struct RunData {
    /// The run directory.
    pub dir: PathBuf,
    /// The group it belongs to (its sweep config name).
    pub label: String,
    /// The run's config.
    pub config: RunConfig,
    /// Per-episode reported reward.
    pub reward: Vec<f64>,
    /// Per-episode success (0/1).
    pub success: Vec<f64>,
    /// Per-episode length.
    pub length: Vec<f64>,
    /// Periodic evaluations: `(episode, success ratio, mean reward)`.
    pub evals: Vec<(usize, f64, f64)>,
    /// Environment steps.
    pub total_steps: u64,
    /// Wall-clock seconds of the last recorded episode.
    pub wall_seconds: f64,
}

fn fail(path: &Path, message: impl Into<String>) -> ReportError {
    ReportError {
        path: path.display().to_string(),
        message: message.into(),
    }
}

/// A CSV reading error as the report's: the file and what is wrong.
fn csv(e: CsvError) -> ReportError {
    ReportError {
        path: e.path,
        message: e.message,
    }
}

/// Reads a run directory.
pub fn load_run(dir: &Path) -> Result<RunData, ReportError> {
    let config =
        RunConfig::load_run(&dir.join(files::CONFIG)).map_err(|e| fail(dir, e.to_string()))?;
    let metrics = CsvTable::read(&dir.join(files::METRICS)).map_err(csv)?;
    let reward = metrics.numbers("reward").map_err(csv)?;
    let success = metrics.numbers_or_empty("success").map_err(csv)?;
    let length = metrics.numbers("length").map_err(csv)?;
    let total_steps = metrics
        .numbers("total_steps")
        .map_err(csv)?
        .last()
        .copied()
        .unwrap_or(0.0) as u64;
    let mut evals = Vec::new();
    if let Some(e) = CsvTable::read_if_present(&dir.join(files::EVAL)).map_err(csv)? {
        let ep = e.numbers("episode").map_err(csv)?;
        let sr = e.numbers_or_empty("success_ratio").map_err(csv)?;
        let rw = e.numbers("reward_mean").map_err(csv)?;
        evals = ep
            .iter()
            .zip(sr)
            .zip(rw)
            .map(|((e, s), r)| (*e as usize, s, r))
            .collect();
    }
    let wall_seconds = match CsvTable::read_if_present(&dir.join(files::TIMING)).map_err(csv)? {
        Some(t) => t
            .numbers("wall_seconds")
            .map_err(csv)?
            .last()
            .copied()
            .unwrap_or(0.0),
        None => 0.0,
    };
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let label = if name.starts_with("seed") {
        dir.parent()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or(name)
    } else {
        name
    };
    Ok(RunData {
        dir: dir.to_path_buf(),
        label,
        config,
        reward,
        success,
        length,
        evals,
        total_steps,
        wall_seconds,
    })
}

/// Every run directory (one holding `config.toml` and `metrics.csv`) under `roots`, each once:
/// a directory reached again by another path (a symbolic link back up the tree, a root given
/// twice) is not walked again, so a link loop ends and a linked run is not counted twice.
pub fn find_runs(roots: &[PathBuf]) -> Vec<PathBuf> {
    fn walk(dir: &Path, seen: &mut HashSet<PathBuf>, out: &mut Vec<PathBuf>) {
        // The canonical path names a directory whatever links led to it; one that cannot be
        // resolved (a dangling link) holds no run.
        let Ok(canonical) = std::fs::canonicalize(dir) else {
            return;
        };
        if !seen.insert(canonical) {
            return;
        }
        if dir.join(files::CONFIG).is_file() && dir.join(files::METRICS).is_file() {
            out.push(dir.to_path_buf());
            return;
        }
        if let Ok(entries) = std::fs::read_dir(dir) {
            let mut subdirs: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_dir())
                .collect();
            subdirs.sort();
            for d in subdirs {
                walk(&d, seen, out);
            }
        }
    }
    let (mut seen, mut out) = (HashSet::new(), Vec::new());
    for r in roots {
        walk(r, &mut seen, &mut out);
    }
    out
}

/// A value with its 95% interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Mean across seeds.
    pub mean: f64,
    /// Lower end of the 95% bootstrap interval.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.mean.is_nan() {
            // A task that reports no success.
            return f.write_str("n/a");
        }
        let p = f.precision().unwrap_or(2);
        write!(f, "{:.p$} [{:.p$}, {:.p$}]", self.mean, self.lo, self.hi)
    }
}

/// One algorithm's aggregate over seeds.
#[derive(Debug, Clone)]
pub struct GroupSummary {
    /// The group's name.
    pub label: String,
    /// Its learner.
    pub learner: LearnerKind,
    /// Its reward prototype.
    pub reward_prototype: RewardPrototype,
    /// Seeds aggregated.
    pub seeds: Vec<u64>,
    /// Episodes aggregated (the shortest run's length).
    pub episodes: usize,
    /// Smoothed episode reward.
    pub reward: Band,
    /// Smoothed training success ratio.
    pub success: Band,
    /// Smoothed episode length.
    pub length: Band,
    /// Episodes at which greedy evaluations ran (common to all seeds).
    pub eval_episodes: Vec<usize>,
    /// Greedy evaluation success ratio.
    pub eval_success: Band,
    /// Mean reward over the final window.
    pub final_reward: Estimate,
    /// Training success ratio over the final window.
    pub final_success: Estimate,
    /// Greedy success ratio at the last common evaluation.
    pub final_eval_success: Option<Estimate>,
    /// Per seed, the first episode whose smoothed training success reaches 0.5.
    pub reach_half: Vec<Option<usize>>,
    /// Per seed, the first episode whose smoothed training success reaches 0.8.
    pub reach_080: Vec<Option<usize>>,
    /// Per seed, the first evaluation episode at which the greedy success, averaged over that
    /// evaluation and the two before it (60 greedy episodes at the defaults), reaches 0.5.
    pub greedy_reach_half: Vec<Option<usize>>,
    /// Per run, environment steps per second.
    pub steps_per_second: Vec<f64>,
    /// Per run, wall-clock seconds.
    pub wall_seconds: Vec<f64>,
    /// Per run, environment steps.
    pub total_steps: Vec<u64>,
}

/// Aggregation settings.
#[derive(Debug, Clone, Copy)]
pub struct ReportConfig {
    /// Trailing moving-average window (episodes).
    pub window: usize,
    /// Bootstrap resamples.
    pub resamples: usize,
}

impl Default for ReportConfig {
    fn default() -> Self {
        Self {
            window: 100,
            resamples: 1000,
        }
    }
}

/// The mean of `samples` with its percentile-bootstrap 95% interval.
pub(crate) fn estimate(samples: &[f64], resamples: usize, rng: &mut crate::rng::Rng64) -> Estimate {
    let (lo, hi) = bootstrap_ci(samples, resamples, rng);
    Estimate {
        mean: mean(samples),
        lo,
        hi,
    }
}

/// What a report says before its figures: the groups, the verdicts on the paper's claims, the
/// scripted reference, and the warnings of [`prepare`].
#[derive(Debug, Clone)]
pub struct Summary {
    /// One summary per group of runs.
    pub groups: Vec<GroupSummary>,
    /// The verdicts on the paper's claims.
    pub verdicts: Vec<Verdict>,
    /// The line to beat: the scripted controller on the first run's task (500 episodes of its
    /// evaluation stream's seed 0); none where that is a task of the user's own.
    pub reference: Option<Reference>,
    /// Runs left out or groups renamed, one line each, for the user.
    pub warnings: Vec<String>,
}

/// Finds the run directories under `roots`, loads, prepares and summarises them, judges the
/// paper's claims and evaluates the scripted reference: everything `slicc report` (and
/// Python's `slicc._core.report`) writes but the figures. The scripted reference runs on the
/// simulators given (a physics run's needs `slicc_physics::simulators()`).
pub fn summarize_runs(
    roots: &[PathBuf],
    cfg: ReportConfig,
    simulators: &crate::env::Simulators,
) -> Result<Summary, String> {
    let dirs = find_runs(roots);
    if dirs.is_empty() {
        return Err(format!(
            "no runs found under {} (a run directory holds config.toml and metrics.csv)",
            roots
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let loaded = dirs
        .iter()
        .map(|d| load_run(d))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    let PreparedRuns { runs, warnings } = prepare(loaded);
    if runs.is_empty() {
        return Err(format!(
            "no run has a single episode row to report{}",
            warnings
                .iter()
                .map(|w| format!("\n  {w}"))
                .collect::<String>()
        ));
    }
    let groups = summarize(&runs, cfg);
    let verdicts = verdicts(&groups, cfg.window);
    let reference = if runs[0].config.task.is_transport() {
        Some(
            scripted_reference(simulators, &runs[0].config.env, 500, 0)
                .map_err(|e| e.to_string())?,
        )
    } else {
        None
    };
    Ok(Summary {
        groups,
        verdicts,
        reference,
        warnings,
    })
}

/// Runs made ready to aggregate, with what was set aside and why.
#[derive(Debug, Clone, Default)]
pub struct PreparedRuns {
    /// The runs to aggregate, each labelled with its group's name.
    pub runs: Vec<RunData>,
    /// One line per run left out or group renamed, for the user.
    pub warnings: Vec<String>,
}

/// Makes `runs` safe to group by label: a run without a single episode row is left out; runs
/// that share a folder name but differ in config (all but the seed) become separate groups,
/// the most numerous keeping the name and the others named by the fields that differ (e.g.
/// `centralized [learn.hidden=64]`); a second run of one config and seed is left out, so no
/// seed counts twice.
pub fn prepare(runs: Vec<RunData>) -> PreparedRuns {
    let mut warnings = Vec::new();
    let mut kept = Vec::new();
    for r in runs {
        if r.reward.is_empty() {
            warnings.push(format!(
                "{}: metrics.csv has no episode rows; run left out",
                r.dir.display()
            ));
        } else {
            kept.push(r);
        }
    }
    // Each run's config without its seed, flattened to `section.field = value`.
    let flat: Vec<BTreeMap<String, String>> = kept
        .iter()
        .map(|r| {
            let mut c = r.config.clone();
            c.seed = 0;
            flatten_config(&c)
        })
        .collect();
    let mut by_label: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, r) in kept.iter().enumerate() {
        by_label.entry(r.label.clone()).or_default().push(i);
    }
    let mut labels = vec![String::new(); kept.len()];
    for (label, members) in &by_label {
        // The distinct configs under this name, in order of first appearance.
        let mut variants: Vec<(usize, Vec<usize>)> = Vec::new();
        for &i in members {
            match variants
                .iter_mut()
                .find(|(first, _)| flat[*first] == flat[i])
            {
                Some((_, runs)) => runs.push(i),
                None => variants.push((i, vec![i])),
            }
        }
        let base = (0..variants.len())
            .max_by_key(|&v| (variants[v].1.len(), std::cmp::Reverse(v)))
            .unwrap_or(0);
        let base_config = &flat[variants[base].0];
        for (v, (first, runs)) in variants.iter().enumerate() {
            let name = if v == base {
                label.clone()
            } else {
                let diff = config_difference(base_config, &flat[*first]);
                let name = format!("{label} [{diff}]");
                warnings.push(format!(
                    "{} run(s) named `{label}` differ from the other {} in config ({diff}): reported apart as `{name}`",
                    runs.len(),
                    variants[base].1.len()
                ));
                name
            };
            for &i in runs {
                labels[i].clone_from(&name);
            }
        }
    }
    let mut seen: BTreeMap<(String, u64), usize> = BTreeMap::new();
    let mut out = Vec::new();
    for (i, mut r) in kept.into_iter().enumerate() {
        r.label = std::mem::take(&mut labels[i]);
        let key = (r.label.clone(), r.config.seed);
        if let Some(&j) = seen.get(&key) {
            let first: &RunData = &out[j];
            warnings.push(format!(
                "{}: seed {} of `{}` is already counted from {}; run left out",
                r.dir.display(),
                r.config.seed,
                r.label,
                first.dir.display()
            ));
            continue;
        }
        seen.insert(key, out.len());
        out.push(r);
    }
    PreparedRuns {
        runs: out,
        warnings,
    }
}

/// A config as `section.field -> value` (TOML), to compare configs field by field.
fn flatten_config(config: &RunConfig) -> BTreeMap<String, String> {
    fn walk(prefix: &str, v: &toml::Value, out: &mut BTreeMap<String, String>) {
        match v {
            toml::Value::Table(t) if !t.is_empty() => {
                for (k, v) in t {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, v, out);
                }
            }
            v => {
                out.insert(prefix.to_string(), v.to_string());
            }
        }
    }
    let mut out = BTreeMap::new();
    if let Ok(v) = toml::Value::try_from(config) {
        walk("", &v, &mut out);
    }
    out
}

/// The fields where `other` differs from `base`, as `field=value` (at most three named).
fn config_difference(base: &BTreeMap<String, String>, other: &BTreeMap<String, String>) -> String {
    let mut keys: Vec<&String> = base.keys().chain(other.keys()).collect();
    keys.sort();
    keys.dedup();
    let diffs: Vec<String> = keys
        .into_iter()
        .filter(|k| base.get(*k) != other.get(*k))
        .map(|k| format!("{k}={}", other.get(k).map_or("(unset)", String::as_str)))
        .collect();
    match diffs.len() {
        0..=3 => diffs.join(", "),
        n => format!("{}, and {} more", diffs[..3].join(", "), n - 3),
    }
}

/// Groups runs by label and aggregates each group (after [`prepare`], so that a group is one
/// config and each seed counts once).
pub fn summarize(runs: &[RunData], cfg: ReportConfig) -> Vec<GroupSummary> {
    let mut groups: BTreeMap<String, Vec<&RunData>> = BTreeMap::new();
    for r in runs {
        groups.entry(r.label.clone()).or_default().push(r);
    }
    let mut rng = rng::stream(0, Stream::Evaluation);
    let mut out = Vec::new();
    for (label, rs) in groups {
        let w = cfg.window;
        let smooth = |f: fn(&RunData) -> &Vec<f64>| -> Vec<Vec<f64>> {
            rs.iter().map(|r| trailing_mean(f(r), w)).collect()
        };
        let rewards = smooth(|r| &r.reward);
        let successes = smooth(|r| &r.success);
        let lengths = smooth(|r| &r.length);
        let episodes = rs.iter().map(|r| r.reward.len()).min().unwrap_or(0);
        let tail = |series: &Vec<f64>| {
            let n = episodes.min(series.len());
            mean(&series[n.saturating_sub(w)..n])
        };
        let final_reward = estimate(
            &rs.iter().map(|r| tail(&r.reward)).collect::<Vec<_>>(),
            cfg.resamples,
            &mut rng,
        );
        let final_success = estimate(
            &rs.iter().map(|r| tail(&r.success)).collect::<Vec<_>>(),
            cfg.resamples,
            &mut rng,
        );
        let n_evals = rs.iter().map(|r| r.evals.len()).min().unwrap_or(0);
        let eval_episodes: Vec<usize> = rs
            .first()
            .map(|r| r.evals[..n_evals].iter().map(|e| e.0).collect())
            .unwrap_or_default();
        let eval_series: Vec<Vec<f64>> = rs
            .iter()
            .map(|r| r.evals[..n_evals].iter().map(|e| e.1).collect())
            .collect();
        let final_eval_success = (n_evals > 0).then(|| {
            estimate(
                &eval_series
                    .iter()
                    .map(|s| s[n_evals - 1])
                    .collect::<Vec<_>>(),
                cfg.resamples,
                &mut rng,
            )
        });
        let greedy_reach_half = eval_series
            .iter()
            .map(|s| {
                // From the third evaluation on: before it there are not three to average.
                trailing_mean(s, GREEDY_REACH_EVALS)
                    .iter()
                    .enumerate()
                    .skip(GREEDY_REACH_EVALS - 1)
                    .find(|&(_, &v)| v >= 0.5)
                    .map(|(i, _)| eval_episodes[i])
            })
            .collect();
        let reach = |level: f64| -> Vec<Option<usize>> {
            successes
                .iter()
                .map(|s| s.iter().position(|&v| v >= level).map(|i| i + 1))
                .collect()
        };
        out.push(GroupSummary {
            learner: rs[0].config.learner,
            reward_prototype: rs[0].config.env.reward,
            seeds: rs.iter().map(|r| r.config.seed).collect(),
            episodes,
            reward: band(&rewards, cfg.resamples, &mut rng),
            success: band(&successes, cfg.resamples, &mut rng),
            length: band(&lengths, cfg.resamples, &mut rng),
            eval_success: band(&eval_series, cfg.resamples, &mut rng),
            eval_episodes,
            final_reward,
            final_success,
            final_eval_success,
            reach_half: reach(0.5),
            reach_080: reach(0.8),
            greedy_reach_half,
            steps_per_second: rs
                .iter()
                .map(|r| r.total_steps as f64 / r.wall_seconds.max(1e-9))
                .collect(),
            wall_seconds: rs.iter().map(|r| r.wall_seconds).collect(),
            total_steps: rs.iter().map(|r| r.total_steps).collect(),
            label,
        });
    }
    out
}

/// A claim of the paper and what these runs say about it.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The claim, as the paper makes it.
    pub claim: String,
    /// `Some(true)` holds, `Some(false)` does not, `None` cannot be tested with these runs.
    pub holds: Option<bool>,
    /// The numbers behind the verdict.
    pub evidence: String,
}

/// Evaluations averaged for "episodes to greedy success 0.5".
const GREEDY_REACH_EVALS: usize = 3;

/// The mean over the seeds that got there, its 95% bootstrap interval, and how many did.
fn reach_interval_text(r: &[Option<usize>], resamples: usize) -> String {
    let hit: Vec<f64> = r.iter().flatten().map(|&e| e as f64).collect();
    if hit.is_empty() {
        return format!("never (0/{})", r.len());
    }
    // A stream of its own, so this column leaves every other interval's draws as they were.
    let mut rng = rng::stream(1, Stream::Evaluation);
    let (lo, hi) = bootstrap_ci(&hit, resamples, &mut rng);
    format!(
        "{:.0} [{lo:.0}, {hi:.0}] ({}/{})",
        mean(&hit),
        hit.len(),
        r.len()
    )
}

fn reach_text(r: &[Option<usize>]) -> String {
    let mut hit: Vec<usize> = r.iter().flatten().copied().collect();
    if hit.is_empty() {
        return format!("never (0/{})", r.len());
    }
    hit.sort();
    format!("{} ({}/{})", hit[hit.len() / 2], hit.len(), r.len())
}

/// The paper's three claims of section V-C, tested on `groups`: for each SLiCC group, that
/// it converges, and against centralized Q-learning (where `groups` hold it), that its reward
/// is higher after about 1500 episodes and that its success ratio is equivalent.
pub fn verdicts(groups: &[GroupSummary], window: usize) -> Vec<Verdict> {
    let mut out = Vec::new();
    let slicc = groups.iter().filter(|g| g.learner == LearnerKind::Slicc);
    let central = groups
        .iter()
        .find(|g| g.learner == LearnerKind::Centralized);
    for g in slicc.clone() {
        converges(g, window, &mut out);
    }
    if let Some(c) = central {
        for g in slicc.clone() {
            higher_reward_after_1500(g, c, &mut out);
        }
        for g in slicc {
            equivalent_success(g, c, window, &mut out);
        }
    }
    out
}

/// Claim 1, convergence: the last window's mean reward against the window before it.
fn converges(g: &GroupSummary, window: usize, out: &mut Vec<Verdict>) {
    let n = g.episodes;
    let claim = format!("SLiCC ({}) converges", g.label);
    if n < 2 * window {
        out.push(Verdict {
            claim,
            holds: None,
            evidence: format!("runs of {n} episodes are shorter than two windows of {window}"),
        });
        return;
    }
    let last = g.reward.mean[n - 1];
    let before = g.reward.mean[n - 1 - window];
    let change = last - before;
    let holds = change.abs() <= 0.05 * last.abs().max(1e-9);
    out.push(Verdict {
        claim,
        holds: Some(holds),
        evidence: format!(
            "smoothed mean reward {before:.2} at episode {} and {last:.2} at episode {n}: a change of {change:+.2} ({:+.1}%) over the last {window} episodes{}; episodes then last {:.0} steps on average and {:.1}% of training episodes succeed",
            n - window,
            100.0 * change / last.abs().max(1e-9),
            if holds { ", within the 5% we call converged" } else { ", more than the 5% we call converged" },
            g.length.mean[n - 1],
            100.0 * g.success.mean[n - 1],
        ),
    });
}

/// Claim 2: after about 1500 episodes SLiCC's summed reward is above centralized's (`c`) and
/// stays there.
fn higher_reward_after_1500(g: &GroupSummary, c: &GroupSummary, out: &mut Vec<Verdict>) {
    let claim = format!(
        "after about 1500 episodes SLiCC ({}) has a higher average reward than centralized Q-learning and keeps it",
        g.label
    );
    let n = g.episodes.min(c.episodes);
    if n <= 1500 {
        out.push(Verdict {
            claim,
            holds: None,
            evidence: format!("runs of {n} episodes do not reach episode 1500"),
        });
        return;
    }
    let above: Vec<bool> = (0..n)
        .map(|i| g.reward.mean[i] > c.reward.mean[i])
        .collect();
    let from_1500 = above[1499..].iter().filter(|&&a| a).count() as f64 / (n - 1499) as f64;
    let stays_from = (0..n).rev().take_while(|&i| above[i]).last().map(|i| i + 1);
    let holds = above[1499..].iter().all(|&a| a);
    let note = if g.reward_prototype == RewardPrototype::RpBeta {
        " (under RP_beta, r^P + r^I omits r_goal^P, so it is not the same sum as r^g)"
    } else {
        " (under RP_alpha, r^P + r^I equals r^g term by term)"
    };
    out.push(Verdict {
        claim,
        holds: Some(holds),
        evidence: format!(
            "SLiCC's smoothed mean reward is above centralized's in {:.0}% of episodes 1500-{n}; {}; final window {} vs {}{note}",
            100.0 * from_1500,
            match stays_from {
                Some(e) => format!("it stays above from episode {e} on"),
                None => "it is below at the last episode".into(),
            },
            g.final_reward,
            c.final_reward,
        ),
    });
}

/// Claim 3: a success ratio equivalent to centralized's (`c`): the 95% intervals of the
/// last window's training success overlap.
fn equivalent_success(g: &GroupSummary, c: &GroupSummary, window: usize, out: &mut Vec<Verdict>) {
    let claim = format!(
        "SLiCC ({}) reaches a success ratio equivalent to centralized Q-learning's",
        g.label
    );
    if g.seeds.len() < 2 || c.seeds.len() < 2 {
        out.push(Verdict {
            claim,
            holds: None,
            evidence: format!(
                "comparing success ratios needs at least 2 seeds per algorithm (here {} and {}); final-window training success: SLiCC {:.3}, centralized {:.3}",
                g.seeds.len(),
                c.seeds.len(),
                g.final_success.mean,
                c.final_success.mean
            ),
        });
        return;
    }
    let (a, b) = (g.final_success, c.final_success);
    let overlap = a.lo <= b.hi && b.lo <= a.hi;
    let both_zero = a.hi < 0.02 && b.hi < 0.02;
    let direction = if overlap {
        ""
    } else if a.mean > b.mean {
        ": SLiCC's is higher"
    } else {
        ": SLiCC's is lower"
    };
    out.push(Verdict {
        claim,
        holds: Some(overlap),
        evidence: format!(
            "training success ratio over the last {window} episodes: SLiCC {a:.3}, centralized {b:.3}: the 95% intervals {}{direction}{}{}",
            if overlap { "overlap" } else { "do not overlap" },
            if both_zero { " (both are near zero: equal, but the comparison says nothing)" } else { "" },
            match (g.final_eval_success, c.final_eval_success) {
                (Some(x), Some(y)) => format!("; greedy evaluation at the end: SLiCC {x:.3}, centralized {y:.3}"),
                _ => String::new(),
            }
        ),
    });
}

/// The scripted reference controller's greedy evaluation on a task (`learn::Scripted`: each
/// robot turns to `θ*`, then holds `v*`, with no formation feedback): the line a learner
/// must beat.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Greedy episodes evaluated.
    pub episodes: usize,
    /// Share of them that succeeded.
    pub success_ratio: f64,
}

/// [`Reference`] on `env` (built by `simulators`), over `episodes` greedy episodes of
/// `seed`'s evaluation stream.
pub fn scripted_reference(
    simulators: &crate::env::Simulators,
    env: &crate::env::TransportConfig,
    episodes: usize,
    seed: u64,
) -> Result<Reference, crate::train::eval::EvalError> {
    let mut scripted = crate::learn::Scripted::new(env);
    let (report, _) =
        crate::train::eval::evaluate(simulators, env, &mut scripted, episodes, seed, 0)?;
    Ok(Reference {
        episodes,
        success_ratio: report.success_ratio,
    })
}

/// The report as Markdown: the table, the line to beat (the scripted controller's success on
/// the runs' task, when given), the verdicts and the figures.
pub fn markdown(
    groups: &[GroupSummary],
    verdicts: &[Verdict],
    cfg: ReportConfig,
    reference: Option<&Reference>,
    figures: &[(&str, &str)],
) -> String {
    let w = cfg.window;
    let mut s = String::from("# slicc report\n\n");
    s.push_str(&format!(
        "Mean across seeds with 95% percentile-bootstrap intervals ({} resamples) in brackets. Curves \
         and final values use a trailing {w}-episode moving average. \"Training\" success counts the \
         training episodes themselves, exploration included (the paper's Fig. 6); \"greedy\" is the \
         periodic evaluation with ε = 0.\n\n",
        cfg.resamples
    ));
    s.push_str("| algorithm | seeds | episodes | final reward | final success (training) | final success (greedy) | episodes to success 0.5 | to 0.8 | to greedy 0.5 | steps/s | wall (min) |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for g in groups {
        s.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.3} | {} | {} | {} | {} | {:.0} | {:.1} |\n",
            g.label,
            g.seeds.len(),
            g.episodes,
            g.final_reward,
            g.final_success,
            g.final_eval_success
                .map(|e| format!("{e:.3}"))
                .unwrap_or_else(|| "-".into()),
            reach_text(&g.reach_half),
            reach_text(&g.reach_080),
            reach_interval_text(&g.greedy_reach_half, cfg.resamples),
            mean(&g.steps_per_second),
            mean(&g.wall_seconds) / 60.0,
        ));
    }
    s.push_str(
        "\n\"Episodes to success\": of the smoothed training success, the median over the seeds that \
         got there (how many did). \"To greedy 0.5\": the first evaluation at which the greedy success \
         of it and the two evaluations before reaches 0.5; the mean over the seeds that got there, its \
         95% bootstrap interval, and how many did.\n\n",
    );
    if let Some(r) = reference {
        s.push_str(&format!(
            "**The line to beat**: the scripted reference controller (each robot turns to θ*, then \
             holds v*, from its own state, with no formation feedback; `slicc eval --policy \
             scripted`) succeeds in {:.3} of {} greedy episodes on the first run's task. A learned \
             policy that sees both robots should do better.\n\n",
            r.success_ratio, r.episodes
        ));
    }
    s.push_str("### Per run\n\n| algorithm | seed | env steps | wall (min) | steps/s |\n|---|---|---|---|---|\n");
    for g in groups {
        for k in 0..g.seeds.len() {
            s.push_str(&format!(
                "| {} | {} | {} | {:.1} | {:.0} |\n",
                g.label,
                g.seeds[k],
                g.total_steps[k],
                g.wall_seconds[k] / 60.0,
                g.steps_per_second[k]
            ));
        }
    }
    s.push_str("\n## The paper's claims\n\n");
    for v in verdicts {
        let mark = match v.holds {
            Some(true) => "holds",
            Some(false) => "does not hold",
            None => "not testable here",
        };
        s.push_str(&format!("- **{}**: {mark}. {}.\n", v.claim, v.evidence));
    }
    if !figures.is_empty() {
        s.push_str("\n## Figures\n\n");
        for (title, file) in figures {
            s.push_str(&format!("### {title}\n\n![{title}]({file})\n\n"));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_link_loop_ends_and_a_linked_run_counts_once() {
        let root = std::env::temp_dir().join(format!("slicc-find-runs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let run = root.join("r/seed0");
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(run.join(files::CONFIG), "").unwrap();
        std::fs::write(run.join(files::METRICS), "").unwrap();
        // `ln -s . r/x` (before, the run was found 40 times, once per link the kernel
        // follows), and `r/zz` links the run itself; the root is given twice.
        std::os::unix::fs::symlink(".", root.join("r/x")).unwrap();
        std::os::unix::fs::symlink("seed0", root.join("r/zz")).unwrap();
        let found = find_runs(&[root.join("r"), root.join("r")]);
        assert_eq!(found, vec![run.clone()], "one run, once");
        // A run found through its own directory first keeps that path.
        assert_eq!(find_runs(&[run.clone(), root.clone()]), vec![run]);
        std::fs::remove_dir_all(&root).unwrap();
    }

    fn run(
        label: &str,
        learner: LearnerKind,
        seed: u64,
        reward: Vec<f64>,
        success: Vec<f64>,
    ) -> RunData {
        let mut config = RunConfig {
            learner,
            seed,
            ..RunConfig::default()
        };
        if learner == LearnerKind::Centralized {
            config.env.reward = RewardPrototype::Global;
        }
        RunData {
            dir: PathBuf::from(label),
            label: label.into(),
            config,
            length: vec![10.0; reward.len()],
            reward,
            success,
            evals: vec![(2, 0.5, -1.0), (4, 1.0, -0.5)],
            total_steps: 40,
            wall_seconds: 2.0,
        }
    }

    #[test]
    fn runs_of_other_configs_and_repeated_seeds_do_not_merge_into_one_group() {
        let c = LearnerKind::Centralized;
        let ok = || vec![1.0, 2.0];
        let mut small = run("centralized", c, 0, ok(), ok());
        small.config.learn.hidden = 64;
        small.dir = PathBuf::from("sweep/centralized/seed0");
        let mut copy = run("centralized", c, 1, ok(), ok());
        copy.dir = PathBuf::from("copy/centralized/seed1");
        let empty = run("centralized", c, 2, vec![], vec![]);
        let runs = vec![
            run("centralized", c, 0, ok(), ok()),
            small,
            run("centralized", c, 1, ok(), ok()),
            copy,
            empty,
        ];
        let p = prepare(runs);
        let named: Vec<(&str, u64)> = p
            .runs
            .iter()
            .map(|r| (r.label.as_str(), r.config.seed))
            .collect();
        assert_eq!(
            named,
            [
                ("centralized", 0),
                ("centralized [learn.hidden=64]", 0),
                ("centralized", 1)
            ]
        );
        let w = p.warnings.join("\n");
        assert!(w.contains("no episode rows"), "{w}");
        assert!(
            w.contains("reported apart as `centralized [learn.hidden=64]`"),
            "{w}"
        );
        assert!(
            w.contains("copy/centralized/seed1: seed 1 of `centralized` is already counted"),
            "{w}"
        );
        let g = summarize(&p.runs, ReportConfig::default());
        assert_eq!(g.len(), 2);
        assert!(g.iter().all(|g| g.final_reward.mean.is_finite()));
    }

    #[test]
    fn aggregates_by_hand() {
        let runs = vec![
            run(
                "a",
                LearnerKind::Slicc,
                0,
                vec![1.0, 2.0, 3.0, 4.0],
                vec![0.0, 0.0, 1.0, 1.0],
            ),
            run(
                "a",
                LearnerKind::Slicc,
                1,
                vec![3.0, 4.0, 5.0, 6.0],
                vec![0.0, 1.0, 1.0, 1.0],
            ),
        ];
        let cfg = ReportConfig {
            window: 2,
            resamples: 500,
        };
        let g = &summarize(&runs, cfg)[0];
        assert_eq!(g.episodes, 4);
        // Smoothed (window 2): seed 0 -> [1, 1.5, 2.5, 3.5], seed 1 -> [3, 3.5, 4.5, 5.5].
        assert_eq!(g.reward.mean, vec![2.0, 2.5, 3.5, 4.5]);
        // The bootstrap of two values can only resample {a, a}, {a, b}, {b, b}.
        assert!(g.reward.lo[3] >= 3.5 && g.reward.hi[3] <= 5.5);
        // Final window = the last 2 episodes' raw mean per seed: 3.5 and 5.5.
        assert_eq!(g.final_reward.mean, 4.5);
        assert_eq!(g.final_success.mean, 1.0);
        // Smoothed success: seed 0 [0, 0, .5, 1] reaches 0.5 at episode 3, 0.8 at 4;
        // seed 1 [0, .5, 1, 1] at 2 and 3.
        assert_eq!(g.reach_half, vec![Some(3), Some(2)]);
        assert_eq!(g.reach_080, vec![Some(4), Some(3)]);
        assert_eq!(g.eval_episodes, vec![2, 4]);
        assert_eq!(g.eval_success.mean, vec![0.5, 1.0]);
        assert_eq!(g.steps_per_second, vec![20.0, 20.0]);
    }

    #[test]
    fn verdicts_follow_the_numbers() {
        let n = 1600;
        let up: Vec<f64> = (0..n)
            .map(|i| -100.0 + (i as f64).min(1000.0) * 0.05)
            .collect();
        let flat: Vec<f64> = vec![-70.0; n];
        let ones = vec![1.0; n];
        let mut runs = vec![
            run("slicc", LearnerKind::Slicc, 0, up.clone(), ones.clone()),
            run(
                "central",
                LearnerKind::Centralized,
                0,
                flat.clone(),
                ones.clone(),
            ),
        ];
        let cfg = ReportConfig {
            window: 100,
            resamples: 100,
        };
        // One seed per algorithm: success ratios cannot be compared.
        let v = verdicts(&summarize(&runs, cfg), 100);
        assert_eq!(v[2].holds, None, "{}", v[2].evidence);
        runs.push(run(
            "slicc",
            LearnerKind::Slicc,
            1,
            up.clone(),
            ones.clone(),
        ));
        runs.push(run("central", LearnerKind::Centralized, 1, flat, ones));
        let g = summarize(&runs, cfg);
        let v = verdicts(&g, 100);
        assert_eq!(v.len(), 3, "{v:?}");
        assert_eq!(v[0].holds, Some(true), "{}", v[0].evidence); // flat at -50 at the end
        assert_eq!(v[1].holds, Some(true), "{}", v[1].evidence); // -50 > -70 from episode ~600
        assert_eq!(v[2].holds, Some(true));
        let reference = Reference {
            episodes: 500,
            success_ratio: 0.75,
        };
        let md = markdown(&g, &v, cfg, Some(&reference), &[("Reward", "reward.svg")]);
        assert!(
            md.contains("succeeds in 0.750 of 500 greedy episodes"),
            "{md}"
        );
        assert!(
            md.contains("| slicc | 2 | 1600 |")
                && md.contains("holds")
                && md.contains("reward.svg")
        );
    }
}
