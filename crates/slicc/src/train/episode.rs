//! One episode of Algorithm 1 (lines 3-13): observe, act by the learner's rule with
//! exploration, step the environment, store the transition, and take one gradient step per
//! environment step once the replay buffer holds a minibatch.

use crate::env::{EnvError, MAX_ROBOTS, MultiAgentEnv};
use crate::learn::{LearnError, Learner, Transition};

/// What happened in one episode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeSummary {
    /// Steps taken.
    pub length: usize,
    /// Each agent's summed reward, `(r^P, r^I)` (`(r^P, r^I_1, ..)`; slots past the team 0).
    pub rewards: [f64; MAX_ROBOTS],
    /// Ended in a terminal state (vs. the time limit).
    pub terminated: bool,
    /// Mean TD loss per network over the episode's updates (`NaN` if none were made).
    pub mean_losses: [f64; MAX_ROBOTS],
    /// Gradient steps taken during the episode.
    pub updates: usize,
}

/// An episode failed.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    /// The environment refused a step.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A network diverged.
    #[error(transparent)]
    Learn(#[from] LearnError),
}

/// Reusable observation and action buffers, so episodes allocate nothing.
#[derive(Debug, Clone)]
pub struct EpisodeRunner {
    obs: Vec<Vec<f32>>,
    next_obs: Vec<Vec<f32>>,
    /// The task's global state and the next one (empty for a task without one).
    state: Vec<f32>,
    next_state: Vec<f32>,
    actions: Vec<usize>,
    rewards: Vec<f64>,
}

/// Refuses a step whose observations or rewards are not all finite.
fn check_finite<E: MultiAgentEnv + ?Sized>(
    env: &E,
    obs: &[Vec<f32>],
    rewards: &[f64],
    step: usize,
) -> Result<(), EnvError> {
    let agents = env.agents();
    for (k, r) in rewards.iter().enumerate() {
        if !r.is_finite() {
            return Err(EnvError::Task {
                message: format!(
                    "step {step}: agent {} ({}) was given the reward {r}: a reward must be a finite number",
                    k, agents[k].name
                ),
            });
        }
    }
    for (k, o) in obs.iter().enumerate() {
        if let Some(i) = o.iter().position(|v| !v.is_finite()) {
            // A view that could not observe (P's view of a state() that failed) says why.
            if let Some(e) = env.observe_error() {
                return Err(e);
            }
            return Err(EnvError::Task {
                message: format!(
                    "step {step}: agent {} ({}) observes {} at index {i}: an observation must be finite numbers",
                    k, agents[k].name, o[i]
                ),
            });
        }
    }
    Ok(())
}

/// Refuses a global state that is not all finite, after `step` steps (0: the reset's).
fn check_state(state: &[f32], step: usize) -> Result<(), EnvError> {
    match state.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(EnvError::Task {
            message: format!(
                "step {step}: the global state holds {} at index {i}: a state must be finite \
                 numbers",
                state[i]
            ),
        }),
        None => Ok(()),
    }
}

/// The first `n` observations as the slices a learner reads.
fn views(obs: &[Vec<f32>]) -> [&[f32]; MAX_ROBOTS] {
    let mut out: [&[f32]; MAX_ROBOTS] = [&[]; MAX_ROBOTS];
    for (view, o) in out.iter_mut().zip(obs) {
        *view = o;
    }
    out
}

impl EpisodeRunner {
    /// Buffers sized for `env`'s agents.
    pub fn new<E: MultiAgentEnv + ?Sized>(env: &E) -> Self {
        let a = env.agents();
        let sized = || a.iter().map(|s| vec![0.0; s.observation_size]).collect();
        let state_size = env.state_spec().map_or(0, |s| s.size);
        Self {
            obs: sized(),
            next_obs: sized(),
            state: vec![0.0; state_size],
            next_state: vec![0.0; state_size],
            actions: vec![0; a.len()],
            rewards: vec![0.0; a.len()],
        }
    }

    /// Runs one episode from `env.reset(None)`. With `learn`, every transition is stored and
    /// followed by one gradient step; without, the learner is only asked for actions.
    /// `on_step` sees the environment, the joint action and the rewards after every step
    /// (for trajectories).
    pub fn run<E: MultiAgentEnv + ?Sized>(
        &mut self,
        env: &mut E,
        learner: &mut dyn Learner,
        epsilon: f64,
        learn: bool,
        on_step: impl FnMut(&E, &[usize], &[f64]),
    ) -> Result<EpisodeSummary, EpisodeError> {
        self.run_from(env, None, learner, epsilon, learn, on_step)
    }

    /// [`EpisodeRunner::run`] from `env.reset(seed)`.
    pub fn run_from<E: MultiAgentEnv + ?Sized>(
        &mut self,
        env: &mut E,
        seed: Option<u64>,
        learner: &mut dyn Learner,
        epsilon: f64,
        learn: bool,
        mut on_step: impl FnMut(&E, &[usize], &[f64]),
    ) -> Result<EpisodeSummary, EpisodeError> {
        let n = self.actions.len();
        // The task's state, read only where the learner stores it for training.
        let with_state = learn && learner.uses_state();
        if with_state && self.state.is_empty() {
            return Err(EnvError::Task {
                message: "the learner trains on the task's global state, but the task has none \
                          (MultiAgentEnv::state_spec is None)"
                    .into(),
            }
            .into());
        }
        env.reset(seed);
        for k in 0..n {
            env.observe(k, &mut self.obs[k]);
        }
        check_finite(env, &self.obs[..n], &[], 0)?;
        if with_state {
            env.state(&mut self.state)?;
            check_state(&self.state, 0)?;
        }
        let mut summary = EpisodeSummary::default();
        let mut loss_sums = [0.0f64; MAX_ROBOTS];
        let mut loss_counts = [0usize; MAX_ROBOTS];
        loop {
            learner.act(&views(&self.obs)[..n], epsilon, &mut self.actions)?;
            let status = env.step(&self.actions, &mut self.rewards)?;
            for k in 0..n {
                env.observe(k, &mut self.next_obs[k]);
                summary.rewards[k] += self.rewards[k];
            }
            summary.length += 1;
            // A task's NaN would surface as a diverged network, and the advice to lower the
            // learning rate would be wrong: name the agent, the step and the value.
            check_finite(env, &self.next_obs[..n], &self.rewards, summary.length)?;
            if with_state {
                env.state(&mut self.next_state)?;
                check_state(&self.next_state, summary.length)?;
            }
            on_step(env, &self.actions, &self.rewards);
            if learn {
                let (state, next_state): (&[f32], &[f32]) = if with_state {
                    (&self.state, &self.next_state)
                } else {
                    (&[], &[])
                };
                learner.remember(&Transition {
                    obs: &views(&self.obs)[..n],
                    actions: &self.actions,
                    rewards: &self.rewards,
                    next_obs: &views(&self.next_obs)[..n],
                    state,
                    next_state,
                    terminated: status.terminated,
                });
                if let Some(stats) = learner.learn()? {
                    summary.updates += 1;
                    for (k, l) in stats.losses.iter().enumerate() {
                        if let Some(l) = l {
                            loss_sums[k] += *l as f64;
                            loss_counts[k] += 1;
                        }
                    }
                }
            }
            std::mem::swap(&mut self.obs, &mut self.next_obs);
            std::mem::swap(&mut self.state, &mut self.next_state);
            if status.done() {
                summary.terminated = status.terminated;
                break;
            }
        }
        for k in 0..MAX_ROBOTS {
            summary.mean_losses[k] = if loss_counts[k] > 0 {
                loss_sums[k] / loss_counts[k] as f64
            } else {
                f64::NAN
            };
        }
        Ok(summary)
    }
}
