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
        self.t += 1;
        let c = self.config;
        let t = self.t as i32;
        let step_size = (c.learning_rate / (1.0 - c.beta1.powi(t))) as f32;
        // `sqrt(v) / sqrt(1 - β2^t)` as a multiplication by the reciprocal, computed once in
        // f64: one division per parameter instead of two.
        let inv_bias2_sqrt = (1.0 / (1.0 - c.beta2.powi(t)).sqrt()) as f32;
        let s = super::kernels::AdamStep {
            beta1: c.beta1 as f32,
            beta2: c.beta2 as f32,
            step_size,
            inv_bias2_sqrt,
            eps: c.eps as f32,
        };
        super::kernels::adam(params, grads, &mut self.m, &mut self.v, s);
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
}
