//! The statistics of a report: trailing moving averages, means and percentile-bootstrap
//! confidence intervals across seeds (seeded, so a report is reproducible).

use std::collections::VecDeque;

use crate::rng::{self, Rng64};

/// `out[i]` = mean of `xs[i + 1 - w ..= i]`, with the window shortened at the start.
pub fn trailing_mean(xs: &[f64], window: usize) -> Vec<f64> {
    let w = window.max(1);
    let mut out = Vec::with_capacity(xs.len());
    let mut sum = 0.0;
    for i in 0..xs.len() {
        sum += xs[i];
        if i >= w {
            sum -= xs[i - w];
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}

/// [`trailing_mean`] as the values arrive: after each [`push`](TrailingMean::push),
/// [`value`](TrailingMean::value) is the last entry of `trailing_mean` over everything pushed
/// so far, bit for bit. For a live progress line (`slicc train`).
#[derive(Debug, Clone)]
pub struct TrailingMean {
    window: usize,
    last: VecDeque<f64>,
    sum: f64,
}

impl TrailingMean {
    /// An empty mean over the last `window` values (at least 1).
    pub fn new(window: usize) -> Self {
        let window = window.max(1);
        Self {
            window,
            last: VecDeque::with_capacity(window + 1),
            sum: 0.0,
        }
    }

    /// Adds a value, dropping the oldest once `window` are held.
    pub fn push(&mut self, x: f64) {
        self.sum += x;
        self.last.push_back(x);
        if self.last.len() > self.window {
            self.sum -= self.last.pop_front().unwrap_or(0.0);
        }
    }

    /// The mean of the values held (NaN before the first).
    pub fn value(&self) -> f64 {
        if self.last.is_empty() {
            return f64::NAN;
        }
        self.sum / self.last.len() as f64
    }
}

/// The arithmetic mean (NaN for an empty slice).
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// The 95% percentile-bootstrap interval of the mean of `samples`.
pub fn bootstrap_ci(samples: &[f64], resamples: usize, rng: &mut Rng64) -> (f64, f64) {
    let n = samples.len();
    if n < 2 {
        let m = mean(samples);
        return (m, m);
    }
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| (0..n).map(|_| samples[rng::index(rng, n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((q * (resamples - 1) as f64).round() as usize).min(resamples - 1)];
    (at(0.025), at(0.975))
}

/// A per-episode mean across seeds with its 95% bootstrap band.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band {
    /// Mean across seeds.
    pub mean: Vec<f64>,
    /// Lower end of the 95% interval.
    pub lo: Vec<f64>,
    /// Upper end.
    pub hi: Vec<f64>,
}

/// The band of `per_seed` series (truncated to the shortest one).
pub fn band(per_seed: &[Vec<f64>], resamples: usize, rng: &mut Rng64) -> Band {
    let len = per_seed.iter().map(Vec::len).min().unwrap_or(0);
    let mut b = Band::default();
    let mut column = vec![0.0; per_seed.len()];
    for i in 0..len {
        for (c, s) in column.iter_mut().zip(per_seed) {
            *c = s[i];
        }
        b.mean.push(mean(&column));
        let (lo, hi) = bootstrap_ci(&column, resamples, rng);
        b.lo.push(lo);
        b.hi.push(hi);
    }
    b
}

/// The 95% Wilson score interval of `successes` out of `n` (sensible at 0 and n, unlike the
/// normal approximation).
pub fn wilson_interval(successes: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054f64;
    let n = n as f64;
    let p = successes as f64 / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_running_trailing_mean_is_the_batch_one_bit_for_bit() {
        let mut g = rng::stream(3, rng::Stream::Evaluation);
        let xs: Vec<f64> = (0..500)
            .map(|_| rng::uniform(&mut g, -30.0, 70.0))
            .collect();
        for window in [1, 7, 100, 1000] {
            let batch = trailing_mean(&xs, window);
            let mut running = TrailingMean::new(window);
            assert!(running.value().is_nan());
            for (x, want) in xs.iter().zip(&batch) {
                running.push(*x);
                assert_eq!(running.value().to_bits(), want.to_bits(), "window {window}");
            }
        }
    }

    #[test]
    fn wilson_interval_matches_hand_values() {
        // 0 of 10: [0, z²/(n+z²)] = [0, 0.2775]; 5 of 10: 0.5 ± 0.2634 -> [0.2366, 0.7634].
        let (lo, hi) = wilson_interval(0, 10);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.27753).abs() < 1e-4, "{hi}");
        let (lo, hi) = wilson_interval(5, 10);
        assert!(
            (lo - 0.23659).abs() < 1e-4 && (hi - 0.76341).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson_interval(10, 10);
        assert!(
            (lo - 0.72247).abs() < 1e-4 && (hi - 1.0).abs() < 1e-12,
            "{lo} {hi}"
        );
    }

    use crate::rng::{Stream, stream};

    #[test]
    fn trailing_mean_by_hand() {
        let m = trailing_mean(&[1.0, 2.0, 3.0, 4.0, 5.0], 2);
        assert_eq!(m, vec![1.0, 1.5, 2.5, 3.5, 4.5]);
    }

    #[test]
    fn bootstrap_interval_brackets_the_mean_and_shrinks_with_agreement() {
        let mut r = stream(0, Stream::Evaluation);
        let (lo, hi) = bootstrap_ci(&[1.0, 2.0, 3.0, 4.0, 5.0], 2000, &mut r);
        assert!(
            lo < 3.0 && hi > 3.0 && lo >= 1.0 && hi <= 5.0,
            "({lo}, {hi})"
        );
        // For five samples the percentile interval of the mean is about ±1.2 here.
        assert!(hi - lo > 1.5 && hi - lo < 3.5, "({lo}, {hi})");
        let (lo, hi) = bootstrap_ci(&[2.0; 5], 100, &mut r);
        assert_eq!((lo, hi), (2.0, 2.0));
    }
}
