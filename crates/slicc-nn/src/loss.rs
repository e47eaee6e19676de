//! The TD losses. The paper minimises the squared error `(ℓ - Q)²` (Algorithm 1, line 12);
//! Huber is the common DQN alternative (config `loss = "huber"`).

use serde::{Deserialize, Serialize};

/// Which loss to minimise, averaged over the minibatch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LossKind {
    /// `mean (ℓ - Q)²`: the paper's choice.
    Mse,
    /// `mean huber_δ(ℓ - Q)`: quadratic within `δ`, linear beyond (PyTorch `smooth_l1` with
    /// `beta = δ`, times `δ`, i.e. `HuberLoss(delta)`). The default: it bounds each row's
    /// gradient, which the larger default learning rate needs (docs/learning.md).
    #[default]
    Huber,
}

/// Writes `dL/dQ_i` into `grad` for predictions `q` and targets `target`; returns the loss.
pub fn loss_and_grad(
    kind: LossKind,
    delta: f32,
    q: &[f32],
    target: &[f32],
    grad: &mut [f32],
) -> f32 {
    let n = q.len() as f32;
    let mut total = 0.0f64;
    for ((g, &q), &t) in grad.iter_mut().zip(q).zip(target) {
        let d = q - t;
        match kind {
            LossKind::Mse => {
                total += (d as f64) * (d as f64);
                *g = 2.0 * d / n;
            }
            LossKind::Huber => {
                if d.abs() <= delta {
                    total += 0.5 * (d as f64) * (d as f64);
                    *g = d / n;
                } else {
                    total += (delta * (d.abs() - 0.5 * delta)) as f64;
                    *g = delta * d.signum() / n;
                }
            }
        }
    }
    (total / n as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mse_and_huber_by_hand() {
        let q = [1.0, 3.0];
        let t = [0.5, 0.0];
        let mut g = [0.0; 2];
        let l = loss_and_grad(LossKind::Mse, 1.0, &q, &t, &mut g);
        assert!((l - (0.25 + 9.0) / 2.0).abs() < 1e-6);
        assert_eq!(g, [0.5, 3.0]);
        let l = loss_and_grad(LossKind::Huber, 1.0, &q, &t, &mut g);
        assert!((l - (0.125 + 2.5) / 2.0).abs() < 1e-6);
        assert_eq!(g, [0.25, 0.5]);
    }
}
