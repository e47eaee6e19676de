//! A one-state bimatrix game as a [`MultiAgentEnv`]: every episode is one step from the same
//! observation. Its Stackelberg outcome is known in closed form, which makes it the smallest
//! problem on which a learner can be checked against the stage game it should learn.

use super::api::{AgentSpec, EnvError, MultiAgentEnv, StepStatus};

/// Payoffs `reward_p[a_P * n_I + a_I]` and `reward_i[a_P * n_I + a_I]`, one step per episode.
#[derive(Debug, Clone)]
pub struct MatrixGame {
    agents: [AgentSpec; 2],
    reward_p: Vec<f64>,
    reward_i: Vec<f64>,
    done: bool,
    last: [f64; 2],
}

impl MatrixGame {
    /// A game with `n_p x n_i` payoff tables (row-major, P's action picks the row).
    pub fn new(n_p: usize, n_i: usize, reward_p: Vec<f64>, reward_i: Vec<f64>) -> Self {
        assert_eq!(reward_p.len(), n_p * n_i, "reward_p must be n_p x n_i");
        assert_eq!(reward_i.len(), n_p * n_i, "reward_i must be n_p x n_i");
        Self {
            agents: [
                AgentSpec {
                    name: "P",
                    observation_size: 2,
                    action_count: n_p,
                    observation_scale: vec![1.0; 2],
                },
                AgentSpec {
                    name: "I",
                    observation_size: 1,
                    action_count: n_i,
                    observation_scale: vec![1.0],
                },
            ],
            reward_p,
            reward_i,
            done: true,
            last: [0.0; 2],
        }
    }
}

impl MatrixGame {
    /// The payoffs of the last step, `[r^P, r^I]`.
    pub fn info(&self) -> &[f64; 2] {
        &self.last
    }
}

impl MultiAgentEnv for MatrixGame {
    fn agents(&self) -> &[AgentSpec] {
        &self.agents
    }

    fn reset(&mut self, _seed: Option<u64>) {
        self.done = false;
    }

    fn observe(&self, _agent: usize, out: &mut [f32]) {
        out.fill(1.0); // one state
    }

    fn step(&mut self, actions: &[usize], rewards: &mut [f64]) -> Result<StepStatus, EnvError> {
        if self.done {
            return Err(EnvError::EpisodeOver);
        }
        for (k, &a) in actions.iter().enumerate() {
            if a >= self.agents[k].action_count {
                return Err(EnvError::InvalidAction {
                    agent: k,
                    action: a,
                    count: self.agents[k].action_count,
                });
            }
        }
        let j = actions[0] * self.agents[1].action_count + actions[1];
        self.last = [self.reward_p[j], self.reward_i[j]];
        rewards[..2].copy_from_slice(&self.last);
        self.done = true;
        Ok(StepStatus {
            terminated: true,
            truncated: false,
        })
    }
}
