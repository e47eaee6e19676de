//! Greedy evaluation (epsilon = 0) of a learner on the transport task, on its own seeded
//! stream, and the per-step trajectory of an episode.

use serde::Serialize;

use super::episode::{EpisodeError, EpisodeRunner};
use crate::env::{RewardPrototype, TransportConfig};
use crate::error::ConfigError;
use crate::learn::Learner;
use crate::rng::{self, Stream};

/// Results of a batch of greedy episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Episodes run.
    pub episodes: usize,
    /// Episodes meeting all three success conditions.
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
    /// Episodes failing condition (1): the distance error left 0.1 m at some step.
    pub failed_formation: usize,
    /// Episodes failing condition (2): not at the target speed and heading at the end.
    pub failed_target: usize,
    /// Episodes failing condition (3): shorter than the minimum length.
    pub failed_length: usize,
    /// Episodes that dropped the object (terminated).
    pub dropped: usize,
}

/// One step of a recorded episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryStep {
    /// Time (s) after the step.
    pub time: f64,
    /// `[x, y, θ, v]` of P and I after the step.
    pub states: [[f64; 4]; 2],
    /// `(a^P, a^I)`.
    pub actions: [usize; 2],
    /// `r_int, r_goal^P, r_goal^I, r_ap^P, r_ap^I`.
    pub terms: [f64; 5],
    /// `(r^P, r^I)`.
    pub rewards: [f64; 2],
    /// `| ||p^P - p^I|| - σ |`.
    pub distance_error: f64,
    /// The carried object's `(x, y, θ)`, where the simulator has it as a body (physics).
    pub object: Option<[f64; 3]>,
}

/// The header of a trajectory CSV.
pub const TRAJECTORY_HEADER: &str = "t,time,x_p,y_p,theta_p,v_p,x_i,y_i,theta_i,v_i,action_p,action_i,\
action_p_name,action_i_name,r_int,r_goal_p,r_goal_i,r_ap_p,r_ap_i,r_p,r_i,distance_error,object_x,object_y,object_theta";

/// Runs `episodes` greedy episodes with environment randomness from `seed`'s evaluation
/// stream, recording the first episode's trajectory. The robots are as they are after
/// `trained` training episodes: broken if `env_config.malfunction` has started by then.
pub fn evaluate(
    env_config: &TransportConfig,
    learner: &mut dyn Learner,
    episodes: usize,
    seed: u64,
    trained: usize,
) -> Result<(EvalReport, Vec<TrajectoryStep>), EvalError> {
    let eval_seed = rand::Rng::next_u64(&mut rng::stream(seed, Stream::Evaluation));
    let mut env = crate::env::build_task(env_config, eval_seed)?;
    env.set_malfunctioning(env_config.malfunction.active_after(trained));
    let mut runner = EpisodeRunner::new(env.as_ref());
    let prototype: RewardPrototype = env_config.reward;
    let dt = env_config.dt;
    let mut rewards = Vec::with_capacity(episodes);
    let mut trajectory = Vec::new();
    let mut report = EvalReport {
        episodes,
        successes: 0,
        success_ratio: 0.0,
        reward_mean: 0.0,
        reward_std: 0.0,
        reward_ci95: 0.0,
        length_mean: 0.0,
        failed_formation: 0,
        failed_target: 0,
        failed_length: 0,
        dropped: 0,
    };
    let mut lengths = 0usize;
    for e in 0..episodes {
        let record = e == 0;
        let s = runner.run(env.as_mut(), learner, 0.0, false, |env, actions, r| {
            if record {
                let info = env.info();
                let [p, i] = env.robots();
                let t = info.terms;
                trajectory.push(TrajectoryStep {
                    time: info.t as f64 * dt,
                    states: [p.to_array(), i.to_array()],
                    actions,
                    terms: [
                        t.interaction,
                        t.goal_p,
                        t.goal_i,
                        t.preference_p,
                        t.preference_i,
                    ],
                    rewards: r,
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
        report.dropped += o.terminated as usize;
        lengths += s.length;
        rewards.push(prototype.reported(s.rewards));
    }
    let n = episodes.max(1) as f64;
    report.success_ratio = report.successes as f64 / n;
    report.length_mean = lengths as f64 / n;
    (report.reward_mean, report.reward_std, report.reward_ci95) = reward_summary(&rewards);
    Ok((report, trajectory))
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
    let mut text = format!("{TRAJECTORY_HEADER}\n");
    for (t, step) in steps.iter().enumerate() {
        text.push_str(&step.csv(t + 1, actions));
        text.push('\n');
    }
    text
}

impl TrajectoryStep {
    /// The CSV line for step `t` (1-based), with action names from `actions`.
    pub fn csv(&self, t: usize, names: &crate::env::ActionSet) -> String {
        let s = &self.states;
        let object = match self.object {
            Some([x, y, theta]) => format!("{x},{y},{theta}"),
            None => ",,".to_owned(),
        };
        format!(
            "{t},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{object}",
            self.time,
            s[0][0],
            s[0][1],
            s[0][2],
            s[0][3],
            s[1][0],
            s[1][1],
            s[1][2],
            s[1][3],
            self.actions[0],
            self.actions[1],
            names.name(self.actions[0]),
            names.name(self.actions[1]),
            self.terms[0],
            self.terms[1],
            self.terms[2],
            self.terms[3],
            self.terms[4],
            self.rewards[0],
            self.rewards[1],
            self.distance_error
        )
    }
}
