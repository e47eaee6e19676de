//! What every deep Q-learner holds and handles alike: its Q-networks and its experience. The
//! learners differ in what their networks output and in their targets (each learner's file);
//! building the networks, saving, loading, syncing and the step size are the same for all,
//! and live here and in the provided methods of [`super::Learner`].

use super::config::LearnConfig;
use super::experience::Experience;
use super::learner::{LearnError, explore};
use super::qnet::QNetwork;
use crate::env::AgentSpec;
use crate::game::argmax;
use crate::rng::{self, Rng64, Stream};

/// A learner's Q-networks, in the order of [`super::Learner::networks`], and its experience;
/// a learner that does not learn (`learn::Scripted`) has neither.
#[derive(Debug, Clone, Copy)]
pub struct Parts<'a> {
    /// The Q-networks.
    pub networks: &'a [QNetwork],
    /// The replay buffer and the learner's randomness streams.
    pub experience: Option<&'a Experience>,
}

impl<'a> Parts<'a> {
    /// The parts of a learner with these networks and this experience.
    pub fn of(networks: &'a [QNetwork], experience: &'a Experience) -> Self {
        Self {
            networks,
            experience: Some(experience),
        }
    }
}

/// [`Parts`], mutable.
#[derive(Debug)]
pub struct PartsMut<'a> {
    /// The Q-networks.
    pub networks: &'a mut [QNetwork],
    /// The replay buffer and the learner's randomness streams.
    pub experience: Option<&'a mut Experience>,
}

impl<'a> PartsMut<'a> {
    /// The parts of a learner with these networks and this experience.
    pub fn of(networks: &'a mut [QNetwork], experience: &'a mut Experience) -> Self {
        Self {
            networks,
            experience: Some(experience),
        }
    }
}

/// One Q-network to build: its name, the agent whose observation it reads, and what it
/// outputs.
#[derive(Debug, Clone, Copy)]
pub struct NetworkSpec {
    /// `"P"`, `"I"`, `"C"`.
    pub name: &'static str,
    /// Index of the observing agent in the agent specs (0 = P, 1 = I).
    pub agent: usize,
    /// A value per joint action (`n_P x n_I`, output `n_I a^P + a^I`) rather than per action
    /// of the observing agent.
    pub joint: bool,
}

impl NetworkSpec {
    /// A network over the observing agent's own actions: `Q(o^k, u^k)`.
    pub fn own(name: &'static str, agent: usize) -> Self {
        Self {
            name,
            agent,
            joint: false,
        }
    }

    /// A network over the joint action: `Q(o^k, u^P, u^I)`.
    pub fn joint(name: &'static str, agent: usize) -> Self {
        Self {
            name,
            agent,
            joint: true,
        }
    }

    fn outputs(&self, agents: &[AgentSpec]) -> usize {
        if self.joint {
            agents.iter().map(|a| a.action_count).product()
        } else {
            agents[self.agent].action_count
        }
    }
}

/// The networks of `specs`, built in order from `seed`'s network-init stream (so a learner's
/// weights depend on the seed and on this order only), each with its agent's input scaling
/// (`learn.scale_inputs`) and all sharing one activation buffer (they run one after another
/// in a step); and the experience for `agents`.
pub fn build<const N: usize>(
    config: &LearnConfig,
    agents: &[AgentSpec],
    seed: u64,
    specs: [NetworkSpec; N],
) -> ([QNetwork; N], Experience) {
    let mut init = rng::stream(seed, Stream::NetworkInit);
    let mut networks = specs.map(|spec| {
        let agent = &agents[spec.agent];
        QNetwork::new(
            spec.name,
            agent.observation_size,
            spec.outputs(agents),
            config,
            &mut init,
        )
        .with_input_scale(config.input_scale(agent).as_deref())
    });
    if let Some((first, rest)) = networks.split_first_mut() {
        for net in rest {
            net.share_scratch_with(first);
        }
    }
    let obs = [agents[0].observation_size, agents[1].observation_size];
    let actions = [agents[0].action_count, agents[1].action_count];
    let experience = Experience::new(
        config.replay_capacity,
        config.batch_size,
        obs,
        actions,
        seed,
    );
    (networks, experience)
}

/// Each robot's greedy action on its own network (`nets[k]` at `obs[k]`), as the learners
/// whose robots decide alone act (independent DQN, VDN), each exploring with probability
/// `epsilon` (P's draw first).
pub fn own_actions(
    nets: &mut [QNetwork; 2],
    obs: [&[f32]; 2],
    epsilon: f64,
    rng: &mut Rng64,
) -> Result<[usize; 2], LearnError> {
    let mut joint = [0; 2];
    for (k, net) in nets.iter_mut().enumerate() {
        let name = net.name();
        let q = net.q_values(obs[k]);
        let count = q.len();
        let greedy = argmax(q, name).map_err(|e| LearnError::from_game(name, e))?;
        joint[k] = explore(rng, epsilon, count, greedy);
    }
    Ok(joint)
}

/// [`own_actions`] without exploring, with the Q-values behind each: `[(a^P, Q^P), (a^I,
/// Q^I)]`.
pub fn own_decisions(
    nets: &mut [QNetwork; 2],
    obs: [&[f32]; 2],
) -> Result<[(usize, Vec<f32>); 2], LearnError> {
    let mut out: [(usize, Vec<f32>); 2] = Default::default();
    for (k, net) in nets.iter_mut().enumerate() {
        let name = net.name();
        let q = net.q_values(obs[k]).to_vec();
        let a = argmax(&q, name).map_err(|e| LearnError::from_game(name, e))?;
        out[k] = (a, q);
    }
    Ok(out)
}
