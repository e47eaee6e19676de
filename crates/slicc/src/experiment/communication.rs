//! One-way communication, measured (paper section IV-A: SLiCC "operates with full
//! effectiveness using one-way communications"). A trained SLiCC policy is evaluated greedily
//! as two robots joined by one link from I to P ([`crate::learn::one_way`]); the link drops
//! each message with a given probability, and P then acts on the last message it heard.
//! With no loss the result must equal the joint evaluation bit for bit ([`crate::train::eval`]).
//!
//! At the start of an episode, before I's first message arrives, P assumes I at its nominal
//! start pose `(0, -σ/2)`, heading 0, at rest, with `b = 0`. Messages arrive within the step
//! they are sent (no latency).

use serde::Serialize;

use super::stats::wilson_interval;
use crate::env::{Simulators, TransportConfig};
use crate::learn::one_way::{IntrospectiveMessage, MESSAGE_BYTES, split};
use crate::learn::{LearnError, Learner};
use crate::rng::{self, Rng64, Stream};
use crate::train::eval::EvalError;

/// A link that delivers each message with probability `1 - loss`, counting what it carries.
#[derive(Debug, Clone)]
pub struct OneWayLink {
    loss: f64,
    rng: Rng64,
    /// Messages handed to the link.
    pub sent: u64,
    /// Messages that arrived.
    pub delivered: u64,
    /// Bytes handed to the link.
    pub bytes: u64,
}

impl OneWayLink {
    /// A link dropping messages with probability `loss` (in `[0, 1]`), its draws from the
    /// `Link` stream of `seed`.
    pub fn new(loss: f64, seed: u64) -> Self {
        Self {
            loss,
            rng: rng::stream(seed, Stream::Link),
            sent: 0,
            delivered: 0,
            bytes: 0,
        }
    }

    /// Sends `bytes`; the copy that arrives, if it does. With `loss = 0` nothing is drawn.
    pub fn transmit(&mut self, bytes: &[u8; MESSAGE_BYTES]) -> Option<[u8; MESSAGE_BYTES]> {
        self.sent += 1;
        self.bytes += MESSAGE_BYTES as u64;
        if self.loss > 0.0 && rng::chance(&mut self.rng, self.loss) {
            return None;
        }
        self.delivered += 1;
        Some(*bytes)
    }
}

/// A greedy evaluation of the two robots over one link.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OneWayReport {
    /// Probability that the link drops a message.
    pub loss: f64,
    /// Episodes run.
    pub episodes: usize,
    /// Episodes meeting all three success conditions.
    pub successes: usize,
    /// `successes / episodes`.
    pub success_ratio: f64,
    /// Wilson 95% interval of the success ratio.
    pub success_interval: (f64, f64),
    /// Mean reported episode reward.
    pub reward_mean: f64,
    /// Half-width of the normal 95% interval of the mean reward.
    pub reward_ci95: f64,
    /// Mean episode length.
    pub length_mean: f64,
    /// Environment steps.
    pub steps: u64,
    /// Messages I sent P (one per step).
    pub messages_sent: u64,
    /// Messages P received.
    pub messages_delivered: u64,
    /// Bytes I sent P.
    pub bytes_i_to_p: u64,
    /// Bytes P sent I: there is no link that way, so none.
    pub bytes_p_to_i: u64,
}

/// Evaluates the SLiCC `learner` for `episodes` greedy episodes of `env_config`, from the same
/// evaluation stream of `seed` as [`crate::train::eval::evaluate`] (robots as after `trained`
/// training episodes), with the robots apart and a link of the given `loss`; `simulators`
/// build the environment.
pub fn evaluate_one_way(
    simulators: &Simulators,
    env_config: &TransportConfig,
    learner: &dyn Learner,
    episodes: usize,
    seed: u64,
    trained: usize,
    loss: f64,
) -> Result<OneWayReport, OneWayError> {
    if !(0.0..=1.0).contains(&loss) {
        return Err(OneWayError::Setup(format!(
            "loss = {loss} is out of range: allowed is 0 to 1 (a probability)"
        )));
    }
    let (mut p, mut i) = split(learner).map_err(OneWayError::Setup)?;
    let eval_seed = rand::Rng::next_u64(&mut rng::stream(seed, Stream::Evaluation));
    let mut env = simulators
        .build(env_config, eval_seed)
        .map_err(EvalError::from)?;
    env.set_malfunctioning(env_config.malfunction.active_after(trained));
    let mut link = OneWayLink::new(loss, seed);
    let sizes = [
        env.agents()[0].observation_size,
        env.agents()[1].observation_size,
    ];
    let (mut o_p, mut o_i) = (vec![0.0f32; sizes[0]], vec![0.0f32; sizes[1]]);
    let mut step_rewards = [0.0f64; 2];
    let nominal = IntrospectiveMessage {
        state: [0.0, -(env_config.sigma / 2.0) as f32, 0.0, 0.0],
        best_response: 0,
    };
    let (mut successes, mut steps) = (0usize, 0u64);
    let mut rewards = Vec::with_capacity(episodes);
    for _ in 0..episodes {
        env.reset(None);
        let mut heard = nominal;
        let mut summed = [0.0f64; 2];
        loop {
            // Each robot reads its own sensors: P only its half of o^P.
            env.observe(0, &mut o_p);
            env.observe(1, &mut o_i);
            let (a_i, message) = i.act(&o_i)?;
            if let Some(bytes) = link.transmit(&message.encode()) {
                heard = IntrospectiveMessage::decode(&bytes);
            }
            let a_p = p.act(&o_p[..4], &heard)?;
            let status = env
                .step(&[a_p, a_i], &mut step_rewards)
                .map_err(|e| EvalError::from(crate::train::episode::EpisodeError::from(e)))?;
            summed[0] += step_rewards[0];
            summed[1] += step_rewards[1];
            steps += 1;
            if status.done() {
                break;
            }
        }
        let o = env
            .info()
            .outcome
            .expect("a finished episode has an outcome");
        successes += o.success() as usize;
        rewards.push(env_config.reward.reported(&summed));
    }
    let n = episodes.max(1) as f64;
    let (reward_mean, _, reward_ci95) = crate::train::eval::reward_summary(&rewards);
    Ok(OneWayReport {
        loss,
        episodes,
        successes,
        success_ratio: successes as f64 / n,
        success_interval: wilson_interval(successes, episodes),
        reward_mean,
        reward_ci95,
        length_mean: steps as f64 / n,
        steps,
        messages_sent: link.sent,
        messages_delivered: link.delivered,
        bytes_i_to_p: link.bytes,
        bytes_p_to_i: 0,
    })
}

/// The one-way evaluation could not run.
#[derive(Debug, thiserror::Error)]
pub enum OneWayError {
    /// Not a SLiCC learner, or a bad loss.
    #[error("{0}")]
    Setup(String),
    /// The environment could not be built or refused a step.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// A network gave a NaN.
    #[error(transparent)]
    Learn(#[from] LearnError),
}

/// The reports as a Markdown table.
pub fn markdown(reports: &[OneWayReport]) -> String {
    let mut s = String::from(
        "| loss | episodes | success | 95% interval | reward | mean length | messages delivered | bytes I→P per step | bytes P→I |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in reports {
        s.push_str(&format!(
            "| {:.2} | {} | {:.3} | [{:.3}, {:.3}] | {:.2} ± {:.2} | {:.1} | {} of {} | {:.0} | {} |\n",
            r.loss,
            r.episodes,
            r.success_ratio,
            r.success_interval.0,
            r.success_interval.1,
            r.reward_mean,
            r.reward_ci95,
            r.length_mean,
            r.messages_delivered,
            r.messages_sent,
            r.bytes_i_to_p as f64 / r.steps.max(1) as f64,
            r.bytes_p_to_i
        ));
    }
    s
}
