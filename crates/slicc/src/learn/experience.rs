//! What every learner shares: the replay buffer `D` with a reusable minibatch, the replay
//! sampling stream and the exploration stream, and how they are checkpointed.

use super::replay::{Batch, ReplayBuffer, Transition};
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::rng::{self, Rng64, Stream};

/// Replay buffer, minibatch and the two learner-side randomness streams.
#[derive(Debug, Clone)]
pub struct Experience {
    replay: ReplayBuffer,
    batch: Batch,
    batch_size: usize,
    action_counts: Vec<usize>,
    /// Epsilon-greedy draws.
    pub explore_rng: Rng64,
    replay_rng: Rng64,
}

impl Experience {
    /// A buffer of `capacity` transitions for agents with these observation sizes and action
    /// counts.
    pub fn new(
        capacity: usize,
        batch_size: usize,
        obs_sizes: &[usize],
        action_counts: &[usize],
        seed: u64,
    ) -> Self {
        Self::with_state(capacity, batch_size, obs_sizes, action_counts, 0, seed)
    }

    /// [`Experience::new`] storing each transition's global state of `state_size` values too
    /// (0: none).
    pub fn with_state(
        capacity: usize,
        batch_size: usize,
        obs_sizes: &[usize],
        action_counts: &[usize],
        state_size: usize,
        seed: u64,
    ) -> Self {
        Self {
            replay: ReplayBuffer::with_state(capacity, obs_sizes, state_size),
            batch: Batch::with_state(batch_size, obs_sizes, state_size),
            batch_size,
            action_counts: action_counts.to_vec(),
            explore_rng: rng::stream(seed, Stream::Exploration),
            replay_rng: rng::stream(seed, Stream::Replay),
        }
    }

    /// The replay buffer.
    pub fn replay(&self) -> &ReplayBuffer {
        &self.replay
    }

    /// Stores a transition (Algorithm 1, line 7).
    pub fn remember(&mut self, t: &Transition) {
        self.replay.push(t);
    }

    /// Samples a minibatch (line 8), once the buffer holds one; `None` before that. The batch
    /// is lent out, so the learner can read it while it updates its networks; give it back
    /// with [`Experience::recycle`] and the next one reuses its memory (no allocation).
    pub fn sample(&mut self) -> Option<Batch> {
        if self.replay.len() < self.batch_size {
            return None;
        }
        self.replay.sample(&mut self.replay_rng, &mut self.batch);
        Some(std::mem::take(&mut self.batch))
    }

    /// Returns a batch from [`Experience::sample`] for the next one to reuse.
    pub fn recycle(&mut self, batch: Batch) {
        self.batch = batch;
    }

    /// Saves the buffer and both streams.
    pub fn save_state(&self, w: &mut StateWriter) {
        self.replay.save_state(w);
        w.value("rng.explore", &self.explore_rng);
        w.value("rng.replay", &self.replay_rng);
    }

    /// Restores what [`Experience::save_state`] saved.
    pub fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        self.replay.load_state(r, &self.action_counts)?;
        self.explore_rng = r.value("rng.explore")?;
        self.replay_rng = r.value("rng.replay")?;
        Ok(())
    }
}

/// The output index of each row's joint action `(a^P, a^I_1, .., a^I_k)` in a table over
/// the joint actions of every agent (`actions[k]` holds agent k's, one per row), in the mixed
/// radix of `counts` with P most significant ([`crate::game::team::joint_index`]); for two
/// agents in a `n_P x n_I` table, `n_I a^P + a^I`.
pub fn joint_columns(actions: &[Vec<usize>], counts: &[usize], out: &mut [usize]) {
    for (row, c) in out.iter_mut().enumerate() {
        let mut index = 0;
        for (a, &n) in actions.iter().zip(counts) {
            index = index * n + a[row];
        }
        *c = index;
    }
}
