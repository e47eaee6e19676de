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
    let mut config = learner_config(kind);
    config.learn.bootstrap_cache = cache;
    loop_rate_of(config, steps)
}

/// The defaults for `kind` (centralized DQN and VDN on the global reward, as they learn).
fn learner_config(kind: LearnerKind) -> RunConfig {
    let mut config = RunConfig {
        learner: kind,
        episodes: usize::MAX / 2,
        ..RunConfig::default()
    };
    if kind.learns_team_reward() {
        config.env.reward = RewardPrototype::Global;
    }
    config
}

/// [`loop_rate`] of the training `config` describes (its episode count is ignored).
pub fn loop_rate_of(config: RunConfig, steps: usize) -> Result<LoopRate, BenchError> {
    time_loop(&mut trainer_for(config)?, steps)
}

/// A trainer of `config` that does not stop by itself.
fn trainer_for(mut config: RunConfig) -> Result<Trainer, BenchError> {
    config.episodes = usize::MAX / 2;
    Ok(Trainer::new(config)?)
}

/// `trainer`'s steps per second from step `WARM_UP_STEPS` on, over `steps` steps.
fn time_loop(trainer: &mut Trainer, steps: usize) -> Result<LoopRate, BenchError> {
    while trainer.total_steps() < WARM_UP_STEPS {
        trainer.train_episode()?;
    }
    let cache_hits = |t: &Trainer| QNetwork::cache_hits_of(t.learner().q_networks());
    let (hits0, lookups0) = cache_hits(trainer);
    let start = Instant::now();
    let first = trainer.total_steps();
    while trainer.total_steps() - first < steps as u64 {
        trainer.train_episode()?;
    }
    let steps_per_s = (trainer.total_steps() - first) as f64 / start.elapsed().as_secs_f64();
    let (hits, lookups) = cache_hits(trainer);
    let cached = (hits - hits0) as f64 / ((lookups - lookups0) as f64).max(1.0);
    Ok(LoopRate {
        steps_per_s,
        cached,
    })
}

/// What one learner's training costs with a team of `followers` followers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamCost {
    /// The learner.
    pub kind: LearnerKind,
    /// Followers `k`.
    pub followers: usize,
    /// With the followers study's settings (`experiment::followers::STUDY_SETTINGS`: sparse
    /// Adam, P's best reply, no policy average), or the defaults.
    pub study_settings: bool,
    /// Environment steps per second of its training loop ([`loop_rate_of`]).
    pub steps_per_s: f64,
    /// Parameters of its networks (one copy of each).
    pub parameters: usize,
    /// Bytes its training holds: online, target, Adam's two moments and the gradient of
    /// every network (and the policy average's copy, where on), and the replay buffer.
    pub memory_bytes: usize,
}

/// [`TeamCost`] of `kind` with `followers` followers, timed over `steps` steps.
pub fn team_cost(
    kind: LearnerKind,
    followers: usize,
    study_settings: bool,
    steps: usize,
) -> Result<TeamCost, BenchError> {
    let mut config = learner_config(kind);
    config.env.followers = followers;
    if study_settings {
        for set in crate::experiment::followers::STUDY_SETTINGS {
            config = config.with_override(set)?;
        }
    }
    let agents = crate::env::task::agent_specs(&config.env);
    let copies = 5 + usize::from(config.learn.policy_average > 0.0);
    let sizes: Vec<usize> = agents.iter().map(|a| a.observation_size).collect();
    let replay =
        config.learn.replay_capacity * crate::learn::ReplayBuffer::bytes_per_transition(&sizes);
    let mut trainer = trainer_for(config)?;
    let parameters: usize = trainer
        .learner()
        .networks()
        .iter()
        .map(|(_, n)| n.shape().parameter_count())
        .sum();
    let rate = time_loop(&mut trainer, steps)?;
    Ok(TeamCost {
        kind,
        followers,
        study_settings,
        steps_per_s: rate.steps_per_s,
        parameters,
        memory_bytes: parameters * 4 * copies + replay,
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
