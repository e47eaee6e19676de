//! Seeded randomness. A run owns one seed; every consumer of randomness (initial states,
//! environment noise, exploration, replay sampling, weight initialisation, evaluation) draws from
//! its own stream. Streams are the same xoshiro256++ generator advanced by `long_jump` (2^192
//! steps) per stream index, so they never overlap, and adding draws to one stream never shifts
//! another: a run is a pure function of (config, seed).

use rand::RngExt;
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;

/// The generator used everywhere. Portable and serialisable (its state is four `u64`s).
pub type Rng64 = Xoshiro256PlusPlus;

/// The independent randomness streams of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Stream {
    /// Initial robot positions and headings.
    EnvInit = 0,
    /// Additive Gaussian noise of the dynamics (eqs. 1-4).
    EnvNoise = 1,
    /// Epsilon-greedy exploration.
    Exploration = 2,
    /// Minibatch sampling from the replay buffer.
    Replay = 3,
    /// Network weight initialisation.
    NetworkInit = 4,
    /// Greedy evaluation episodes (their own initial states and noise).
    Evaluation = 5,
    /// Which messages a lossy link drops (`experiment::communication`).
    Link = 6,
}

/// The seed of episode `episode` (0-based) of a task that is reseeded every episode (a user's
/// task without saved streams): SplitMix64's output for `base` advanced by `episode + 1`
/// steps, where `base` is drawn from the run's stream (training: [`Stream::EnvInit`];
/// evaluation: [`Stream::Evaluation`]). A pure function of both, so a resumed run meets the
/// episodes it would have met.
pub fn episode_seed(base: u64, episode: u64) -> u64 {
    let mut z = base.wrapping_add(episode.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator for `stream` of a run seeded with `seed`.
pub fn stream(seed: u64, stream: Stream) -> Rng64 {
    let mut rng = Rng64::seed_from_u64(seed);
    for _ in 0..stream as u8 {
        rng.long_jump();
    }
    rng
}

/// A uniform draw from `[lo, hi)`.
pub fn uniform(rng: &mut Rng64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// A uniform index in `0..n` (`n > 0`).
pub fn index(rng: &mut Rng64, n: usize) -> usize {
    rng.random_range(0..n)
}

/// A Bernoulli draw: `true` with probability `p`.
pub fn chance(rng: &mut Rng64, p: f64) -> bool {
    rng.random::<f64>() < p
}

/// A draw from `N(0, std^2)`; exactly 0 (and no draw) when `std == 0`, so noise-free tests stay
/// noise-free without disturbing other streams.
pub fn gaussian(rng: &mut Rng64, std: f64) -> f64 {
    if std == 0.0 {
        0.0
    } else {
        let z: f64 = rng.sample(StandardNormal);
        std * z
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4)
            .map({
                let mut r = stream(7, Stream::EnvNoise);
                move |_| r.next_u64()
            })
            .collect();
        let b: Vec<u64> = (0..4)
            .map({
                let mut r = stream(7, Stream::EnvNoise);
                move |_| r.next_u64()
            })
            .collect();
        let c: Vec<u64> = (0..4)
            .map({
                let mut r = stream(7, Stream::EnvInit);
                move |_| r.next_u64()
            })
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn gaussian_has_the_requested_spread() {
        let mut r = stream(1, Stream::EnvNoise);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| gaussian(&mut r, 0.5)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var.sqrt() - 0.5).abs() < 0.02, "std {}", var.sqrt());
        assert_eq!(gaussian(&mut r, 0.0), 0.0);
    }
}
