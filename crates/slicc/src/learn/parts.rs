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
    /// Index of the observing agent in the agent specs (0 = P, 1 = I, k = I_k).
    pub agent: usize,
    /// A value per joint action of every agent (`n_P x n_I`, output `n_I a^P + a^I`; with
    /// more followers `game::team`'s layout) rather than per action of the observing agent.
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
    let (networks, experience) = build_all(config, agents, seed, &specs);
    let networks = networks
        .try_into()
        .unwrap_or_else(|_| unreachable!("one network per spec"));
    (networks, experience)
}

/// [`build`] for a number of networks known at run time (one per robot of a team).
pub fn build_all(
    config: &LearnConfig,
    agents: &[AgentSpec],
    seed: u64,
    specs: &[NetworkSpec],
) -> (Vec<QNetwork>, Experience) {
    build_all_with_state(config, agents, 0, seed, specs)
}

/// [`build_all`] with an experience that stores each transition's global state of
/// `state_size` values too (0: none), for a learner that trains on it (QMIX's mixer).
pub fn build_all_with_state(
    config: &LearnConfig,
    agents: &[AgentSpec],
    state_size: usize,
    seed: u64,
    specs: &[NetworkSpec],
) -> (Vec<QNetwork>, Experience) {
    let mut init = rng::stream(seed, Stream::NetworkInit);
    let mut networks: Vec<QNetwork> = specs
        .iter()
        .map(|spec| {
            let agent = &agents[spec.agent];
            QNetwork::new(
                spec.name,
                agent.observation_size,
                spec.outputs(agents),
                config,
                &mut init,
            )
            .with_input_scale(config.input_scale(agent).as_deref())
        })
        .collect();
    if let Some((first, rest)) = networks.split_first_mut() {
        for net in rest {
            net.share_scratch_with(first);
        }
    }
    let obs: Vec<usize> = agents.iter().map(|a| a.observation_size).collect();
    let actions: Vec<usize> = agents.iter().map(|a| a.action_count).collect();
    let experience = Experience::with_state(
        config.replay_capacity,
        config.batch_size,
        &obs,
        &actions,
        state_size,
        seed,
    );
    (networks, experience)
}

/// Each robot's greedy action on its own network (`nets[k]` at `obs[k]`), written into
/// `actions`, as the learners whose robots decide alone act (independent DQN, VDN), each
/// exploring with probability `epsilon` (P's draw first).
pub fn own_actions(
    nets: &mut [QNetwork],
    obs: &[&[f32]],
    epsilon: f64,
    rng: &mut Rng64,
    actions: &mut [usize],
) -> Result<(), LearnError> {
    for (k, net) in nets.iter_mut().enumerate() {
        let name = net.name();
        let q = net.q_values(obs[k]);
        let count = q.len();
        let greedy = argmax(q, name).map_err(|e| LearnError::from_game(name, e))?;
        actions[k] = explore(rng, epsilon, count, greedy);
    }
    Ok(())
}

/// [`own_actions`] without exploring, with the Q-values behind each: `[(a^P, Q^P), (a^I,
/// Q^I), ..]`.
pub fn own_decisions(
    nets: &mut [QNetwork],
    obs: &[&[f32]],
) -> Result<Vec<(usize, Vec<f32>)>, LearnError> {
    let mut out = Vec::with_capacity(nets.len());
    for (k, net) in nets.iter_mut().enumerate() {
        let name = net.name();
        let q = net.q_values(obs[k]).to_vec();
        let a = argmax(&q, name).map_err(|e| LearnError::from_game(name, e))?;
        out.push((a, q));
    }
    Ok(out)
}
