//! QMIX (Rashid, Samvelyan, de Witt, Farquhar, Foerster and Whiteson, ICML 2018): each agent
//! has its own Q-network over its own actions, and a mixing network whose weights come from
//! hypernetworks on the global state `s` mixes the chosen values into the team's, monotonic in
//! each (`slicc-nn/src/mixer.rs`). Trained end to end on the team reward `r^g`:
//!
//! ```text
//! Q_tot(s, a) = mix_s(Q_1(o_1, a_1), .., Q_n(o_n, a_n))
//! y = r^g + γ mix⁻_{s'}(max_u Q⁻_1(o_1', u), .., max_u Q⁻_n(o_n', u))     (⁻: target networks)
//! loss(y - Q_tot(s, a)), its gradient through the mixer into every agent's network
//! ```
//!
//! The global state is the task's own (`MultiAgentEnv::state`, PettingZoo's `state()`) where
//! it has one, stored with each transition; else P's observation: every robot for the
//! transport task, and for a user's task the concatenation of every agent's observation
//! (`task.leader_observes = "all"`). Acting needs only each agent's own network
//! (monotonicity makes each agent's greedy action the joint greedy action), so execution is
//! as decentralised as VDN's, and the state is needed only in training.

use super::config::LearnConfig;
use super::decision::{Decision, Table};
use super::experience::Experience;
use super::learner::{LearnError, LearnStats, Learner, LearnerKind};
use super::parts::{self, NetworkSpec, Parts, PartsMut};
use super::qnet::{QNetwork, td_targets};
use super::replay::Batch;
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::env::{AgentSpec, StateSpec};
use crate::nn::{Adam, AdamConfig, Mixer, MixerShape, clip_grad_norm, loss_and_grad};
use crate::rng::{self, Stream};

// Named as a variant, as `LearnerKind` was an enum: `LearnerKind::Qmix` reads on.
#[allow(non_upper_case_globals)]
impl LearnerKind {
    /// QMIX: the agents' values mixed monotonically by hypernetworks on the state.
    pub const Qmix: Self = Self::new("qmix");
}

/// The mixing embedding `E` (QMIX's and PyMARL's 32).
pub const MIXING_EMBED: usize = 32;

/// The QMIX learner.
#[derive(Debug, Clone)]
pub struct Qmix {
    config: LearnConfig,
    /// One network per agent, over its own actions.
    nets: Vec<QNetwork>,
    mixer: Mixer,
    /// The mixer's target copy (synced with the agents' targets, every `target_sync`
    /// updates); the online mixer itself with `target_sync = 0`.
    target_mixer: Option<Mixer>,
    adam: Adam,
    updates: u64,
    experience: Experience,
    /// `batch x n`, row-major: each row's agent values, into and out of the mixer.
    values: Vec<f32>,
    grad_values: Vec<f32>,
    /// One agent's column of the above.
    column: Vec<f32>,
    next_max: Vec<f32>,
    q_tot: Vec<f32>,
    next_tot: Vec<f32>,
    targets: Vec<f32>,
    grad_tot: Vec<f32>,
    grads: Vec<f32>,
    /// The states as the mixer reads them: through P's input scale or the task state's
    /// (`learn.scale_inputs`).
    states: Vec<f32>,
    /// What the mixer reads as the state.
    input: MixerInput,
}

/// What QMIX's mixer reads as the global state `s`.
#[derive(Debug, Clone)]
enum MixerInput {
    /// P's observation, through P's input scale.
    LeaderView,
    /// The task's own state, stored with each transition; with `learn.scale_inputs` each
    /// value times its `1 / scale`.
    TaskState { inverse_scale: Option<Vec<f32>> },
}

impl Qmix {
    /// A new learner for `agents` (P first; any number), all randomness from `seed`, its
    /// mixer on P's observation.
    pub fn new(config: &LearnConfig, agents: &[AgentSpec], seed: u64) -> Self {
        Self::with_state(config, agents, None, seed)
    }

    /// [`Qmix::new`] for a task whose global state is `state`: the mixer reads that state,
    /// stored with each transition, instead of P's observation.
    pub fn with_state(
        config: &LearnConfig,
        agents: &[AgentSpec],
        state: Option<&StateSpec>,
        seed: u64,
    ) -> Self {
        let specs: Vec<NetworkSpec> = agents
            .iter()
            .enumerate()
            .map(|(k, a)| NetworkSpec::own(a.name, k))
            .collect();
        let state_size = state.map_or(0, |s| s.size);
        let (nets, experience) =
            parts::build_all_with_state(config, agents, state_size, seed, &specs);
        let shape = MixerShape {
            agents: agents.len(),
            state: state.map_or(agents[0].observation_size, |s| s.size),
            embed: MIXING_EMBED,
        };
        let b = config.batch_size;
        // The mixer's draws come 2^128 steps into the network stream: clear of the agents'.
        let mut init = rng::stream(seed, Stream::NetworkInit);
        init.jump();
        let mixer = Mixer::new(shape, b, &mut init);
        let target_mixer = (config.target_sync > 0).then(|| mixer.clone());
        let adam = Adam::new(
            AdamConfig {
                learning_rate: config.learning_rate,
                beta1: config.adam_beta1,
                beta2: config.adam_beta2,
                eps: config.adam_eps,
            },
            shape.parameter_count(),
        );
        let n = agents.len();
        Self {
            config: config.clone(),
            nets,
            grads: vec![0.0; shape.parameter_count()],
            mixer,
            target_mixer,
            adam,
            updates: 0,
            experience,
            values: vec![0.0; b * n],
            grad_values: vec![0.0; b * n],
            column: vec![0.0; b],
            next_max: vec![0.0; b],
            q_tot: vec![0.0; b],
            next_tot: vec![0.0; b],
            targets: vec![0.0; b],
            grad_tot: vec![0.0; b],
            states: Vec::with_capacity(b * shape.state),
            input: match state {
                None => MixerInput::LeaderView,
                Some(s) => MixerInput::TaskState {
                    inverse_scale: config
                        .scale_inputs
                        .then(|| s.scale.iter().map(|v| 1.0 / v).collect()),
                },
            },
        }
    }

    /// The mixer's input for a batch: the task's states (each value over its scale) where
    /// the learner reads them, else P's observations through P's input scale.
    fn mixer_states<'a>(
        nets: &[QNetwork],
        input: &MixerInput,
        stored: &'a [f32],
        p_obs: &'a [f32],
        out: &'a mut Vec<f32>,
    ) -> &'a [f32] {
        match input {
            MixerInput::LeaderView => nets[0].online().scaled_inputs(p_obs, out),
            MixerInput::TaskState {
                inverse_scale: None,
            } => stored,
            MixerInput::TaskState {
                inverse_scale: Some(inverse),
            } => {
                // Within the capacity reserved at construction: no allocation.
                out.clear();
                for row in stored.chunks_exact(inverse.len()) {
                    out.extend(row.iter().zip(inverse).map(|(v, r)| v * r));
                }
                out
            }
        }
    }

    /// The team targets `y` of every row of `batch`; read them with [`Qmix::targets`].
    pub fn compute_targets(&mut self, batch: &Batch) -> Result<(), LearnError> {
        let (b, n) = (batch.len, self.nets.len());
        for (k, net) in self.nets.iter_mut().enumerate() {
            net.next_max(batch, k, &mut self.next_max, None)?; // max_u Q⁻_k(o_k', u)
            for (i, &v) in self.next_max[..b].iter().enumerate() {
                self.values[i * n + k] = v;
            }
        }
        let states = Self::mixer_states(
            &self.nets,
            &self.input,
            &batch.next_state,
            &batch.next_obs[0],
            &mut self.states,
        );
        let mixer = self.target_mixer.as_mut().unwrap_or(&mut self.mixer);
        mixer.forward(&self.values, states, b, &mut self.next_tot);
        // r^g is every agent's reward when the team reward is learnt.
        let gamma = self.config.gamma as f32;
        td_targets(
            &batch.rewards[0],
            &batch.terminated,
            &self.next_tot,
            gamma,
            &mut self.targets,
        );
        Ok(())
    }

    /// The team targets `y` of the last [`Qmix::compute_targets`].
    pub fn targets(&self) -> &[f32] {
        &self.targets
    }

    /// The mixing network.
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }
}

impl Learner for Qmix {
    fn kind(&self) -> LearnerKind {
        LearnerKind::Qmix
    }

    fn act(
        &mut self,
        obs: &[&[f32]],
        epsilon: f64,
        actions: &mut [usize],
    ) -> Result<(), LearnError> {
        let rng = &mut self.experience.explore_rng;
        parts::own_actions(&mut self.nets, obs, epsilon, rng, actions) // each on its own Q_k
    }

    fn explain(&mut self, obs: &[&[f32]]) -> Result<Decision, LearnError> {
        let (joint, q): (Vec<usize>, Vec<Vec<f32>>) = parts::own_decisions(&mut self.nets, obs)?
            .into_iter()
            .unzip();
        let tables = Table::own_values(q, &joint);
        Ok(Decision {
            learner: LearnerKind::Qmix.name(),
            joint,
            tables,
            facts: vec![],
            reason: "each agent's greedy action on its own Q^k: the mixer is monotonic in each, \
                     so together they maximise Q_tot"
                .into(),
        })
    }

    fn update(&mut self, batch: &Batch) -> Result<LearnStats, LearnError> {
        self.compute_targets(batch)?;
        let (b, n) = (batch.len, self.nets.len());
        let (obs, actions) = (&batch.obs, &batch.actions);
        // Q_k(o_k, a_k) of every agent's online network, then Q_tot and the loss.
        for (k, net) in self.nets.iter_mut().enumerate() {
            net.online_values_at(&obs[k], b, &actions[k], &mut self.column);
            for (i, &v) in self.column[..b].iter().enumerate() {
                self.values[i * n + k] = v;
            }
        }
        let states = Self::mixer_states(
            &self.nets,
            &self.input,
            &batch.state,
            &obs[0],
            &mut self.states,
        );
        self.mixer.forward(&self.values, states, b, &mut self.q_tot);
        let loss = loss_and_grad(
            self.config.loss,
            self.config.huber_delta as f32,
            &self.q_tot[..b],
            &self.targets[..b],
            &mut self.grad_tot[..b],
        );
        if !loss.is_finite() {
            return Err(LearnError::Diverged {
                network: "mixer",
                what: format!("the TD loss ({loss})"),
            });
        }
        self.mixer.backward(
            &self.values,
            states,
            b,
            &self.grad_tot,
            &mut self.grad_values,
            &mut self.grads,
        );
        // The mixer's step, then each agent's on its share dL/dQ_k of the team's loss.
        if self.config.grad_clip > 0.0 {
            clip_grad_norm(&mut self.grads, self.config.grad_clip);
        }
        self.adam.step(self.mixer.params_mut(), &self.grads);
        for (k, net) in self.nets.iter_mut().enumerate() {
            for (i, g) in self.column[..b].iter_mut().enumerate() {
                *g = self.grad_values[i * n + k];
            }
            net.fit_gradient(&obs[k], b, &actions[k], &self.column)?;
        }
        self.updates += 1;
        let every = self.config.target_sync as u64;
        if let Some(t) = &mut self.target_mixer
            && every > 0
            && self.updates.is_multiple_of(every)
        {
            t.copy_from(&self.mixer);
        }
        Ok(LearnStats {
            losses: [Some(loss), None, None, None],
        })
    }

    fn uses_state(&self) -> bool {
        matches!(self.input, MixerInput::TaskState { .. })
    }

    fn parts(&self) -> Parts<'_> {
        Parts::of(&self.nets, &self.experience)
    }

    fn parts_mut(&mut self) -> PartsMut<'_> {
        PartsMut::of(&mut self.nets, &mut self.experience)
    }

    fn sync_targets(&mut self) {
        self.nets.iter_mut().for_each(QNetwork::sync_to_online);
        if let Some(t) = &mut self.target_mixer {
            t.copy_from(&self.mixer);
        }
    }

    fn set_learning_rate(&mut self, learning_rate: f64) {
        for n in &mut self.nets {
            n.set_learning_rate(learning_rate);
        }
        self.adam.set_learning_rate(learning_rate);
    }

    fn save_state(&self, w: &mut StateWriter) {
        for n in &self.nets {
            n.save_state(w);
        }
        w.f32s("mixer.online", self.mixer.params());
        if let Some(t) = &self.target_mixer {
            w.f32s("mixer.target", t.params());
        }
        let (m, v) = self.adam.moments();
        w.f32s("mixer.adam.m", m);
        w.f32s("mixer.adam.v", v);
        w.value("mixer.adam.t", &self.adam.steps());
        w.value("mixer.updates", &self.updates);
        self.experience.save_state(w);
    }

    fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        for n in &mut self.nets {
            n.load_state(r)?;
        }
        r.f32s_into("mixer.online", self.mixer.params_mut())?;
        if let Some(t) = &mut self.target_mixer {
            r.f32s_into("mixer.target", t.params_mut())?;
        }
        let len = self.mixer.params().len();
        let (mut m, mut v) = (vec![0.0; len], vec![0.0; len]);
        r.f32s_into("mixer.adam.m", &mut m)?;
        r.f32s_into("mixer.adam.v", &mut v)?;
        self.adam.restore(&m, &v, r.value("mixer.adam.t")?);
        self.updates = r.value("mixer.updates")?;
        self.experience.load_state(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::replay::Batch;

    fn agents() -> Vec<AgentSpec> {
        let spec = |name, observation_size| AgentSpec {
            name,
            observation_size,
            action_count: 3,
            observation_scale: vec![1.0; observation_size],
        };
        vec![spec("P", 2), spec("I", 1)]
    }

    fn config(scale_inputs: bool) -> LearnConfig {
        LearnConfig {
            hidden: 8,
            batch_size: 4,
            replay_capacity: 16,
            scale_inputs,
            ..LearnConfig::default()
        }
    }

    /// A batch of 4 rows whose values are a pattern of the row, and whose states are
    /// `factor` times another.
    fn batch(factor: f32) -> Batch {
        let mut b = Batch::with_state(4, &[2, 1], 3);
        for (i, v) in b.next_obs[0].iter_mut().enumerate() {
            *v = 0.1 * i as f32 - 0.3;
        }
        for (i, v) in b.next_obs[1].iter_mut().enumerate() {
            *v = 0.2 - 0.05 * i as f32;
        }
        for (i, v) in b.next_state.iter_mut().enumerate() {
            *v = factor * (0.3 * i as f32 - 1.0);
        }
        b.rewards[0] = vec![1.0, -1.0, 0.5, 0.0];
        b
    }

    #[test]
    fn the_mixer_reads_the_tasks_state_through_its_scale() {
        let state = StateSpec {
            size: 3,
            scale: vec![2.0; 3],
        };
        let targets = |learner: &mut Qmix, b: &Batch| {
            learner.compute_targets(b).unwrap();
            learner.targets()[..4].to_vec()
        };
        // With the state, the targets follow it: another state, other targets.
        let mut with = Qmix::with_state(&config(true), &agents(), Some(&state), 5);
        assert!(with.uses_state());
        assert_eq!(with.mixer().shape().state, 3);
        let doubled = targets(&mut with, &batch(2.0));
        assert_ne!(targets(&mut with, &batch(1.0)), doubled);
        // Each value over its scale: states twice as large with a scale of 2 read as the
        // unscaled states with no scaling, bit for bit.
        let mut unscaled = Qmix::with_state(&config(false), &agents(), Some(&state), 5);
        assert_eq!(targets(&mut unscaled, &batch(1.0)), doubled);
        // Without a task state the mixer reads P's observation and ignores stored states.
        let mut leader = Qmix::new(&config(false), &agents(), 5);
        assert!(!leader.uses_state());
        assert_eq!(leader.mixer().shape().state, 2);
        let (mut a, b) = (batch(1.0), batch(1.0));
        a.next_state.iter_mut().for_each(|v| *v += 7.0);
        assert_eq!(targets(&mut leader, &a), targets(&mut leader, &b));
    }
}
