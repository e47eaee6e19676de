//! The replay buffer `D` of Algorithm 1: a preallocated ring of fixed-size transitions holding
//! every agent's observations, actions, rewards and next observations, and the terminated flag.
//! Uniform minibatch sampling from a seeded stream; nothing allocates after construction.

use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::rng::{self, Rng64};

/// One joint transition `(τ^P, τ^I)` (with more followers `(τ^P, τ^I_1, ..)`), borrowed from
/// the caller; every field has one entry per agent.
#[derive(Debug, Clone, Copy)]
pub struct Transition<'a> {
    /// `(o^P_t, o^I_t)`.
    pub obs: &'a [&'a [f32]],
    /// `(a^P_t, a^I_t)`.
    pub actions: &'a [usize],
    /// `(r^P_t, r^I_t)`.
    pub rewards: &'a [f64],
    /// `(o^P_{t+1}, o^I_{t+1})`.
    pub next_obs: &'a [&'a [f32]],
    /// The task's global state `s_t` (`MultiAgentEnv::state`), for a buffer that stores one
    /// (QMIX's mixer reads it); empty otherwise.
    pub state: &'a [f32],
    /// `s_{t+1}`, as `state`.
    pub next_state: &'a [f32],
    /// `o_{t+1}` is terminal (the object dropped): its target is the reward alone. A time-limit
    /// truncation is *not* terminal.
    pub terminated: bool,
}

/// The id of a batch row that is no known stored transition (`Batch::new`'s rows, until a
/// buffer samples into them): its bootstrap value is never remembered.
pub const UNKNOWN_TRANSITION: u64 = u64::MAX;

/// A sampled minibatch, laid out row-major per agent for the networks.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// Rows in the batch.
    pub len: usize,
    /// Per agent, `len x observation_size`.
    pub obs: Vec<Vec<f32>>,
    /// Per agent, `len x observation_size`.
    pub next_obs: Vec<Vec<f32>>,
    /// `len x state size`: the global states, where the buffer stores them (else empty).
    pub state: Vec<f32>,
    /// `len x state size`: the next global states, as `state`.
    pub next_state: Vec<f32>,
    /// Per agent, `len` actions.
    pub actions: Vec<Vec<usize>>,
    /// Per agent, `len` rewards.
    pub rewards: Vec<Vec<f32>>,
    /// `len` flags.
    pub terminated: Vec<bool>,
    /// Per row, the replay slot it was drawn from.
    pub slots: Vec<usize>,
    /// Per row, which transition that slot held: a number no other transition stored in this
    /// buffer shares, so a value computed for a row can be recognised when the same
    /// transition is drawn again (`learn::bootstrap_cache`); [`UNKNOWN_TRANSITION`] for a
    /// row not sampled from a buffer.
    pub ids: Vec<u64>,
}

impl Batch {
    /// An empty batch with room for `len` rows of agents with these observation sizes.
    pub fn new(len: usize, obs_sizes: &[usize]) -> Self {
        Self::with_state(len, obs_sizes, 0)
    }

    /// [`Batch::new`] with room for a global state of `state_size` values per row.
    pub fn with_state(len: usize, obs_sizes: &[usize], state_size: usize) -> Self {
        let agents = obs_sizes.len();
        Self {
            len,
            obs: obs_sizes.iter().map(|d| vec![0.0; len * d]).collect(),
            next_obs: obs_sizes.iter().map(|d| vec![0.0; len * d]).collect(),
            state: vec![0.0; len * state_size],
            next_state: vec![0.0; len * state_size],
            actions: vec![vec![0; len]; agents],
            rewards: vec![vec![0.0; len]; agents],
            terminated: vec![false; len],
            slots: vec![0; len],
            ids: vec![UNKNOWN_TRANSITION; len],
        }
    }
}

/// The ring buffer.
#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_sizes: Vec<usize>,
    len: usize,
    cursor: usize,
    obs: Vec<Vec<f32>>,
    next_obs: Vec<Vec<f32>>,
    /// Values of the global state per transition (0: none stored).
    state_size: usize,
    state: Vec<f32>,
    next_state: Vec<f32>,
    actions: Vec<Vec<u16>>,
    rewards: Vec<Vec<f32>>,
    terminated: Vec<bool>,
    /// Per slot, the number of the transition it holds (see [`Batch::ids`]).
    ids: Vec<u64>,
    /// The next transition's number: pushes so far, plus the transitions each load brought.
    pushes: u64,
}

impl ReplayBuffer {
    /// Bytes one transition takes in a buffer for observations of `obs_sizes` values (both
    /// observations and next observations, actions, rewards, the terminal flag, its number).
    pub fn bytes_per_transition(obs_sizes: &[usize]) -> usize {
        let agents = obs_sizes.len();
        let f32s = 2 * obs_sizes.iter().sum::<usize>() + agents;
        f32s * 4 + agents * std::mem::size_of::<u16>() + 1 + std::mem::size_of::<u64>()
    }

    /// A buffer for `capacity` transitions of agents with these observation sizes.
    pub fn new(capacity: usize, obs_sizes: &[usize]) -> Self {
        Self::with_state(capacity, obs_sizes, 0)
    }

    /// [`ReplayBuffer::new`] storing also each transition's global state and next state, of
    /// `state_size` values (0: none).
    pub fn with_state(capacity: usize, obs_sizes: &[usize], state_size: usize) -> Self {
        let agents = obs_sizes.len();
        Self {
            capacity,
            obs_sizes: obs_sizes.to_vec(),
            len: 0,
            cursor: 0,
            obs: obs_sizes.iter().map(|d| vec![0.0; capacity * d]).collect(),
            next_obs: obs_sizes.iter().map(|d| vec![0.0; capacity * d]).collect(),
            state_size,
            state: vec![0.0; capacity * state_size],
            next_state: vec![0.0; capacity * state_size],
            actions: vec![vec![0; capacity]; agents],
            rewards: vec![vec![0.0; capacity]; agents],
            terminated: vec![false; capacity],
            ids: vec![0; capacity],
            pushes: 0,
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Nothing stored yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Maximum transitions held.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Where the next transition goes.
    pub fn cursor(&self) -> usize {
        self.cursor
    }

    /// Stores a transition, overwriting the oldest once full.
    pub fn push(&mut self, t: &Transition) {
        let c = self.cursor;
        for k in 0..self.obs_sizes.len() {
            let d = self.obs_sizes[k];
            self.obs[k][c * d..(c + 1) * d].copy_from_slice(&t.obs[k][..d]);
            self.next_obs[k][c * d..(c + 1) * d].copy_from_slice(&t.next_obs[k][..d]);
            self.actions[k][c] = t.actions[k] as u16;
            self.rewards[k][c] = t.rewards[k] as f32;
        }
        let s = self.state_size;
        if s > 0 {
            self.state[c * s..(c + 1) * s].copy_from_slice(&t.state[..s]);
            self.next_state[c * s..(c + 1) * s].copy_from_slice(&t.next_state[..s]);
        }
        self.terminated[c] = t.terminated;
        self.ids[c] = self.pushes;
        self.pushes += 1;
        self.cursor = (c + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Saves contents, length and cursor (only the filled part of the ring).
    pub fn save_state(&self, w: &mut StateWriter) {
        let n = self.len;
        for k in 0..self.obs_sizes.len() {
            let d = self.obs_sizes[k];
            w.f32s(&format!("replay.obs.{k}"), &self.obs[k][..n * d]);
            w.f32s(&format!("replay.next_obs.{k}"), &self.next_obs[k][..n * d]);
            w.u64s(
                &format!("replay.actions.{k}"),
                self.actions[k][..n].iter().map(|&a| a as u64),
            );
            w.f32s(&format!("replay.rewards.{k}"), &self.rewards[k][..n]);
        }
        let s = self.state_size;
        if s > 0 {
            w.f32s("replay.state", &self.state[..n * s]);
            w.f32s("replay.next_state", &self.next_state[..n * s]);
        }
        w.u8s(
            "replay.terminated",
            self.terminated[..n].iter().map(|&t| t as u8),
        );
        w.value("replay.len", &self.len);
        w.value("replay.cursor", &self.cursor);
    }

    /// Restores what [`ReplayBuffer::save_state`] saved; every stored action must be below its
    /// agent's action count (a checkpoint of another action set is refused, not replayed).
    pub fn load_state(
        &mut self,
        r: &StateReader,
        action_counts: &[usize],
    ) -> Result<(), StateError> {
        let n: usize = r.value("replay.len")?;
        let cursor: usize = r.value("replay.cursor")?;
        if n > self.capacity || cursor >= self.capacity.max(1) {
            return Err(StateError::Entry {
                source_name: "checkpoint".into(),
                name: "replay.len".into(),
                problem: format!(
                    "{n} (cursor {cursor}) does not fit a buffer of capacity {}",
                    self.capacity
                ),
            });
        }
        for (k, &count) in action_counts.iter().enumerate() {
            let d = self.obs_sizes[k];
            r.f32s_into(&format!("replay.obs.{k}"), &mut self.obs[k][..n * d])?;
            r.f32s_into(
                &format!("replay.next_obs.{k}"),
                &mut self.next_obs[k][..n * d],
            )?;
            let actions = r.u64s(&format!("replay.actions.{k}"), n)?;
            if let Some(bad) = actions.iter().find(|&&a| a as usize >= count) {
                return Err(StateError::Entry {
                    source_name: "checkpoint".into(),
                    name: format!("replay.actions.{k}"),
                    problem: format!("holds action {bad}, but agent {k} has {count} actions"),
                });
            }
            for (a, v) in self.actions[k].iter_mut().zip(actions) {
                *a = v as u16;
            }
            r.f32s_into(&format!("replay.rewards.{k}"), &mut self.rewards[k][..n])?;
        }
        let s = self.state_size;
        if s > 0 {
            r.f32s_into("replay.state", &mut self.state[..n * s])?;
            r.f32s_into("replay.next_state", &mut self.next_state[..n * s])?;
        }
        for (t, &v) in self
            .terminated
            .iter_mut()
            .zip(r.u8s("replay.terminated", n)?)
        {
            *t = v != 0;
        }
        self.len = n;
        self.cursor = cursor;
        // Numbers not used before, so no value remembered for a transition this buffer held
        // before the load can be taken for a loaded one.
        for (j, id) in self.ids[..n].iter_mut().enumerate() {
            *id = self.pushes + j as u64;
        }
        self.pushes += n as u64;
        Ok(())
    }

    /// Fills `batch` with `batch.len` transitions drawn uniformly with replacement.
    pub fn sample(&self, rng: &mut Rng64, batch: &mut Batch) {
        assert!(!self.is_empty(), "sample from an empty replay buffer");
        for row in 0..batch.len {
            let j = rng::index(rng, self.len);
            for k in 0..self.obs_sizes.len() {
                let d = self.obs_sizes[k];
                batch.obs[k][row * d..(row + 1) * d]
                    .copy_from_slice(&self.obs[k][j * d..(j + 1) * d]);
                batch.next_obs[k][row * d..(row + 1) * d]
                    .copy_from_slice(&self.next_obs[k][j * d..(j + 1) * d]);
                batch.actions[k][row] = self.actions[k][j] as usize;
                batch.rewards[k][row] = self.rewards[k][j];
            }
            let s = self.state_size;
            if s > 0 {
                batch.state[row * s..(row + 1) * s]
                    .copy_from_slice(&self.state[j * s..(j + 1) * s]);
                batch.next_state[row * s..(row + 1) * s]
                    .copy_from_slice(&self.next_state[j * s..(j + 1) * s]);
            }
            batch.terminated[row] = self.terminated[j];
            batch.slots[row] = j;
            batch.ids[row] = self.ids[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, stream};

    fn push(buf: &mut ReplayBuffer, v: f32) {
        let op = [v; 2];
        let oi = [v + 0.5];
        let np = [v + 1.0; 2];
        let ni = [v + 1.5];
        buf.push(&Transition {
            obs: &[&op, &oi],
            actions: &[v as usize % 3, 1],
            rewards: &[v as f64, -(v as f64)],
            next_obs: &[&np, &ni],
            state: &[],
            next_state: &[],
            terminated: (v as usize).is_multiple_of(2),
        });
    }

    #[test]
    fn a_checkpointed_action_outside_the_action_set_is_refused() {
        let mut buf = ReplayBuffer::new(4, &[2, 1]);
        push(&mut buf, 1.0);
        push(&mut buf, 2.0);
        let mut w = StateWriter::new();
        buf.save_state(&mut w);
        let good = StateReader::from_bytes(&w.to_bytes(), "ok").unwrap();
        let mut copy = ReplayBuffer::new(4, &[2, 1]);
        copy.load_state(&good, &[3, 3]).unwrap();
        w.u64s("replay.actions.1", [1, 200]);
        let bad = StateReader::from_bytes(&w.to_bytes(), "bad").unwrap();
        let e = copy.load_state(&bad, &[3, 3]).unwrap_err().to_string();
        assert!(
            e.contains("replay.actions.1") && e.contains("holds action 200"),
            "{e}"
        );
    }

    #[test]
    fn ring_overwrites_the_oldest_and_rows_stay_consistent() {
        let mut buf = ReplayBuffer::new(4, &[2, 1]);
        for v in 0..6 {
            push(&mut buf, v as f32);
        }
        assert_eq!(buf.len(), 4);
        assert_eq!(buf.cursor(), 2);
        let mut batch = Batch::new(64, &[2, 1]);
        buf.sample(&mut stream(0, Stream::Replay), &mut batch);
        let mut seen = std::collections::BTreeSet::new();
        for r in 0..64 {
            let v = batch.obs[0][2 * r];
            assert!(v >= 2.0, "value {v} should have been overwritten");
            seen.insert(v as i32);
            assert_eq!(batch.obs[1][r], v + 0.5);
            assert_eq!(batch.next_obs[0][2 * r + 1], v + 1.0);
            assert_eq!(batch.next_obs[1][r], v + 1.5);
            assert_eq!(batch.rewards[0][r], v);
            assert_eq!(batch.rewards[1][r], -v);
            assert_eq!(batch.actions[0][r], v as usize % 3);
            assert_eq!(batch.terminated[r], (v as usize).is_multiple_of(2));
        }
        assert_eq!(seen.len(), 4, "uniform sampling reaches every slot");
    }
}
