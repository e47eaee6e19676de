//! The whole training loop's speed: environment steps per second of a learner's training with
//! the defaults, and of two trainings at once (one per core).

use std::time::Instant;

use super::BenchError;
use crate::env::RewardPrototype;
use crate::learn::{LearnerKind, QNetwork};
use crate::train::{RunConfig, Trainer};

/// Steps past which every step makes an update (the replay buffer holds a minibatch and the
/// caches are warm); timing starts there.
const WARM_UP_STEPS: u64 = 500;

/// One learner's training-loop speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopRate {
    /// Environment steps per second.
    pub steps_per_s: f64,
    /// The share of bootstrap rows the networks' caches answered over the timed steps.
    pub cached: f64,
}

/// `kind`'s training with the defaults (centralized DQN and VDN on the global reward, as they
/// learn), from step `WARM_UP_STEPS` on, for `steps` environment steps, with
/// `learn.bootstrap_cache` set to `cache`.
pub fn loop_rate(kind: LearnerKind, steps: usize, cache: bool) -> Result<LoopRate, BenchError> {
    let mut config = RunConfig {
        learner: kind,
        episodes: usize::MAX / 2,
        ..RunConfig::default()
    };
    config.learn.bootstrap_cache = cache;
    if kind.learns_team_reward() {
        config.env.reward = RewardPrototype::Global;
    }
    let mut trainer = Trainer::new(config)?;
    while trainer.total_steps() < WARM_UP_STEPS {
        trainer.train_episode()?;
    }
    let cache_hits = |t: &Trainer| QNetwork::cache_hits_of(t.learner().q_networks());
    let (hits0, lookups0) = cache_hits(&trainer);
    let start = Instant::now();
    let first = trainer.total_steps();
    while trainer.total_steps() - first < steps as u64 {
        trainer.train_episode()?;
    }
    let steps_per_s = (trainer.total_steps() - first) as f64 / start.elapsed().as_secs_f64();
    let (hits, lookups) = cache_hits(&trainer);
    let cached = (hits - hits0) as f64 / ((lookups - lookups0) as f64).max(1.0);
    Ok(LoopRate {
        steps_per_s,
        cached,
    })
}

/// One round of [`parallel_rounds`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParallelRound {
    /// Steps per second of the two trainings together over those of one alone.
    pub ratio: f64,
    /// Steps per second of the two together.
    pub together: f64,
}

/// Two SLiCC trainings at once, one per core, against one alone, `rounds` times: each round
/// times one run and then two, so its ratio comes from its own pair, and the median round
/// ([`super::median_by`] the ratio) is what to report: a slow spell of a shared machine skews one
/// round, not the result.
pub fn parallel_rounds(steps: usize, rounds: usize) -> Result<Vec<ParallelRound>, BenchError> {
    let mut out = Vec::with_capacity(rounds);
    for _ in 0..rounds.max(1) {
        let one = loop_rate(LearnerKind::Slicc, steps, true)?.steps_per_s;
        let rates: Vec<Result<LoopRate, BenchError>> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..2)
                .map(|_| s.spawn(|| loop_rate(LearnerKind::Slicc, steps, true)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("a bench thread panicked"))
                .collect()
        });
        let mut together = 0.0;
        for r in rates {
            together += r?.steps_per_s;
        }
        out.push(ParallelRound {
            ratio: together / one,
            together,
        });
    }
    Ok(out)
}
