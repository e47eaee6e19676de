//! Bootstrap values remembered per replay transition while the target network stays the same.
//!
//! A target network changes only when it is synced (every `learn.target_sync` updates), so
//! `max_u Q_target(o', u)` of a stored transition (Algorithm 1, lines 9-10) is the same number
//! every time the transition is drawn in between: a minibatch samples with replacement from a
//! buffer that, early in training, holds fewer transitions than the 128 000 rows 2000 updates
//! draw. The cache keeps, per replay slot, the last value computed with the transition it
//! came from and a key for anything else it depends on (P's target: the column `F^I(o^I')`,
//! which comes from I's online network by default, `learn.follower_source`); a new target
//! version (a sync or a load, `QNetwork::bootstrap_version`) empties it. Only rows that miss
//! are evaluated, gathered into a smaller minibatch.
//!
//! A row's value does not depend on the other rows evaluated with it (every kernel computes
//! each row by the same operations, tested in `nn::kernels`), so training gives the same bits
//! with the cache or without (`learn.bootstrap_cache`, tested in `tests/learners.rs`). The
//! cache is not checkpointed: after a resume it starts empty and refills.

use super::learner::LearnError;
use super::replay::{Batch, UNKNOWN_TRANSITION};

/// One replay slot's remembered value: 16 bytes, so a lookup touches one cache line.
#[derive(Debug, Clone, Copy)]
struct Slot {
    /// The transition the value belongs to (`Batch::ids`), or [`UNKNOWN_TRANSITION`]: none.
    id: u64,
    /// `max_u Q_boot(o', u)`.
    max: f32,
    /// The caller's key it was computed for.
    key: u16,
    /// Its argmax, or [`NO_ARG`] when it was computed without one.
    arg: u16,
}

/// Marks a value remembered without its argmax.
const NO_ARG: u16 = u16::MAX;

const EMPTY: Slot = Slot {
    id: UNKNOWN_TRANSITION,
    max: 0.0,
    key: 0,
    arg: NO_ARG,
};

/// Remembered bootstrap values of one network, one per replay slot, and scratch for a
/// minibatch's misses. Everything is allocated at construction. (`Default` is a cache of no
/// slots and no minibatch, which allocates nothing.)
#[derive(Debug, Clone, Default)]
pub struct BootstrapCache {
    slots: Vec<Slot>,
    /// The target version every remembered value was computed under.
    version: u64,
    /// The minibatch rows that missed (`0..batch` when every row is evaluated).
    rows: Vec<usize>,
    /// Their next observations, one after another.
    obs: Vec<f32>,
    /// Their computed values.
    miss_max: Vec<f32>,
    /// Their computed argmaxes.
    miss_arg: Vec<usize>,
    obs_dim: usize,
    lookups: u64,
    hits: u64,
}

impl BootstrapCache {
    /// A cache for a buffer of `capacity` slots, minibatches of `batch` rows and observations
    /// of `obs_dim` values. `capacity = 0` gives a cache that remembers nothing.
    pub fn new(capacity: usize, batch: usize, obs_dim: usize) -> Self {
        Self {
            slots: vec![EMPTY; capacity],
            version: 0,
            rows: (0..batch).collect(),
            obs: vec![0.0; batch * obs_dim],
            miss_max: vec![0.0; batch],
            miss_arg: vec![0; batch],
            obs_dim,
            lookups: 0,
            hits: 0,
        }
    }

    /// `(hits, lookups)` so far: how many rows took a remembered value, of how many looked up.
    pub fn hits(&self) -> (u64, u64) {
        (self.hits, self.lookups)
    }

    /// Fills `max` (and `arg`, when given) for every row of `batch`, agent `agent`'s next
    /// observations: rows whose transition has a value remembered under `version` and
    /// `key(row)` take it, the others are evaluated by `compute(next_obs, n, original, max,
    /// arg)` as one smaller minibatch of `n` rows (in the original order; `original[i]` is the
    /// batch row of its row `i`) and remembered. `version = None` (no target network)
    /// evaluates every row and remembers nothing, and so does a row whose id is
    /// [`UNKNOWN_TRANSITION`] (a batch not sampled from a replay buffer).
    #[allow(clippy::too_many_arguments)] // the batch, what the values depend on, and outputs
    pub fn fill<C>(
        &mut self,
        batch: &Batch,
        agent: usize,
        version: Option<u64>,
        key: impl Fn(usize) -> u32,
        max: &mut [f32],
        mut arg: Option<&mut [usize]>,
        compute: C,
    ) -> Result<(), LearnError>
    where
        C: FnOnce(
            &[f32],
            usize,
            &[usize],
            &mut [f32],
            Option<&mut [usize]>,
        ) -> Result<(), LearnError>,
    {
        let (n, d) = (batch.len, self.obs_dim);
        let next_obs = &batch.next_obs[agent];
        debug_assert!(
            next_obs.len() >= n * d,
            "next observations of {d} values per row"
        );
        let Some(version) = version.filter(|_| !self.slots.is_empty()) else {
            // Every row, in place.
            for (i, r) in self.rows.iter_mut().enumerate() {
                *r = i;
            }
            return compute(next_obs, n, &self.rows[..n], max, arg);
        };
        if version != self.version {
            self.slots.fill(EMPTY);
            self.version = version;
        }
        let mut misses = 0;
        for r in 0..n {
            let id = batch.ids[r];
            let slot = self.slots[batch.slots[r]];
            let hit = id != UNKNOWN_TRANSITION
                && slot.id == id
                && u32::from(slot.key) == key(r)
                && (arg.is_none() || slot.arg != NO_ARG);
            if hit {
                max[r] = slot.max;
                if let Some(arg) = arg.as_deref_mut() {
                    arg[r] = usize::from(slot.arg);
                }
            } else {
                self.rows[misses] = r;
                self.obs[misses * d..(misses + 1) * d]
                    .copy_from_slice(&next_obs[r * d..(r + 1) * d]);
                misses += 1;
            }
        }
        self.lookups += n as u64;
        self.hits += (n - misses) as u64;
        if misses == 0 {
            return Ok(());
        }
        let want_arg = arg.is_some();
        compute(
            &self.obs[..misses * d],
            misses,
            &self.rows[..misses],
            &mut self.miss_max[..misses],
            want_arg.then_some(&mut self.miss_arg[..misses]),
        )?;
        for (i, &r) in self.rows[..misses].iter().enumerate() {
            max[r] = self.miss_max[i];
            if let Some(arg) = arg.as_deref_mut() {
                arg[r] = self.miss_arg[i];
            }
            // A key or argmax too large for the slot's fields is not remembered (never the
            // case for the paper's 9 and 81 actions), nor is a row of no known transition.
            let key = u16::try_from(key(r)).ok();
            let arg = if want_arg {
                u16::try_from(self.miss_arg[i])
                    .ok()
                    .filter(|&a| a != NO_ARG)
            } else {
                Some(NO_ARG)
            };
            if let (Some(key), Some(arg)) = (key, arg)
                && batch.ids[r] != UNKNOWN_TRANSITION
            {
                self.slots[batch.slots[r]] = Slot {
                    id: batch.ids[r],
                    max: self.miss_max[i],
                    key,
                    arg,
                };
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A batch drawn from `slots` holding transitions `ids`; row `r`'s next observation (one
    /// value) is its id.
    fn batch(slots: &[usize], ids: &[u64]) -> Batch {
        let mut b = Batch::new(slots.len(), &[1, 1]);
        b.slots = slots.to_vec();
        b.ids = ids.to_vec();
        for (r, &id) in ids.iter().enumerate() {
            b.next_obs[0][r] = id as f32;
        }
        b
    }

    struct Filled {
        max: Vec<f32>,
        arg: Vec<usize>,
        /// The next observations `compute` was given, in order, and its `original` rows.
        computed: Vec<f32>,
        original: Vec<usize>,
    }

    /// `fill` with a `compute` that gives `10 o' + key` and argmax `o' + 1`.
    fn fill(
        c: &mut BootstrapCache,
        b: &Batch,
        version: Option<u64>,
        key: u32,
        arg: bool,
    ) -> Filled {
        let mut out = Filled {
            max: vec![-1.0; b.len],
            arg: vec![0; b.len],
            computed: vec![],
            original: vec![],
        };
        let (computed, original) = (&mut out.computed, &mut out.original);
        c.fill(
            b,
            0,
            version,
            |_| key,
            &mut out.max,
            arg.then_some(&mut out.arg[..]),
            |obs, n, rows, max, mut args| {
                for i in 0..n {
                    max[i] = 10.0 * obs[i] + key as f32;
                    if let Some(a) = args.as_deref_mut() {
                        a[i] = obs[i] as usize + 1;
                    }
                    computed.push(obs[i]);
                    original.push(rows[i]);
                }
                Ok(())
            },
        )
        .unwrap();
        out
    }

    #[test]
    fn a_transition_drawn_again_under_the_same_target_is_not_recomputed() {
        let mut c = BootstrapCache::new(8, 4, 1);
        let b = batch(&[0, 3, 5, 3], &[10, 13, 15, 13]);
        let first = fill(&mut c, &b, Some(0), 0, true);
        assert_eq!(first.max, [100.0, 130.0, 150.0, 130.0]);
        assert_eq!(first.arg, [11, 14, 16, 14]);
        // Slot 3 twice in one minibatch: both rows were misses, so both were computed.
        assert_eq!(first.computed, [10.0, 13.0, 15.0, 13.0]);
        let again = fill(&mut c, &b, Some(0), 0, true);
        assert_eq!((again.max, again.arg), (first.max, first.arg));
        assert!(again.computed.is_empty());
        assert_eq!(c.hits(), (4, 8));
    }

    #[test]
    fn a_new_target_a_new_key_or_an_overwritten_slot_is_computed_again() {
        let mut c = BootstrapCache::new(8, 3, 1);
        let b = batch(&[1, 2, 4], &[1, 2, 4]);
        fill(&mut c, &b, Some(0), 0, false);
        assert_eq!(
            fill(&mut c, &b, Some(1), 0, false).computed,
            [1.0, 2.0, 4.0]
        );
        let rekeyed = fill(&mut c, &b, Some(1), 7, false);
        assert_eq!(rekeyed.max, [17.0, 27.0, 47.0]);
        assert_eq!(rekeyed.computed.len(), 3);
        // Slot 2 now holds transition 10: only its row is computed, and handed over as row 1.
        let b2 = batch(&[1, 2, 4], &[1, 10, 4]);
        let overwritten = fill(&mut c, &b2, Some(1), 7, false);
        assert_eq!(
            (overwritten.computed, overwritten.original),
            (vec![10.0], vec![1])
        );
        assert_eq!(overwritten.max, [17.0, 107.0, 47.0]);
    }

    #[test]
    fn a_value_remembered_without_its_argmax_is_recomputed_when_the_argmax_is_asked() {
        let mut c = BootstrapCache::new(4, 2, 1);
        let b = batch(&[0, 1], &[5, 6]);
        fill(&mut c, &b, Some(0), 0, false);
        let with_arg = fill(&mut c, &b, Some(0), 0, true);
        assert_eq!(with_arg.computed.len(), 2);
        assert_eq!(with_arg.arg, [6, 7]);
    }

    #[test]
    fn without_a_target_network_or_slots_every_row_is_computed_in_place() {
        let b = batch(&[0, 1, 0], &[3, 4, 3]);
        for (mut c, version) in [
            (BootstrapCache::new(4, 3, 1), None),
            (BootstrapCache::new(0, 3, 1), Some(0)),
        ] {
            for _ in 0..2 {
                let f = fill(&mut c, &b, version, 0, true);
                assert_eq!(f.computed, [3.0, 4.0, 3.0]);
                assert_eq!(f.original, [0, 1, 2]);
                assert_eq!(f.max, [30.0, 40.0, 30.0]);
            }
            assert_eq!(c.hits().0, 0);
        }
    }

    #[test]
    fn rows_of_no_known_transition_are_always_computed() {
        // `Batch::new`'s rows: every slot 0, every id unknown.
        let mut c = BootstrapCache::new(4, 2, 1);
        let mut b = Batch::new(2, &[1, 1]);
        b.next_obs[0] = vec![1.0, 2.0];
        for _ in 0..2 {
            assert_eq!(fill(&mut c, &b, Some(0), 0, false).computed, [1.0, 2.0]);
        }
        assert_eq!(c.hits(), (0, 4));
    }

    #[test]
    fn a_failed_computation_remembers_nothing() {
        let mut c = BootstrapCache::new(4, 2, 1);
        let b = batch(&[0, 1], &[5, 6]);
        let mut max = [0.0; 2];
        let e = c.fill(
            &b,
            0,
            Some(0),
            |_| 0,
            &mut max,
            None,
            |_, _, _, _, _| {
                Err(LearnError::Diverged {
                    network: "T",
                    what: "a test".into(),
                })
            },
        );
        assert!(e.is_err());
        assert_eq!(fill(&mut c, &b, Some(0), 0, false).computed.len(), 2);
    }
}
