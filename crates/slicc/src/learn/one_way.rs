//! A trained SLiCC policy run as two separate robots joined by one one-way link (paper section
//! IV-A, "Perceptual or Communicative Requirements": "introspective agents do not need to
//! receive information from any other agent").
//!
//! I acts on its own observation alone (`b = argmax Q^I(o^I)`, eq. 7) and sends P one message
//! per step: its state, which is the second half of `o^P`, and `b`. P acts on its own state
//! and the last message it heard (eqs. 5-6). The types allow no other flow: I's `act` takes
//! nothing from P, and P reads I only through [`IntrospectiveMessage`] bytes.
//!
//! This is execution only. Training as eq. 12 does it evaluates `F^I` with I's network on
//! replayed states, so a P trained apart from I would need I's weights, still sent one way.

use super::learner::{LearnError, Learner, LearnerKind};
use crate::game::{PayoffMatrix, best_response, expected_pair, leader_action};
use crate::nn::Mlp;
use crate::nn::buffer::{self, AlignedVec};

/// Length of an encoded [`IntrospectiveMessage`]: four `f32` and one byte.
pub const MESSAGE_BYTES: usize = 17;

/// What I tells P each step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntrospectiveMessage {
    /// I's state `(x, y, θ, v)` as I observes it (`o^I`).
    pub state: [f32; 4],
    /// I's best response `b = argmax Q^I(o^I)` (eq. 7).
    pub best_response: u8,
}

impl IntrospectiveMessage {
    /// The bytes on the wire: the state as little-endian `f32`, then `b`.
    pub fn encode(&self) -> [u8; MESSAGE_BYTES] {
        let mut out = [0u8; MESSAGE_BYTES];
        for (k, v) in self.state.iter().enumerate() {
            out[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
        out[16] = self.best_response;
        out
    }

    /// The message `encode` wrote.
    pub fn decode(bytes: &[u8; MESSAGE_BYTES]) -> Self {
        let f = |k: usize| f32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap());
        Self {
            state: [f(0), f(1), f(2), f(3)],
            best_response: bytes[16],
        }
    }
}

/// One network's greedy forward pass for one observation, with its own buffers.
#[derive(Debug, Clone)]
struct Forward {
    net: Mlp,
    hidden: AlignedVec,
    out: Vec<f32>,
    scaled: Vec<f32>,
}

impl Forward {
    fn new(net: Mlp) -> Self {
        let shape = net.shape();
        Self {
            hidden: buffer::zeros(shape.hidden_len(1)),
            out: vec![0.0; shape.output],
            scaled: vec![0.0; shape.input],
            net,
        }
    }

    fn q_values(&mut self, obs: &[f32]) -> &[f32] {
        let x = self.net.scaled_inputs(obs, &mut self.scaled);
        self.net.forward(x, 1, &mut self.hidden, &mut self.out);
        &self.out
    }
}

/// The introspective robot: its network and nothing of P.
#[derive(Debug, Clone)]
pub struct IntrospectiveAgent {
    q: Forward,
}

impl IntrospectiveAgent {
    /// The greedy action for its observation `o^I` (4 values), which is also the message's
    /// `b`.
    pub fn act(&mut self, own: &[f32]) -> Result<(usize, IntrospectiveMessage), LearnError> {
        let b = best_response(self.q.q_values(own)).map_err(|e| LearnError::from_game("I", e))?; // eq. 7
        let mut state = [0.0; 4];
        state.copy_from_slice(&own[..4]);
        let message = IntrospectiveMessage {
            state,
            best_response: b as u8,
        };
        Ok((b, message))
    }
}

/// The prosocial robot: its network, its own state, and what it last heard from I.
#[derive(Debug, Clone)]
pub struct ProsocialAgent {
    q: Forward,
    n_p: usize,
    n_i: usize,
    obs: [f32; 8],
}

impl ProsocialAgent {
    /// Its action (eqs. 5-6) for its own state `s^P` (the first 4 values of `own`) and I's
    /// message: `o^P = (s^P, s^I)`.
    pub fn act(&mut self, own: &[f32], heard: &IntrospectiveMessage) -> Result<usize, LearnError> {
        self.obs[..4].copy_from_slice(&own[..4]);
        self.obs[4..].copy_from_slice(&heard.state);
        let (n_p, n_i) = (self.n_p, self.n_i);
        let q_p = self.q.q_values(&self.obs);
        let m = PayoffMatrix::new(q_p, n_p, n_i).map_err(|e| LearnError::from_game("P", e))?;
        let (e_p, e_i) = expected_pair(&m).map_err(|e| LearnError::from_game("P", e))?; // eq. 5
        let b = (heard.best_response as usize).min(n_i - 1);
        let (a_p, _) =
            leader_action(&m, b, m.get(e_p, e_i)).map_err(|e| LearnError::from_game("P", e))?; // eq. 6
        Ok(a_p)
    }
}

/// The two robots of a trained SLiCC learner, each with a copy of its own network; an error
/// for another learner, or an action set too large for the one-byte `b`.
pub fn split(learner: &dyn Learner) -> Result<(ProsocialAgent, IntrospectiveAgent), String> {
    if learner.kind() != LearnerKind::Slicc {
        return Err(format!(
            "one-way execution is SLiCC's: this run's learner is {}",
            learner.kind().name()
        ));
    }
    let nets = learner.networks();
    if nets.len() != 2 {
        return Err(format!(
            "one-way execution is written for the pair P and I: this run's team has {} \
             followers (env.followers)",
            nets.len() - 1
        ));
    }
    let find = |name: &str| {
        nets.iter()
            .find(|(n, _)| *n == name)
            .map(|(_, m)| (*m).clone())
            .ok_or_else(|| format!("the learner has no network {name}"))
    };
    let (p, i) = (find("P")?, find("I")?);
    let n_i = i.shape().output;
    if n_i > 256 || p.shape().output % n_i != 0 || p.shape().input != 8 {
        return Err(format!(
            "one-way execution needs at most 256 actions for I and P's network over \
             (s^P, s^I) with n_P x n_I outputs (have {} -> {}, I {})",
            p.shape().input,
            p.shape().output,
            n_i
        ));
    }
    let n_p = p.shape().output / n_i;
    Ok((
        ProsocialAgent {
            q: Forward::new(p),
            n_p,
            n_i,
            obs: [0.0; 8],
        },
        IntrospectiveAgent { q: Forward::new(i) },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_message_survives_its_bytes() {
        let m = IntrospectiveMessage {
            state: [0.25, -1.5e-3, f32::MIN_POSITIVE, -0.0],
            best_response: 8,
        };
        let bytes = m.encode();
        assert_eq!(bytes.len(), MESSAGE_BYTES);
        let back = IntrospectiveMessage::decode(&bytes);
        assert_eq!(back.best_response, 8);
        for (a, b) in back.state.iter().zip(m.state) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }
}
