//! Adam (Kingma and Ba), in PyTorch's formulation so results compare with `torch.optim.Adam`:
//! ```text
//! m ← β1 m + (1 - β1) g
//! v ← β2 v + (1 - β2) g²
//! p ← p - (lr / (1 - β1^t)) · m / (sqrt(v) / sqrt(1 - β2^t) + ε)
//! ```

use serde::{Deserialize, Serialize};

use super::buffer::{self, AlignedVec};

/// Adam's hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdamConfig {
    /// Learning rate (2.5e-4 by default).
    pub learning_rate: f64,
    /// `β1`.
    pub beta1: f64,
    /// `β2`.
    pub beta2: f64,
    /// `ε`.
    pub eps: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            learning_rate: 2.5e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Adam's state for one parameter vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    config: AdamConfig,
    m: AlignedVec,
    v: AlignedVec,
    t: u64,
}

impl Adam {
    /// Zero moments for `n` parameters.
    pub fn new(config: AdamConfig, n: usize) -> Self {
        Self {
            config,
            m: buffer::zeros(n),
            v: buffer::zeros(n),
            t: 0,
        }
    }

    /// Changes the step size from the next step on (a learning-rate schedule).
    pub fn set_learning_rate(&mut self, learning_rate: f64) {
        self.config.learning_rate = learning_rate;
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// First and second moments (for checkpoints).
    pub fn moments(&self) -> (&[f32], &[f32]) {
        (&self.m, &self.v)
    }

    /// Restores moments and step count (from a checkpoint).
    pub fn restore(&mut self, m: &[f32], v: &[f32], t: u64) {
        self.m.copy_from_slice(m);
        self.v.copy_from_slice(v);
        self.t = t;
    }

    /// One update of `params` by `grads`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        let s = self.next_step();
        super::kernels::adam(params, grads, &mut self.m, &mut self.v, s);
    }

    /// One update by a gradient that is zero outside the ranges `with_grad` (sorted, disjoint
    /// ranges of parameter indices), which is all of `grads` it reads: the same bits as
    /// [`Adam::step`] with the rest of `grads` zero. A one-hot backward pass leaves most rows
    /// of `W2` without gradient (`nn::GradRows::sparse`), and this skips reading them.
    ///
    /// # Panics
    /// If the ranges are unsorted, overlap or reach past `params`, or β1 or β2 is outside
    /// `[0, 1]`. A panic on a range may leave the step half done.
    pub fn step_sparse(
        &mut self,
        params: &mut [f32],
        grads: &[f32],
        with_grad: impl IntoIterator<Item = std::ops::Range<usize>>,
    ) {
        // A zero gradient's terms `(1 - β) · 0` are +0 only for β <= 1 (and not NaN).
        let c = self.config;
        assert!(
            (0.0..=1.0).contains(&c.beta1) && (0.0..=1.0).contains(&c.beta2),
            "step_sparse needs 0 <= β1, β2 <= 1"
        );
        self.step_ranges(params, grads, with_grad, true);
    }

    /// One lazy update (PyTorch's `SparseAdam`): only the parameters in the ranges
    /// `with_grad` (sorted, disjoint) move, by the step [`Adam::step`] gives them; the others
    /// and their moments stay as they are. The step count advances as for every update, so
    /// the bias corrections are those of the update's number.
    ///
    /// # Panics
    /// If the ranges are unsorted, overlap or reach past `params`.
    pub fn step_lazy(
        &mut self,
        params: &mut [f32],
        grads: &[f32],
        with_grad: impl IntoIterator<Item = std::ops::Range<usize>>,
    ) {
        self.step_ranges(params, grads, with_grad, false);
    }

    /// One step of the parameters in `with_grad` by their gradient and, with `between`, of
    /// the others by a zero one ([`Adam::step_sparse`]); without, the others stay
    /// ([`Adam::step_lazy`]).
    fn step_ranges(
        &mut self,
        params: &mut [f32],
        grads: &[f32],
        with_grad: impl IntoIterator<Item = std::ops::Range<usize>>,
        between: bool,
    ) {
        let n = params.len();
        assert!(
            grads.len() == n && self.m.len() == n,
            "a gradient per parameter"
        );
        let s = self.next_step();
        let (m, v) = (&mut self.m[..], &mut self.v[..]);
        // Parameters `r`, by their gradient or, for `None`, by a zero one.
        let mut update = |r: std::ops::Range<usize>, grad: Option<&[f32]>| {
            let (p, m, v) = (&mut params[r.clone()], &mut m[r.clone()], &mut v[r.clone()]);
            match grad {
                Some(g) => super::kernels::adam(p, &g[r], m, v, s),
                None => super::kernels::adam_no_grad(p, m, v, s),
            }
        };
        let mut at = 0;
        for r in with_grad {
            assert!(
                at <= r.start && r.start <= r.end && r.end <= n,
                "sorted ranges in 0..{n}"
            );
            if between && at < r.start {
                update(at..r.start, None);
            }
            at = r.end;
            update(r, Some(grads));
        }
        if between && at < n {
            update(at..n, None);
        }
    }

    /// Advances the step count and returns this step's scalars.
    fn next_step(&mut self) -> super::kernels::AdamStep {
        self.t += 1;
        let c = self.config;
        let t = self.t as i32;
        let step_size = (c.learning_rate / (1.0 - c.beta1.powi(t))) as f32;
        // `sqrt(v) / sqrt(1 - β2^t)` as a multiplication by the reciprocal, computed once in
        // f64: one division per parameter instead of two.
        let inv_bias2_sqrt = (1.0 / (1.0 - c.beta2.powi(t)).sqrt()) as f32;
        super::kernels::AdamStep {
            beta1: c.beta1 as f32,
            beta2: c.beta2 as f32,
            step_size,
            inv_bias2_sqrt,
            eps: c.eps as f32,
        }
    }
}

/// Scales `grads` so their global L2 norm is at most `max_norm`; returns the norm before.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f64) -> f64 {
    let norm = super::kernels::sum_of_squares(grads).sqrt();
    if norm > max_norm {
        let scale = (max_norm / (norm + 1e-6)) as f32;
        for g in grads.iter_mut() {
            *g *= scale;
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_steps_match_hand_computation() {
        let cfg = AdamConfig {
            learning_rate: 0.1,
            ..AdamConfig::default()
        };
        let mut adam = Adam::new(cfg, 2);
        let mut p = [1.0f32, -2.0];
        // t = 1, g = (0.5, -0.1): m̂ = g, v̂ = g², update = lr · g / (|g| + ε) ≈ lr · sign(g).
        adam.step(&mut p, &[0.5, -0.1]);
        let step1 = |g: f64| 0.1 * g / (g.abs() + 1e-8);
        assert!((p[0] as f64 - (1.0 - step1(0.5))).abs() < 1e-6, "{}", p[0]);
        assert!((p[1] as f64 - (-2.0 - step1(-0.1))).abs() < 1e-6);
        // t = 2, g = (0.2, 0.3). By hand for p[0]:
        // m = 0.9·0.05 + 0.1·0.2 = 0.065 ; v = 0.999·0.00025 + 0.001·0.04 = 0.00028975
        // p -= 0.1/(1-0.81) · 0.065 / (sqrt(0.00028975)/sqrt(1-0.998001) + 1e-8)
        let before = p[0] as f64;
        adam.step(&mut p, &[0.2, 0.3]);
        let m = 0.065f64;
        let v = 0.00028975f64;
        let want = before - 0.1 / (1.0 - 0.81) * m / (v.sqrt() / (1.0f64 - 0.998001).sqrt() + 1e-8);
        assert!((p[0] as f64 - want).abs() < 1e-5, "{} vs {want}", p[0]);
        assert_eq!(adam.steps(), 2);
    }

    #[test]
    fn clipping_bounds_the_norm() {
        let mut g = [3.0f32, 4.0];
        assert!((clip_grad_norm(&mut g, 1.0) - 5.0).abs() < 1e-9);
        let n = (g[0] * g[0] + g[1] * g[1]).sqrt();
        assert!((n - 1.0).abs() < 1e-5);
        let mut small = [0.1f32, 0.1];
        clip_grad_norm(&mut small, 1.0);
        assert_eq!(small, [0.1, 0.1]);
    }

    #[test]
    fn step_sparse_gives_the_bits_of_step_with_zeros_outside_its_ranges() {
        // 203 parameters: ranges that start and end inside 16-value blocks, so the AVX-512
        // blocks and the portable tails both take each kind of range.
        let n = 203;
        let ranges = [0..21, 40..41, 57..130, 200..203];
        let config = AdamConfig {
            learning_rate: 0.01,
            ..AdamConfig::default()
        };
        let (mut a, mut b) = (Adam::new(config, n), Adam::new(config, n));
        let mut p1: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
        // Special values where no gradient comes: -0 moments, an infinite and a NaN weight.
        a.m[41] = -0.0;
        a.v[42] = -0.0;
        (p1[50], p1[131]) = (f32::INFINITY, f32::NAN);
        b.m.copy_from_slice(&a.m);
        b.v.copy_from_slice(&a.v);
        let mut p2 = p1.clone();
        for t in 0..5 {
            // Gradients inside the ranges; stale garbage outside, which must not be read.
            let stale: Vec<f32> = (0..n).map(|i| (i * t) as f32 + 1e6).collect();
            let mut zeroed = vec![0.0f32; n];
            let mut sparse = stale.clone();
            for r in &ranges {
                for i in r.clone() {
                    let g = ((i + 3 * t) as f32 * 0.91).cos() * 10f32.powi(i as i32 % 5 - 2);
                    zeroed[i] = g;
                    sparse[i] = g;
                }
            }
            a.step(&mut p1, &zeroed);
            b.step_sparse(&mut p2, &sparse, ranges.iter().cloned());
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&p1), bits(&p2), "step {t}");
            assert_eq!(bits(&a.m), bits(&b.m), "m, step {t}");
            assert_eq!(bits(&a.v), bits(&b.v), "v, step {t}");
        }
        // The portable kernels agree too (this CPU may take AVX-512's).
        let s = a.next_step();
        let (mut q1, mut q2) = (p1.clone(), p1.clone());
        let (mut m1, mut v1) = (a.m.to_vec(), a.v.to_vec());
        let (mut m2, mut v2) = (m1.clone(), v1.clone());
        super::super::kernels::adam_portable(&mut q1, &vec![0.0; n], &mut m1, &mut v1, s);
        super::super::kernels::adam_no_grad_portable(&mut q2, &mut m2, &mut v2, s);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            (bits(&q1), bits(&m1), bits(&v1)),
            (bits(&q2), bits(&m2), bits(&v2))
        );
    }

    #[test]
    fn step_lazy_moves_only_its_ranges_as_a_dense_step_moves_them() {
        // SparseAdam: inside the ranges, the bits of a dense step by the same gradient (the
        // step count shared); outside, weights and moments untouched.
        let n = 203;
        let ranges = [3..40, 90..91, 150..203];
        let config = AdamConfig {
            learning_rate: 0.01,
            ..AdamConfig::default()
        };
        let (mut dense, mut lazy) = (Adam::new(config, n), Adam::new(config, n));
        let mut p1: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
        let mut p2 = p1.clone();
        let inside = |i: usize| ranges.iter().any(|r| r.contains(&i));
        for t in 0..4 {
            let g: Vec<f32> = (0..n).map(|i| ((i + 5 * t) as f32 * 0.61).cos()).collect();
            let (before, m_before) = (p2.clone(), lazy.m.to_vec());
            dense.step(&mut p1, &g);
            lazy.step_lazy(&mut p2, &g, ranges.iter().cloned());
            for i in 0..n {
                if inside(i) {
                    // Both saw the same gradients at i on every step so far.
                    assert_eq!(p1[i].to_bits(), p2[i].to_bits(), "step {t}, {i}");
                } else {
                    assert_eq!(p2[i].to_bits(), before[i].to_bits(), "step {t}, {i}");
                    assert_eq!(lazy.m[i].to_bits(), m_before[i].to_bits());
                }
            }
        }
        assert_eq!(lazy.steps(), 4);
    }

    #[test]
    #[should_panic(expected = "sorted ranges")]
    fn step_sparse_refuses_overlapping_ranges() {
        let mut a = Adam::new(AdamConfig::default(), 10);
        a.step_sparse(&mut [0.0; 10], &[0.0; 10], [0..5, 3..8]);
    }
}
