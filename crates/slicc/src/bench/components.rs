//! Each part of one SLiCC training step timed alone at the configured sizes, beside its floor.
//! The network shapes come from the task's agent specs and the learn config, so the table
//! follows the task (observation sizes, action counts, hidden width, minibatch).

use std::hint::black_box;

use super::BenchError;
use super::timing::{Rates, time};
use crate::env::{MultiAgentEnv, Simulator, Simulators, TransportConfig, TransportEnv};
use crate::game::NashSolver;
use crate::learn::{Batch, LearnConfig, Learner, QNetwork, ReplayBuffer, Slicc, Transition};
use crate::nn::MlpShape;
use crate::rng::{self, Stream};

/// Transitions of random play the replay buffer holds before the minibatch is sampled.
const REPLAY_FILL: usize = 5000;

/// One timed part of a step.
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    /// What was timed, with its shape where it has one (`"P update (8-1024-81)"`).
    pub name: String,
    /// Median seconds per call.
    pub seconds: f64,
    /// Its floor in seconds ([`Rates::floor`]); `None` for a part without one (the
    /// environment, the replay buffer).
    pub floor: Option<f64>,
}

/// The parts of a step in the order `slicc bench` prints them, and the floor of the whole
/// SLiCC step (the sum of its parts' floors).
#[derive(Debug, Clone, PartialEq)]
pub struct StepTimes {
    /// The parts; the full SLiCC step, as the sum of its parts, is among them.
    pub components: Vec<Component>,
    /// The floor of the full SLiCC step.
    pub step_floor: f64,
}

/// Times every part of a SLiCC training step on the task `env_config` with `learn`'s sizes,
/// each the median of `samples` samples: the environment step (and the physics simulator's,
/// where `simulators` have it), a replay insert and sample, SLiCC's action (eqs. 5-7) and targets
/// (eqs. 10-12) without the bootstrap cache (the work the floor counts), each network's update,
/// the whole step, the centralized learner's update, and Nash-DQN's game solve.
pub fn time_step(
    simulators: &Simulators,
    learn: &LearnConfig,
    env_config: &TransportConfig,
    rates: &Rates,
    samples: usize,
) -> Result<StepTimes, BenchError> {
    let mut env = TransportEnv::new(env_config.clone(), 0)?;
    let agents = env.agents().to_vec();
    let (obs_p, obs_i) = (agents[0].observation_size, agents[1].observation_size);
    let (n_p, n_i) = (agents[0].action_count, agents[1].action_count);
    let (b, h) = (learn.batch_size, learn.hidden);
    let shape = |input, output| MlpShape {
        input,
        hidden: h,
        output,
    };
    let (p_shape, i_shape) = (shape(obs_p, n_p * n_i), shape(obs_i, n_i));
    let mut parts = Parts(Vec::new());
    let mut push =
        |name: String, seconds: f64, floor: Option<f64>| parts.push(name, seconds, floor);

    let t_env = time_env_steps(simulators, &mut env, env_config, samples, &mut push);
    let (batch, [op, oi], t_replay) = random_replay(&mut env, learn, samples)?;
    push(format!("replay insert + sample {b}"), t_replay, None);

    // Action selection: a batch-1 forward of each network and the stage game.
    let uncached = LearnConfig {
        bootstrap_cache: false,
        ..learn.clone()
    };
    let mut learner = Slicc::new(&uncached, &agents, 0);
    let mut chosen = [0; 2];
    let t_act = time(samples, || {
        black_box(learner.act(&[&op, &oi], 0.0, &mut chosen).ok());
    });
    let forward_macs = |s: &MlpShape| s.input * h + h * s.output;
    let f_act = rates.floor(forward_macs(&p_shape) + forward_macs(&i_shape), 0);
    push("SLiCC action (eqs. 5-7)".into(), t_act, Some(f_act));

    // Targets: P's hidden layer and n_P of its outputs (column F^I); I's bootstrap and F^I
    // forwards over the whole minibatch.
    let t_targets = time(samples, || {
        black_box(learner.compute_targets(&batch).ok());
    });
    let target_macs = b * obs_p * h + b * n_p * h + 2 * b * forward_macs(&i_shape);
    let f_targets = rates.floor(target_macs, 0);
    push(
        "SLiCC targets (eqs. 10-12)".into(),
        t_targets,
        Some(f_targets),
    );

    // Updates: forward, one-hot backward, Adam.
    let mut init = rng::stream(0, Stream::NetworkInit);
    let mut net = |name, s: &MlpShape| QNetwork::new(name, s.input, s.output, learn, &mut init);
    let (mut p, mut i, mut c) = (net("P", &p_shape), net("I", &i_shape), net("C", &p_shape));
    let cols: Vec<usize> = (0..b).map(|r| (r * 7) % (n_p * n_i)).collect();
    let cols_i: Vec<usize> = cols.iter().map(|c| c % n_i).collect();
    let targets = vec![0.1f32; b];
    let update_macs = |s: &MlpShape| 2 * b * s.input * h + 3 * b * h;
    let name = |who: &str, s: &MlpShape| format!("{who} update ({}-{h}-{})", s.input, s.output);
    let t_p = time(samples, || {
        black_box(p.fit(&batch.obs[0], b, &cols, &targets).ok());
    });
    let f_p = rates.floor(update_macs(&p_shape), p_shape.parameter_count());
    push(name("P", &p_shape), t_p, Some(f_p));
    let t_i = time(samples, || {
        black_box(i.fit(&batch.obs[1], b, &cols_i, &targets).ok());
    });
    let f_i = rates.floor(update_macs(&i_shape), i_shape.parameter_count());
    push(name("I", &i_shape), t_i, Some(f_i));

    // The full step (environment, replay, action, targets, both updates) as the sum of its
    // parts, against the sum of their floors.
    let step = t_env + t_replay + t_act + t_targets + t_p + t_i;
    let step_floor = f_act + f_targets + f_p + f_i;
    let whole = "full SLiCC step (sum of its parts)".to_string();
    push(whole, step, Some(step_floor));
    let t_c = time(samples, || {
        black_box(c.fit(&batch.obs[0], b, &cols, &targets).ok());
    });
    push(name("centralized", &p_shape), t_c, Some(f_p));

    time_nash_solves(n_p, n_i, samples, &mut push);
    Ok(StepTimes {
        components: parts.0,
        step_floor,
    })
}

/// The parts timed so far, in order.
struct Parts(Vec<Component>);

impl Parts {
    /// Adds a part; returns its time.
    fn push(&mut self, name: String, seconds: f64, floor: Option<f64>) -> f64 {
        self.0.push(Component {
            name,
            seconds,
            floor,
        });
        seconds
    }
}

/// The environment step, every joint action in turn, and the same on the physics simulator
/// where `simulators` have it (`slicc_physics::simulators()`); returns the first.
fn time_env_steps(
    simulators: &Simulators,
    env: &mut TransportEnv,
    env_config: &TransportConfig,
    samples: usize,
    push: &mut impl FnMut(String, f64, Option<f64>) -> f64,
) -> f64 {
    let agents = env.agents();
    let (n_p, n_i) = (agents[0].action_count, agents[1].action_count);
    let mut r = [0.0; 2];
    let joint = |k: usize| [k % n_p, (k / n_p) % n_i];
    let mut k = 0usize;
    env.reset(None);
    let t_env = time(samples, || {
        if env.step(&joint(k), &mut r).map_or(true, |s| s.done()) {
            env.reset(None);
        }
        k += 1;
    });
    push("env step".into(), t_env, None);
    let physics_config = TransportConfig {
        simulator: Simulator::Physics,
        ..env_config.clone()
    };
    if let Ok(mut physics) = simulators.build(&physics_config, 0) {
        let substeps = physics_config.physics.substeps(physics_config.dt);
        physics.reset(None);
        let mut k = 0usize;
        let t = time(samples.min(200), || {
            if physics.step(&joint(k), &mut r).map_or(true, |s| s.done()) {
                physics.reset(None);
            }
            k += 1;
        });
        push(format!("physics env step ({substeps} substeps)"), t, None);
    }
    t_env
}

/// A minibatch sampled from a replay buffer of [`REPLAY_FILL`] transitions of random play,
/// the last observations, and the time of one insert and one sample.
fn random_replay(
    env: &mut TransportEnv,
    learn: &LearnConfig,
    samples: usize,
) -> Result<(Batch, [Vec<f32>; 2], f64), BenchError> {
    let agents = env.agents();
    let (obs_p, obs_i) = (agents[0].observation_size, agents[1].observation_size);
    let (n_p, n_i) = (agents[0].action_count, agents[1].action_count);
    let mut r = [0.0; 2];
    let mut replay = ReplayBuffer::new(learn.replay_capacity, &[obs_p, obs_i]);
    let (mut op, mut oi) = (vec![0.0f32; obs_p], vec![0.0f32; obs_i]);
    let (mut np, mut ni) = (op.clone(), oi.clone());
    let mut explore = rng::stream(1, Stream::Exploration);
    env.reset(None);
    for _ in 0..REPLAY_FILL {
        env.observe(0, &mut op);
        env.observe(1, &mut oi);
        let actions = [rng::index(&mut explore, n_p), rng::index(&mut explore, n_i)];
        let s = env.step(&actions, &mut r)?;
        env.observe(0, &mut np);
        env.observe(1, &mut ni);
        replay.push(&Transition {
            obs: &[&op, &oi],
            actions: &actions,
            rewards: &r,
            next_obs: &[&np, &ni],
            state: &[],
            next_state: &[],
            terminated: s.terminated,
        });
        if s.done() {
            env.reset(None);
        }
    }
    let mut batch = Batch::new(learn.batch_size, &[obs_p, obs_i]);
    let mut sampler = rng::stream(2, Stream::Replay);
    let t_sample = time(samples, || replay.sample(&mut sampler, &mut batch));
    let t_push = time(samples, || {
        replay.push(&Transition {
            obs: &[&op, &oi],
            actions: &[1 % n_p, 2 % n_i],
            rewards: &r,
            next_obs: &[&np, &ni],
            state: &[],
            next_state: &[],
            terminated: false,
        })
    });
    Ok((batch, [op, oi], t_push + t_sample))
}

/// Nash-DQN's game solve: it solves one bimatrix game per minibatch row in its targets and one
/// per action, with a pure equilibrium (a scan of the tables) and without (Lemke-Howson).
fn time_nash_solves(
    n_p: usize,
    n_i: usize,
    samples: usize,
    push: &mut impl FnMut(String, f64, Option<f64>) -> f64,
) {
    let mut solver = NashSolver::new(n_p, n_i);
    let mut g = rng::stream(3, Stream::Evaluation);
    let random: Vec<f32> = (0..2 * n_p * n_i)
        .map(|_| rng::uniform(&mut g, -1.0, 1.0) as f32)
        .collect();
    // A zero-sum game of random payoffs rarely has a pure equilibrium.
    let (a, b): (Vec<f32>, Vec<f32>) = (
        random[..n_p * n_i].to_vec(),
        random[..n_p * n_i].iter().map(|v| -v).collect(),
    );
    let team = random[n_p * n_i..].to_vec();
    let t_pure = time(samples, || {
        black_box(solver.solve(&team, &team).ok());
    });
    push(format!("Nash solve {n_p}x{n_i}, pure"), t_pure, None);
    let t_mixed = time(samples, || {
        black_box(solver.solve(&a, &b).ok());
    });
    push(
        format!("Nash solve {n_p}x{n_i}, Lemke-Howson"),
        t_mixed,
        None,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_follows_the_configured_sizes() {
        let learn = LearnConfig {
            hidden: 16,
            batch_size: 8,
            replay_capacity: 6000,
            ..LearnConfig::default()
        };
        let rates = Rates::measure(1, 1000);
        let step = time_step(
            &Simulators::KINEMATIC,
            &learn,
            &TransportConfig::default(),
            &rates,
            1,
        )
        .unwrap();
        let names: Vec<&str> = step.components.iter().map(|c| c.name.as_str()).collect();
        // The kinematic model alone, so no physics row.
        assert_eq!(
            names,
            [
                "env step",
                "replay insert + sample 8",
                "SLiCC action (eqs. 5-7)",
                "SLiCC targets (eqs. 10-12)",
                "P update (8-16-81)",
                "I update (4-16-9)",
                "full SLiCC step (sum of its parts)",
                "centralized update (8-16-81)",
                "Nash solve 9x9, pure",
                "Nash solve 9x9, Lemke-Howson",
            ]
        );
        // The whole step's floor is the sum of its parts' floors.
        let floors: f64 = step.components[2..6].iter().filter_map(|c| c.floor).sum();
        assert_eq!(step.components[6].floor, Some(step.step_floor));
        assert!((floors - step.step_floor).abs() <= 1e-12 * floors);
        assert!(step.components.iter().all(|c| c.seconds > 0.0));
    }
}
