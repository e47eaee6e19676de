//! Centralized DQN, the paper's baseline (section V-B, Fig. 4b): one network over `o^P` whose
//! 9x9 output is a Q-table over joint actions; both robots play its joint argmax, and it learns
//! from the shared reward `r^g` (`env.reward = "global"`).

use super::config::LearnConfig;
use super::experience::{Experience, joint_columns};
use super::learner::{Decision, LearnError, LearnStats, Learner, LearnerKind, explore};
use super::qnet::{QNetwork, td_targets};
use super::replay::{Batch, Transition};
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::env::AgentSpec;
use crate::game::{PayoffMatrix, joint_argmax};
use crate::nn::Mlp;
use crate::rng::{self, Stream};

/// The centralized learner.
#[derive(Debug, Clone)]
pub struct Centralized {
    config: LearnConfig,
    n_p: usize,
    n_i: usize,
    c: QNetwork,
    experience: Experience,
    next_max: Vec<f32>,
    targets: Vec<f32>,
    joint_cols: Vec<usize>,
}

impl Centralized {
    /// A new learner; it observes agent 0's observation (`o^P`, the full state).
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let (n_p, n_i) = (agents[0].action_count, agents[1].action_count);
        let obs = [agents[0].observation_size, agents[1].observation_size];
        let mut init = rng::stream(seed, Stream::NetworkInit);
        let c = QNetwork::new("C", obs[0], n_p * n_i, config, &mut init)
            .with_input_scale(config.input_scale(&agents[0]).as_deref());
        let b = config.batch_size;
        Self {
            config: config.clone(),
            n_p,
            n_i,
            c,
            experience: Experience::new(config.replay_capacity, b, obs, [n_p, n_i], seed),
            next_max: vec![0.0; b],
            targets: vec![0.0; b],
            joint_cols: vec![0; b],
        }
    }

    /// The joint Q-table at `o^P` and its argmax.
    pub fn decide(&mut self, obs_p: &[f32]) -> Result<((usize, usize), Vec<f32>), LearnError> {
        let q = self.c.q_values(obs_p).to_vec();
        let m =
            PayoffMatrix::new(&q, self.n_p, self.n_i).map_err(|e| LearnError::from_game("C", e))?;
        let a = joint_argmax(&m).map_err(|e| LearnError::from_game("C", e))?;
        Ok((a, q))
    }

    /// `ℓ = r^g + γ max_{u^P, u^I} Q(o^P', u^P, u^I)`, the reward alone on a terminal
    /// transition; `r^g` is agent 0's reward (both agents get `r^g` under `reward = "global"`).
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        self.c.next_max(batch, 0, &mut self.next_max, None)?;
        let gamma = self.config.gamma as f32;
        td_targets(
            &batch.rewards[0],
            &batch.terminated,
            &self.next_max,
            gamma,
            &mut self.targets,
        );
        Ok(())
    }

    /// The targets of the last [`Centralized::compute_targets`].
    pub fn targets(&self) -> &[f32] {
        &self.targets
    }

    /// The network.
    pub fn q_network(&self) -> &QNetwork {
        &self.c
    }
}

impl Learner for Centralized {
    fn kind(&self) -> LearnerKind {
        LearnerKind::Centralized
    }

    fn act(&mut self, obs: [&[f32]; 2], epsilon: f64) -> Result<[usize; 2], LearnError> {
        let q = self.c.q_values(obs[0]);
        let m =
            PayoffMatrix::new(q, self.n_p, self.n_i).map_err(|e| LearnError::from_game("C", e))?;
        let (a_p, a_i) = joint_argmax(&m).map_err(|e| LearnError::from_game("C", e))?;
        // Exploration is per robot, as for the other learners.
        let rng = &mut self.experience.explore_rng;
        Ok([
            explore(rng, epsilon, self.n_p, a_p),
            explore(rng, epsilon, self.n_i, a_i),
        ])
    }

    fn explain(&mut self, obs: [&[f32]; 2]) -> Result<Decision, LearnError> {
        let (joint, q) = self.decide(obs[0])?;
        Ok(Decision::Centralized { q, joint })
    }

    fn remember(&mut self, transition: &Transition) {
        self.experience.remember(transition);
    }

    fn learn(&mut self) -> Result<Option<LearnStats>, LearnError> {
        let Some(batch) = self.experience.sample() else {
            return Ok(None);
        };
        let stats = self.compute_targets(&batch).and_then(|()| {
            let a = &batch.actions;
            joint_columns(&a[0], &a[1], self.n_i, &mut self.joint_cols);
            let loss = self
                .c
                .fit(&batch.obs[0], batch.len, &self.joint_cols, &self.targets)?;
            Ok(LearnStats {
                losses: [Some(loss), None],
            })
        });
        self.experience.recycle(batch);
        stats.map(Some)
    }

    fn networks(&self) -> Vec<(&'static str, &Mlp)> {
        vec![("C", self.c.policy())]
    }

    fn networks_mut(&mut self) -> Vec<(&'static str, &mut Mlp)> {
        vec![("C", self.c.online_mut())]
    }

    fn bootstrap_cache_hits(&self) -> (u64, u64) {
        self.c.cache_hits()
    }

    fn sync_targets(&mut self) {
        self.c.sync_to_online();
    }

    fn act_with_policy(&mut self, on: bool) {
        self.c.act_with_policy(on);
    }

    fn set_learning_rate(&mut self, learning_rate: f64) {
        self.c.set_learning_rate(learning_rate);
    }

    fn save_state(&self, w: &mut StateWriter) {
        self.c.save_state(w);
        self.experience.save_state(w);
    }

    fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        self.c.load_state(r)?;
        self.experience.load_state(r)?;
        Ok(())
    }
}
