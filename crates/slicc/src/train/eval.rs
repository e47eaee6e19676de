//! Greedy evaluation (epsilon = 0) of a learner on the transport task, on its own seeded
//! stream, and the per-step trajectory of an episode.

use serde::Serialize;

use super::episode::{EpisodeError, EpisodeRunner};
use crate::env::{RewardPrototype, RewardTerms, RobotState, Simulators, TransportConfig};
use crate::error::ConfigError;
use crate::learn::Learner;
use crate::rng::{self, Stream};

/// Results of a batch of greedy episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Episodes run.
    pub episodes: usize,
    /// Whether the task reports success (a task of the user's own may not: then
    /// `success_ratio` is NaN and the condition counts are 0).
    pub has_success: bool,
    /// Episodes meeting all three success conditions (the task's own success).
    pub successes: usize,
    /// `successes / episodes`.
    pub success_ratio: f64,
    /// Mean reported episode reward.
    pub reward_mean: f64,
    /// Sample standard deviation of the episode reward.
    pub reward_std: f64,
    /// Half-width of the normal 95% confidence interval of the mean reward.
    pub reward_ci95: f64,
    /// Mean episode length.
    pub length_mean: f64,
    /// Each agent's mean episode return and the half-width of its normal 95% interval, in
    /// the learners' order (P first).
    pub agent_returns: Vec<(f64, f64)>,
    /// Episodes failing condition (1): the distance error left 0.1 m at some step.
    pub failed_formation: usize,
    /// Episodes failing condition (2): not at the target speed and heading at the end.
    pub failed_target: usize,
    /// Episodes failing condition (3): shorter than the minimum length.
    pub failed_length: usize,
    /// Episodes that dropped the object (for a user's task, every episode that ended in a
    /// terminal state).
    pub dropped: usize,
    /// Through a doorway: episodes in which a robot or the object touched the wall.
    pub touched_wall: usize,
}

/// One step of a recorded episode.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryStep {
    /// Time (s) after the step.
    pub time: f64,
    /// `[x, y, θ, v]` of P and I (of every robot, P first) after the step.
    pub states: Vec<[f64; 4]>,
    /// `(a^P, a^I)`, one per robot.
    pub actions: Vec<usize>,
    /// `r_int` and each robot's `r_goal` and `r_ap`.
    pub terms: RewardTerms,
    /// `(r^P, r^I)`, one per robot.
    pub rewards: Vec<f64>,
    /// `| ||p^P - p^I|| - σ |` (the formation's largest pair error).
    pub distance_error: f64,
    /// The carried object's `(x, y, θ)`, where the simulator has it as a body (physics).
    pub object: Option<[f64; 3]>,
}

/// The column suffix of each robot in a trajectory CSV, its agent's name in lower case
/// (`env::task::agent_names`): `p`, `i` for the paper's pair, `p`, `i1`, `i2`, .. for more
/// followers.
pub fn robot_suffixes(robots: usize) -> Vec<String> {
    let followers = robots.saturating_sub(1).max(1);
    crate::env::task::agent_names(followers)
        .iter()
        .map(|n| n.to_lowercase())
        .collect()
}

/// The header of a trajectory CSV of `robots` robots. For the pair:
/// `t,time,x_p,y_p,theta_p,v_p,x_i,y_i,theta_i,v_i,action_p,action_i,action_p_name,
/// action_i_name,r_int,r_goal_p,r_goal_i,r_ap_p,r_ap_i,r_p,r_i,distance_error,object_x,
/// object_y,object_theta`; with more followers the same groups hold a column per robot.
pub fn trajectory_header(robots: usize) -> String {
    let sfx = robot_suffixes(robots);
    let each = |f: &dyn Fn(&str) -> String| sfx.iter().map(|s| f(s)).collect::<Vec<_>>();
    let mut cols = vec!["t".to_owned(), "time".to_owned()];
    for s in &sfx {
        cols.extend(["x", "y", "theta", "v"].map(|q| format!("{q}_{s}")));
    }
    cols.extend(each(&|s| format!("action_{s}")));
    cols.extend(each(&|s| format!("action_{s}_name")));
    cols.push("r_int".into());
    cols.extend(each(&|s| format!("r_goal_{s}")));
    cols.extend(each(&|s| format!("r_ap_{s}")));
    cols.extend(each(&|s| format!("r_{s}")));
    cols.extend(["distance_error", "object_x", "object_y", "object_theta"].map(String::from));
    cols.join(",")
}

/// Runs `episodes` greedy episodes, on the environment `simulators` build of `env_config`,
/// with environment randomness from `seed`'s evaluation stream, recording the first episode's trajectory. The robots are as they are after
/// `trained` training episodes: broken if `env_config.malfunction` has started by then. The
/// learner acts with its policy weights (`learn.policy_average`), those `weights.safetensors`
/// holds, and is left acting with its online ones, as training does.
pub fn evaluate(
    simulators: &Simulators,
    env_config: &TransportConfig,
    learner: &mut dyn Learner,
    episodes: usize,
    seed: u64,
    trained: usize,
) -> Result<(EvalReport, Vec<TrajectoryStep>), EvalError> {
    learner.act_with_policy(true);
    let result = evaluate_policy(simulators, env_config, learner, episodes, seed, trained);
    learner.act_with_policy(false);
    result
}

/// The seed of the environment [`evaluate`] builds for a run seeded `seed`: its episodes are
/// this environment's, from its first `reset(None)` on (the ROS simulator bridge replays them).
pub fn environment_seed(seed: u64) -> u64 {
    rand::Rng::next_u64(&mut rng::stream(seed, Stream::Evaluation))
}

/// [`evaluate`] with the learner acting as it is set to.
fn evaluate_policy(
    simulators: &Simulators,
    env_config: &TransportConfig,
    learner: &mut dyn Learner,
    episodes: usize,
    seed: u64,
    trained: usize,
) -> Result<(EvalReport, Vec<TrajectoryStep>), EvalError> {
    let mut env = simulators.build(env_config, environment_seed(seed))?;
    env.set_malfunctioning(env_config.malfunction.active_after(trained));
    let mut runner = EpisodeRunner::new(env.as_ref());
    let prototype: RewardPrototype = env_config.reward;
    let robots = env_config.robots();
    let dt = env_config.dt;
    let mut rewards = Vec::with_capacity(episodes);
    let mut trajectory = Vec::new();
    let mut report = EvalReport {
        episodes,
        has_success: true,
        successes: 0,
        success_ratio: 0.0,
        reward_mean: 0.0,
        reward_std: 0.0,
        reward_ci95: 0.0,
        length_mean: 0.0,
        agent_returns: Vec::new(),
        failed_formation: 0,
        failed_target: 0,
        failed_length: 0,
        dropped: 0,
        touched_wall: 0,
    };
    let mut lengths = 0usize;
    let mut per_agent = vec![Vec::with_capacity(episodes); robots];
    for e in 0..episodes {
        let record = e == 0;
        let s = runner.run(env.as_mut(), learner, 0.0, false, |env, actions, r| {
            if record {
                let info = env.info();
                trajectory.push(TrajectoryStep {
                    time: info.t as f64 * dt,
                    states: env.robots().iter().map(RobotState::to_array).collect(),
                    actions: actions.to_vec(),
                    terms: info.terms,
                    rewards: r.to_vec(),
                    distance_error: info.distance_error,
                    object: env.object_pose(),
                });
            }
        })?;
        let o = env
            .info()
            .outcome
            .expect("a finished episode has an outcome");
        report.successes += o.success() as usize;
        report.failed_formation += !o.kept_formation as usize;
        report.failed_target += !o.reached_target as usize;
        report.failed_length += !o.long_enough as usize;
        report.dropped += o.dropped as usize;
        report.touched_wall += o.touched_wall as usize;
        lengths += s.length;
        rewards.push(prototype.reported(&s.rewards[..robots]));
        for (k, r) in per_agent.iter_mut().enumerate() {
            r.push(s.rewards[k]);
        }
    }
    report.agent_returns = per_agent.iter().map(|r| mean_and_ci(r)).collect();
    let n = episodes.max(1) as f64;
    report.success_ratio = report.successes as f64 / n;
    report.length_mean = lengths as f64 / n;
    (report.reward_mean, report.reward_std, report.reward_ci95) = reward_summary(&rewards);
    Ok((report, trajectory))
}

/// Greedy evaluation of a user's task (for the transport task, [`evaluate`]): `episodes`
/// episodes with the policy weights, ε = 0, on an environment `source` builds with
/// [`environment_seed`]'s seed, each episode reset from its own seed off it where the task
/// does not continue its streams; the task is told it is past `trained` training episodes.
pub fn evaluate_task(
    config: &super::RunConfig,
    source: &super::EnvSource,
    learner: &mut dyn Learner,
    episodes: usize,
    trained: usize,
) -> Result<EvalReport, EvalError> {
    let base = environment_seed(config.seed);
    let mut env = source.build(config, base)?;
    learner.act_with_policy(true);
    let mut runner = EpisodeRunner::new(env.as_ref());
    let mut returns = Vec::with_capacity(episodes);
    let mut per_agent = vec![Vec::with_capacity(episodes); env.agents().len()];
    let (mut successes, mut has_success, mut lengths) = (0, episodes > 0, 0);
    let mut dropped = 0;
    let mut result = Ok(());
    for e in 0..episodes {
        env.begin_episode(trained);
        let seed = (!env.continues_streams()).then(|| rng::episode_seed(base, e as u64));
        match runner.run_from(env.as_mut(), seed, learner, 0.0, false, |_, _, _| {}) {
            Ok(s) => {
                let outcome = env.outcome();
                has_success &= outcome.success.is_some();
                successes += outcome.success.unwrap_or(false) as usize;
                dropped += s.terminated as usize;
                lengths += s.length;
                returns.push(env.team_return(&s.rewards[..env.agents().len()]));
                for (k, r) in per_agent.iter_mut().enumerate() {
                    r.push(s.rewards[k]);
                }
            }
            Err(err) => {
                result = Err(err);
                break;
            }
        }
    }
    learner.act_with_policy(false);
    result?;
    let n = episodes.max(1) as f64;
    let (reward_mean, reward_std, reward_ci95) = reward_summary(&returns);
    Ok(EvalReport {
        episodes,
        has_success,
        successes: if has_success { successes } else { 0 },
        success_ratio: if has_success {
            successes as f64 / n
        } else {
            f64::NAN
        },
        reward_mean,
        reward_std,
        reward_ci95,
        length_mean: lengths as f64 / n,
        agent_returns: per_agent.iter().map(|r| mean_and_ci(r)).collect(),
        failed_formation: 0,
        failed_target: 0,
        failed_length: 0,
        dropped,
        touched_wall: 0,
    })
}

/// The mean of `values` and the half-width of its normal 95% interval.
fn mean_and_ci(values: &[f64]) -> (f64, f64) {
    let (mean, _, ci) = reward_summary(values);
    (mean, ci)
}

/// Mean, sample standard deviation and the half-width of the normal 95% interval of the mean
/// of episode rewards (deviation and half-width 0 for fewer than two; mean 0 for none).
pub fn reward_summary(rewards: &[f64]) -> (f64, f64, f64) {
    let n = rewards.len().max(1) as f64;
    let mean = rewards.iter().sum::<f64>() / n;
    if rewards.len() < 2 {
        return (mean, 0.0, 0.0);
    }
    let var = rewards.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let std = var.sqrt();
    (mean, std, 1.96 * std / n.sqrt())
}

/// Evaluation failed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The environment config is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An episode failed.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
}

/// A recorded episode as CSV: the header, then one line per step.
pub fn trajectory_csv(steps: &[TrajectoryStep], actions: &crate::env::ActionSet) -> String {
    let robots = steps.first().map_or(2, |s| s.states.len());
    let mut text = format!("{}\n", trajectory_header(robots));
    for (t, step) in steps.iter().enumerate() {
        text.push_str(&step.csv(t + 1, actions));
        text.push('\n');
    }
    text
}

/// A trajectory CSV that cannot be read back: the file and what is wrong (with the line and
/// column of a bad value).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct TrajectoryFileError {
    /// The file.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

/// Reads back a trajectory written by [`trajectory_csv`] (`slicc eval --trajectory`, `slicc
/// transfer`), by column name. Time, both robots' states and the distance error must be
/// there; actions, reward terms and rewards are read when present (0 otherwise), the object's
/// pose when its columns hold values (the kinematic task leaves them empty). Every value read
/// must be a finite number: an error names its line and column.
pub fn read_trajectory_csv(
    path: &std::path::Path,
) -> Result<Vec<TrajectoryStep>, TrajectoryFileError> {
    let fail = |message: String| TrajectoryFileError {
        path: path.display().to_string(),
        message,
    };
    let table = super::csv_table::CsvTable::read(path).map_err(|e| fail(e.message))?;
    let columns = TrajectoryColumns::find(&table).map_err(fail)?;
    let steps = table
        .rows
        .iter()
        .map(|row| columns.step(&table, row).map_err(fail))
        .collect::<Result<Vec<_>, _>>()?;
    if steps.is_empty() {
        return Err(fail("no steps".into()));
    }
    Ok(steps)
}

/// A column that may be absent, with its name for messages.
type Optional = (Option<usize>, String);

/// Where a trajectory file keeps each value of a step ([`read_trajectory_csv`]).
struct TrajectoryColumns {
    robots: usize,
    time: usize,
    /// Per robot, the columns of `x, y, theta, v`.
    states: Vec<Vec<usize>>,
    distance: usize,
    actions: Vec<Optional>,
    goals: Vec<Optional>,
    preferences: Vec<Optional>,
    rewards: Vec<Optional>,
    interaction: Optional,
    object: Option<Vec<usize>>,
}

impl TrajectoryColumns {
    /// The columns of `table`'s header; an error names a required one that is missing.
    fn find(table: &super::csv_table::CsvTable) -> Result<Self, String> {
        let find = |name: &str| table.column(name);
        // The pair's columns end in `_i`; a team's in `_i1`, `_i2`, ..
        let robots = if find("x_i").is_some() {
            2
        } else {
            1 + (1..crate::env::MAX_ROBOTS)
                .take_while(|j| find(&format!("x_i{j}")).is_some())
                .count()
        };
        let sfx = robot_suffixes(robots);
        let column = |name: String| {
            find(&name).ok_or_else(|| {
                format!(
                    "no column `{name}`: is this a trajectory from `slicc eval --trajectory` or `slicc transfer`?"
                )
            })
        };
        // Required columns in the order their absence is reported.
        let time = column("time".into())?;
        let states = sfx
            .iter()
            .map(|s| {
                ["x", "y", "theta", "v"]
                    .iter()
                    .map(|q| column(format!("{q}_{s}")))
                    .collect::<Result<Vec<_>, _>>()
            })
            .collect::<Result<Vec<_>, _>>()?;
        let distance = column("distance_error".into())?;
        let optional = |f: &dyn Fn(&str) -> String| -> Vec<Optional> {
            sfx.iter().map(|s| (find(&f(s)), f(s))).collect()
        };
        Ok(Self {
            robots,
            time,
            states,
            distance,
            actions: optional(&|s| format!("action_{s}")),
            goals: optional(&|s| format!("r_goal_{s}")),
            preferences: optional(&|s| format!("r_ap_{s}")),
            rewards: optional(&|s| format!("r_{s}")),
            interaction: (find("r_int"), "r_int".to_owned()),
            object: ["object_x", "object_y", "object_theta"]
                .iter()
                .map(|n| find(n))
                .collect(),
        })
    }

    /// The step one row holds: every value read must be a finite number (an `inf` would
    /// make a drawing's bounds infinite, a `NaN` be drawn nowhere), an action an index.
    fn step(
        &self,
        table: &super::csv_table::CsvTable,
        row: &super::csv_table::CsvRow,
    ) -> Result<TrajectoryStep, String> {
        let f = &row.fields;
        let finite = |column: usize| table.finite(row, column).map_err(|e| e.message);
        let maybe = |(col, _): &Optional| col.map_or(Ok(0.0), finite);
        let action = |(col, name): &Optional| -> Result<usize, String> {
            match col {
                Some(c) => f.get(*c).and_then(|s| s.parse().ok()).ok_or_else(|| {
                    format!(
                        "line {}, column {} (`{name}`): `{}` is not an action index",
                        row.line,
                        c + 1,
                        f.get(*c).map_or("", String::as_str)
                    )
                }),
                None => Ok(0),
            }
        };
        let mut terms = RewardTerms {
            robots: self.robots,
            interaction: maybe(&self.interaction)?,
            ..RewardTerms::default()
        };
        for k in 0..self.robots {
            terms.goal[k] = maybe(&self.goals[k])?;
            terms.preference[k] = maybe(&self.preferences[k])?;
        }
        let mut states = Vec::with_capacity(self.robots);
        for cols in &self.states {
            let mut q = [0.0; 4];
            for (v, &c) in q.iter_mut().zip(cols) {
                *v = finite(c)?;
            }
            states.push(q);
        }
        Ok(TrajectoryStep {
            time: finite(self.time)?,
            states,
            actions: self.actions.iter().map(action).collect::<Result<_, _>>()?,
            terms,
            rewards: self.rewards.iter().map(maybe).collect::<Result<_, _>>()?,
            distance_error: finite(self.distance)?,
            object: match &self.object {
                Some(c) if c.iter().all(|&k| f.get(k).is_some_and(|s| !s.is_empty())) => {
                    Some([finite(c[0])?, finite(c[1])?, finite(c[2])?])
                }
                _ => None,
            },
        })
    }
}

impl TrajectoryStep {
    /// The CSV line for step `t` (1-based), with action names from `actions`, in the columns
    /// of [`trajectory_header`].
    pub fn csv(&self, t: usize, names: &crate::env::ActionSet) -> String {
        let n = self.states.len();
        let mut f: Vec<String> = vec![t.to_string(), self.time.to_string()];
        for s in &self.states {
            f.extend(s.iter().map(f64::to_string));
        }
        f.extend(self.actions.iter().map(usize::to_string));
        f.extend(self.actions.iter().map(|&a| names.name(a).to_string()));
        f.push(self.terms.interaction.to_string());
        f.extend(self.terms.goal[..n].iter().map(f64::to_string));
        f.extend(self.terms.preference[..n].iter().map(f64::to_string));
        f.extend(self.rewards.iter().map(f64::to_string));
        f.push(self.distance_error.to_string());
        match self.object {
            Some(pose) => f.extend(pose.iter().map(f64::to_string)),
            None => f.extend([String::new(), String::new(), String::new()]),
        }
        f.join(",")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pairs_header_is_the_published_one_and_a_teams_reads_back() {
        assert_eq!(
            trajectory_header(2),
            "t,time,x_p,y_p,theta_p,v_p,x_i,y_i,theta_i,v_i,action_p,action_i,action_p_name,\
action_i_name,r_int,r_goal_p,r_goal_i,r_ap_p,r_ap_i,r_p,r_i,distance_error,object_x,object_y,object_theta"
        );
        let mut terms = RewardTerms {
            robots: 3,
            interaction: -0.05,
            ..RewardTerms::default()
        };
        terms.goal[..3].copy_from_slice(&[-0.1, -0.2, -0.3]);
        terms.preference[..3].copy_from_slice(&[0.05, -0.02, 0.05]);
        let steps = [TrajectoryStep {
            time: 0.1,
            states: vec![
                [0.0, 0.25, 0.1, 0.02],
                [0.0, -0.25, 0.0, 0.0],
                [-0.43, 0.0, -0.1, 0.04],
            ],
            actions: vec![3, 0, 8],
            terms,
            rewards: vec![-0.1, -0.22, -0.25],
            distance_error: 0.01,
            object: None,
        }];
        let text = trajectory_csv(&steps, &Default::default());
        assert!(
            text.starts_with("t,time,x_p,y_p,theta_p,v_p,x_i1,"),
            "{text}"
        );
        assert!(text.contains(",r_goal_p,r_goal_i1,r_goal_i2,"), "{text}");
        let dir = std::env::temp_dir().join(format!("slicc-team-traj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.csv");
        std::fs::write(&path, text).unwrap();
        assert_eq!(read_trajectory_csv(&path).unwrap(), steps);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_trajectory_reads_back_as_it_was_written() {
        let step = |k: f64, object| TrajectoryStep {
            time: 0.1 * k,
            states: vec![[k, -0.25 * k, 0.785, 0.15], [k + 1e-9, 0.25, -3.1, 0.0]],
            actions: vec![3, 8],
            terms: RewardTerms::pair(-0.01 * k, [-0.3, -0.2], [0.05, -0.02]),
            rewards: vec![-0.26, -0.17],
            distance_error: 0.0123,
            object,
        };
        let steps = [step(1.0, None), step(2.0, Some([0.5, -0.125, 1.0e-3]))];
        let dir = std::env::temp_dir().join(format!("slicc-traj-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.csv");
        std::fs::write(&path, trajectory_csv(&steps, &Default::default())).unwrap();
        assert_eq!(read_trajectory_csv(&path).unwrap(), steps);
        // A bad value is named by line and column.
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace("0.785", "inf");
        std::fs::write(&path, text).unwrap();
        let e = read_trajectory_csv(&path).unwrap_err().to_string();
        assert!(e.contains("line 2, column 5 (`theta_p`)"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
