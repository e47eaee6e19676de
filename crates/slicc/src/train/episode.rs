//! One episode of Algorithm 1 (lines 3-13): observe, act by the learner's rule with
//! exploration, step the environment, store the transition, and take one gradient step per
//! environment step once the replay buffer holds a minibatch.

use crate::env::{EnvError, MultiAgentEnv};
use crate::learn::{LearnError, Learner, Transition};

/// What happened in one episode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeSummary {
    /// Steps taken.
    pub length: usize,
    /// Summed `(r^P, r^I)`.
    pub rewards: [f64; 2],
    /// Ended in a terminal state (vs. the time limit).
    pub terminated: bool,
    /// Mean TD loss per network over the episode's updates (`NaN` if none were made).
    pub mean_losses: [f64; 2],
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

/// Reusable observation buffers, so episodes allocate nothing.
#[derive(Debug, Clone)]
pub struct EpisodeRunner {
    obs: [Vec<f32>; 2],
    next_obs: [Vec<f32>; 2],
    rewards: [f64; 2],
}

impl EpisodeRunner {
    /// Buffers sized for `env`'s agents.
    pub fn new<E: MultiAgentEnv + ?Sized>(env: &E) -> Self {
        let a = env.agents();
        Self {
            obs: [
                vec![0.0; a[0].observation_size],
                vec![0.0; a[1].observation_size],
            ],
            next_obs: [
                vec![0.0; a[0].observation_size],
                vec![0.0; a[1].observation_size],
            ],
            rewards: [0.0; 2],
        }
    }

    /// Runs one episode from `env.reset(None)`. With `learn`, every transition is stored and
    /// followed by one gradient step; without, the learner is only asked for actions.
    /// `on_step` sees the environment after every step (for trajectories).
    pub fn run<E: MultiAgentEnv + ?Sized>(
        &mut self,
        env: &mut E,
        learner: &mut dyn Learner,
        epsilon: f64,
        learn: bool,
        mut on_step: impl FnMut(&E, [usize; 2], [f64; 2]),
    ) -> Result<EpisodeSummary, EpisodeError> {
        env.reset(None);
        for k in 0..2 {
            env.observe(k, &mut self.obs[k]);
        }
        let mut summary = EpisodeSummary::default();
        let mut loss_sums = [0.0f64; 2];
        let mut loss_counts = [0usize; 2];
        loop {
            let actions = learner.act([&self.obs[0], &self.obs[1]], epsilon)?;
            let status = env.step(&actions, &mut self.rewards)?;
            for k in 0..2 {
                env.observe(k, &mut self.next_obs[k]);
                summary.rewards[k] += self.rewards[k];
            }
            summary.length += 1;
            on_step(env, actions, self.rewards);
            if learn {
                learner.remember(&Transition {
                    obs: [&self.obs[0], &self.obs[1]],
                    actions,
                    rewards: self.rewards,
                    next_obs: [&self.next_obs[0], &self.next_obs[1]],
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
            if status.done() {
                summary.terminated = status.terminated;
                break;
            }
        }
        for k in 0..2 {
            summary.mean_losses[k] = if loss_counts[k] > 0 {
                loss_sums[k] / loss_counts[k] as f64
            } else {
                f64::NAN
            };
        }
        Ok(summary)
    }
}
