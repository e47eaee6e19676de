//! Independent DQN (paper section V-B-1): P and I each learn `Q^k(o^k, a^k)` over their own
//! actions from their own reward, each treating the other robot as part of the environment.

use super::config::LearnConfig;
use super::experience::Experience;
use super::learner::{Decision, LearnError, LearnStats, Learner, LearnerKind, explore};
use super::qnet::{QNetwork, td_targets};
use super::replay::{Batch, Transition};
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::env::AgentSpec;
use crate::game::argmax;
use crate::nn::Mlp;
use crate::rng::{self, Stream};

/// Two independent learners sharing nothing but the replay of joint transitions.
#[derive(Debug, Clone)]
pub struct Independent {
    config: LearnConfig,
    nets: [QNetwork; 2],
    actions: [usize; 2],
    experience: Experience,
    next_max: Vec<f32>,
    targets: Vec<f32>,
}

impl Independent {
    /// A new pair of learners.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        let obs = [agents[0].observation_size, agents[1].observation_size];
        let actions = [agents[0].action_count, agents[1].action_count];
        let mut init = rng::stream(seed, Stream::NetworkInit);
        let p = QNetwork::new("P", obs[0], actions[0], config, &mut init)
            .with_input_scale(config.input_scale(&agents[0]).as_deref());
        let i = QNetwork::new("I", obs[1], actions[1], config, &mut init)
            .with_input_scale(config.input_scale(&agents[1]).as_deref())
            // One activation buffer for both: they run one after another in a step.
            .sharing_scratch_with(&p);
        let b = config.batch_size;
        Self {
            config: config.clone(),
            nets: [p, i],
            actions,
            experience: Experience::new(config.replay_capacity, b, obs, actions, seed),
            next_max: vec![0.0; b],
            targets: vec![0.0; b],
        }
    }

    /// Each agent's Q-values and greedy action.
    pub fn decide(&mut self, obs: [&[f32]; 2]) -> Result<[(usize, Vec<f32>); 2], LearnError> {
        let mut out: [(usize, Vec<f32>); 2] = Default::default();
        for k in 0..2 {
            let name = self.nets[k].name();
            let q = self.nets[k].q_values(obs[k]).to_vec();
            let a = argmax(&q, name).map_err(|e| LearnError::from_game(name, e))?;
            out[k] = (a, q);
        }
        Ok(out)
    }

    /// P's and I's networks.
    pub fn q_networks(&self) -> [&QNetwork; 2] {
        [&self.nets[0], &self.nets[1]]
    }

    /// Each robot's own DQN step: `ℓ^k = r^k + γ max_u Q^k(o^k', u)`, then a gradient step.
    fn fit_both(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        let mut stats = LearnStats::default();
        let gamma = self.config.gamma as f32;
        for k in 0..2 {
            self.nets[k].next_max(batch, k, &mut self.next_max, None)?;
            let (r, done) = (&batch.rewards[k], &batch.terminated);
            td_targets(r, done, &self.next_max, gamma, &mut self.targets);
            let loss =
                self.nets[k].fit(&batch.obs[k], batch.len, &batch.actions[k], &self.targets)?;
            stats.losses[k] = Some(loss);
        }
        Ok(stats)
    }
}

impl Learner for Independent {
    fn kind(&self) -> LearnerKind {
        LearnerKind::Independent
    }

    fn act(&mut self, obs: [&[f32]; 2], epsilon: f64) -> Result<[usize; 2], LearnError> {
        let mut joint = [0; 2];
        for k in 0..2 {
            let name = self.nets[k].name();
            let q = self.nets[k].q_values(obs[k]);
            let greedy = argmax(q, name).map_err(|e| LearnError::from_game(name, e))?;
            joint[k] = explore(
                &mut self.experience.explore_rng,
                epsilon,
                self.actions[k],
                greedy,
            );
        }
        Ok(joint)
    }

    fn explain(&mut self, obs: [&[f32]; 2]) -> Result<Decision, LearnError> {
        let [(a_p, q_p), (a_i, q_i)] = self.decide(obs)?;
        Ok(Decision::Independent {
            q_p,
            q_i,
            joint: (a_p, a_i),
        })
    }

    fn remember(&mut self, transition: &Transition) {
        self.experience.remember(transition);
    }

    fn learn(&mut self) -> Result<Option<LearnStats>, LearnError> {
        let Some(batch) = self.experience.sample() else {
            return Ok(None);
        };
        let stats = self.fit_both(&batch);
        self.experience.recycle(batch);
        stats.map(Some)
    }

    fn networks(&self) -> Vec<(&'static str, &Mlp)> {
        vec![("P", self.nets[0].policy()), ("I", self.nets[1].policy())]
    }

    fn networks_mut(&mut self) -> Vec<(&'static str, &mut Mlp)> {
        let [p, i] = &mut self.nets;
        vec![("P", p.online_mut()), ("I", i.online_mut())]
    }

    fn bootstrap_cache_hits(&self) -> (u64, u64) {
        QNetwork::cache_hits_of(&[&self.nets[0], &self.nets[1]])
    }

    fn sync_targets(&mut self) {
        for n in &mut self.nets {
            n.sync_to_online();
        }
    }

    fn act_with_policy(&mut self, on: bool) {
        for n in &mut self.nets {
            n.act_with_policy(on);
        }
    }

    fn set_learning_rate(&mut self, learning_rate: f64) {
        for n in &mut self.nets {
            n.set_learning_rate(learning_rate);
        }
    }

    fn save_state(&self, w: &mut StateWriter) {
        for n in &self.nets {
            n.save_state(w);
        }
        self.experience.save_state(w);
    }

    fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        for n in &mut self.nets {
            n.load_state(r)?;
        }
        self.experience.load_state(r)?;
        Ok(())
    }
}
