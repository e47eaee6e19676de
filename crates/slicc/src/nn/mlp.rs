//! The Q-network of paper Fig. 4: input -> one dense hidden layer with tanh -> linear output.
//!
//! ```text
//! h = tanh(W1 x + b1)        W1: hidden x input
//! y = W2 h + b2              W2: output x hidden
//! ```
//! All four tensors live in one contiguous parameter vector `[W1ᵀ | b1 | W2 | b2]` so that
//! Adam, gradient clipping, the divergence check and target-network copies are single passes.
//! `W2` is stored as PyTorch's `nn.Linear` stores it (`output x hidden`, row-major); `W1` is
//! stored transposed (`input x hidden`), so each input adds one contiguous row to the hidden
//! layer. Saved weights use PyTorch's layout for both (see `safetensors_io`).
//!
//! The DQN loss touches one output per minibatch row (the Q-value of the action taken), so the
//! backward pass takes one output gradient per row ([`Mlp::backward_one_hot`]) instead of a
//! dense `batch x output` matrix, and a forward pass can compute only the outputs it needs
//! ([`Mlp::output_at`]).

use serde::{Deserialize, Serialize};

use super::kernels;
use super::matmul::{Strided, matmul};
use crate::rng::{self, Rng64};

/// How weights start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Init {
    /// Glorot/Xavier uniform weights, zero biases (Keras' `Dense` default).
    #[default]
    Glorot,
    /// PyTorch's `nn.Linear` default: weights and biases `U(-1/sqrt(fan_in), 1/sqrt(fan_in))`.
    Pytorch,
}

/// Layer sizes of a one-hidden-layer network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MlpShape {
    /// Input size (the observation length).
    pub input: usize,
    /// Hidden units (1024 in the paper).
    pub hidden: usize,
    /// Outputs (81 for P and centralized, 9 for I).
    pub output: usize,
}

impl MlpShape {
    /// Total number of parameters.
    pub fn parameter_count(&self) -> usize {
        self.hidden * self.input + self.hidden + self.output * self.hidden + self.output
    }

    fn w1(&self) -> std::ops::Range<usize> {
        0..self.hidden * self.input
    }
    fn b1(&self) -> std::ops::Range<usize> {
        let s = self.hidden * self.input;
        s..s + self.hidden
    }
    fn w2(&self) -> std::ops::Range<usize> {
        let s = self.b1().end;
        s..s + self.output * self.hidden
    }
    fn b2(&self) -> std::ops::Range<usize> {
        let s = self.w2().end;
        s..s + self.output
    }
}

/// A one-hidden-layer tanh network.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    shape: MlpShape,
    params: Vec<f32>,
}

/// The four parameter tensors of an [`Mlp`] (or of its gradient), borrowed from one vector.
pub struct Layers<'a> {
    /// `W1ᵀ`, `input x hidden` (row `k` holds input `k`'s weights into every hidden unit).
    pub w1: &'a [f32],
    /// `b1`, `hidden`.
    pub b1: &'a [f32],
    /// `W2`, `output x hidden`.
    pub w2: &'a [f32],
    /// `b2`, `output`.
    pub b2: &'a [f32],
}

impl Mlp {
    /// A freshly initialised network.
    pub fn new(shape: MlpShape, init: Init, rng: &mut Rng64) -> Self {
        let mut params = vec![0.0f32; shape.parameter_count()];
        let mut fill = |range: std::ops::Range<usize>, bound: f64| {
            for p in &mut params[range] {
                *p = rng::uniform(rng, -bound, bound) as f32;
            }
        };
        let (i, h, o) = (shape.input as f64, shape.hidden as f64, shape.output as f64);
        match init {
            Init::Glorot => {
                fill(shape.w1(), (6.0 / (i + h)).sqrt());
                fill(shape.w2(), (6.0 / (h + o)).sqrt());
            }
            Init::Pytorch => {
                fill(shape.w1(), 1.0 / i.sqrt());
                fill(shape.b1(), 1.0 / i.sqrt());
                fill(shape.w2(), 1.0 / h.sqrt());
                fill(shape.b2(), 1.0 / h.sqrt());
            }
        }
        Self { shape, params }
    }

    /// A network with the given parameters (`[W1 | b1 | W2 | b2]`).
    pub fn from_params(shape: MlpShape, params: Vec<f32>) -> Option<Self> {
        (params.len() == shape.parameter_count()).then_some(Self { shape, params })
    }

    /// Layer sizes.
    pub fn shape(&self) -> MlpShape {
        self.shape
    }

    /// All parameters, `[W1 | b1 | W2 | b2]`.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// All parameters, mutable (for the optimiser).
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// Copies another network's parameters (a target-network sync). Shapes must match.
    pub fn copy_from(&mut self, other: &Mlp) {
        assert_eq!(self.shape, other.shape, "copy_from: shape mismatch");
        self.params.copy_from_slice(&other.params);
    }

    /// The four tensors of a parameter-shaped vector (the parameters or a gradient).
    pub fn layers<'a>(&self, flat: &'a [f32]) -> Layers<'a> {
        let s = self.shape;
        Layers {
            w1: &flat[s.w1()],
            b1: &flat[s.b1()],
            w2: &flat[s.w2()],
            b2: &flat[s.b2()],
        }
    }

    /// `hidden (batch x H) = tanh(x W1^T + b1)` for `x` of `batch x input`.
    pub fn forward_hidden(&self, x: &[f32], batch: usize, hidden: &mut [f32]) {
        let s = self.shape;
        let l = self.layers(&self.params);
        for (x_row, h_row) in x[..batch * s.input]
            .chunks_exact(s.input)
            .zip(hidden[..batch * s.hidden].chunks_exact_mut(s.hidden))
        {
            kernels::dense_tanh_row(x_row, l.w1, l.b1, h_row);
        }
    }

    /// `out (batch x O) = hidden W2^T + b2`: every output, one row at a time by dot
    /// products (no allocation, unlike a GEMM call, and as fast at these sizes).
    pub fn forward_output(&self, hidden: &[f32], batch: usize, out: &mut [f32]) {
        let s = self.shape;
        let l = self.layers(&self.params);
        for (h_row, y_row) in hidden[..batch * s.hidden]
            .chunks_exact(s.hidden)
            .zip(out[..batch * s.output].chunks_exact_mut(s.output))
        {
            kernels::dense_row(h_row, l.w2, l.b2, y_row);
        }
    }

    /// Both layers: `out = W2 tanh(W1 x + b1) + b2`. `hidden` is scratch of `batch x H`.
    pub fn forward(&self, x: &[f32], batch: usize, hidden: &mut [f32], out: &mut [f32]) {
        self.forward_hidden(x, batch, hidden);
        self.forward_output(hidden, batch, out);
    }

    /// One output `j` from one row of hidden activations: `b2[j] + W2[j] · h`.
    #[inline]
    pub fn output_at(&self, hidden_row: &[f32], j: usize) -> f32 {
        let s = self.shape;
        let l = self.layers(&self.params);
        l.b2[j] + kernels::dot(&l.w2[j * s.hidden..(j + 1) * s.hidden], hidden_row)
    }

    /// Backward pass for a loss that depends on one output per row: row `i` has gradient
    /// `grad_out[i]` at output `cols[i]` and zero elsewhere. Writes the parameter gradient into
    /// `grads` (overwriting it). `x` and `hidden` are the inputs and activations of the forward
    /// pass.
    pub fn backward_one_hot(
        &self,
        x: &[f32],
        hidden: &[f32],
        batch: usize,
        cols: &[usize],
        grad_out: &[f32],
        grads: &mut [f32],
    ) {
        let s = self.shape;
        let h = s.hidden;
        let l = self.layers(&self.params);
        let (gw1, rest) = grads.split_at_mut(s.hidden * s.input);
        let (gb1, rest) = rest.split_at_mut(h);
        let (gw2, gb2) = rest.split_at_mut(s.output * h);
        // dW1ᵀ and db1 are written whole; dW2 and db2 are sums over the rows that took each
        // output, from zero.
        gw2.fill(0.0);
        gb2.fill(0.0);
        kernels::backward_one_hot(
            &x[..batch * s.input],
            s.input,
            &hidden[..batch * h],
            &cols[..batch],
            &grad_out[..batch],
            l.w2,
            gw2,
            gb1,
            gw1,
        );
        for (&j, &g) in cols[..batch].iter().zip(&grad_out[..batch]) {
            gb2[j] += g;
        }
    }

    /// Backward pass for a dense output gradient `grad_out` (`batch x O`). Same contract as
    /// [`Mlp::backward_one_hot`]; used to check it and for losses over every output.
    pub fn backward_dense(
        &self,
        x: &[f32],
        hidden: &[f32],
        batch: usize,
        grad_out: &[f32],
        dz: &mut [f32],
        grads: &mut [f32],
    ) {
        let s = self.shape;
        let (h, o) = (s.hidden, s.output);
        let l = self.layers(&self.params);
        let (gw1_b1, gw2_b2) = grads.split_at_mut(s.w2().start);
        let (gw2, gb2) = gw2_b2.split_at_mut(o * h);
        let grad_out = &grad_out[..batch * o];
        // dW2 = dY^T H
        matmul(
            gw2,
            false,
            Strided::transposed(grad_out, o),
            Strided::rows(&hidden[..batch * h], h),
            o,
            h,
            batch,
        );
        gb2.fill(0.0);
        for row in grad_out.chunks_exact(o) {
            kernels::add_assign(gb2, row);
        }
        // dH = dY W2, then dz = dH ⊙ (1 - h²)
        let dz = &mut dz[..batch * h];
        matmul(
            dz,
            false,
            Strided::rows(grad_out, o),
            Strided::rows(l.w2, h),
            batch,
            h,
            o,
        );
        for (d, &a) in dz.iter_mut().zip(&hidden[..batch * h]) {
            *d *= 1.0 - a * a;
        }
        self.backward_first_layer(x, batch, dz, gw1_b1);
    }

    /// `dW1ᵀ = xᵀ dz`, `db1 = Σ_i dz_i`, into `g` = `[dW1ᵀ | db1]`.
    fn backward_first_layer(&self, x: &[f32], batch: usize, dz: &[f32], g: &mut [f32]) {
        let s = self.shape;
        let (gw1, gb1) = g.split_at_mut(s.hidden * s.input);
        let dz = &dz[..batch * s.hidden];
        matmul(
            gw1,
            false,
            Strided::transposed(&x[..batch * s.input], s.input),
            Strided::rows(dz, s.hidden),
            s.input,
            s.hidden,
            batch,
        );
        gb1.fill(0.0);
        for row in dz.chunks_exact(s.hidden) {
            kernels::add_assign(gb1, row);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Stream, stream};

    fn tiny() -> (Mlp, Vec<f32>, usize) {
        net_of(3, 5, 4)
    }

    /// A network of the given sizes and a batch of 6 inputs.
    fn net_of(input: usize, hidden: usize, output: usize) -> (Mlp, Vec<f32>, usize) {
        let shape = MlpShape {
            input,
            hidden,
            output,
        };
        let mut r = stream(3, Stream::NetworkInit);
        let net = Mlp::new(shape, Init::Pytorch, &mut r);
        let batch = 6;
        let x: Vec<f32> = (0..batch * input)
            .map(|i| (i as f32 * 0.7).sin() * 2.0)
            .collect();
        (net, x, batch)
    }

    /// Shapes that reach every path of the batched backward kernel: one pass of three inputs
    /// over a partial block only; two passes (4 + 4, P's shape) over whole 16-unit blocks; three
    /// passes (4 + 4 + 1) over whole blocks and a tail.
    const BACKWARD_SHAPES: [(usize, usize, usize); 3] = [(3, 5, 4), (8, 32, 81), (9, 37, 5)];

    /// `L = Σ_i c_i · y_i[cols_i]` in f64, the loss whose gradient is one-hot with `c_i`.
    fn loss(net: &Mlp, x: &[f32], batch: usize, cols: &[usize], c: &[f32]) -> f64 {
        let s = net.shape();
        let mut h = vec![0.0; batch * s.hidden];
        let mut y = vec![0.0; batch * s.output];
        net.forward(x, batch, &mut h, &mut y);
        (0..batch)
            .map(|i| c[i] as f64 * y[i * s.output + cols[i]] as f64)
            .sum()
    }

    #[test]
    fn output_at_matches_the_full_forward() {
        let (net, x, batch) = tiny();
        let s = net.shape();
        let mut h = vec![0.0; batch * s.hidden];
        let mut y = vec![0.0; batch * s.output];
        net.forward(&x, batch, &mut h, &mut y);
        for i in 0..batch {
            for j in 0..s.output {
                let a = net.output_at(&h[i * s.hidden..(i + 1) * s.hidden], j);
                assert!((a - y[i * s.output + j]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn backward_matches_central_finite_differences() {
        for (input, hidden, output) in BACKWARD_SHAPES {
            finite_differences_agree(input, hidden, output);
        }
    }

    fn finite_differences_agree(input: usize, hidden: usize, output: usize) {
        let (net, x, batch) = net_of(input, hidden, output);
        let s = net.shape();
        let cols = [0, 3, 1, 1, 2, 0];
        let c = [0.5, -1.0, 2.0, 0.3, -0.7, 1.1];
        let mut h = vec![0.0; batch * s.hidden];
        let mut y = vec![0.0; batch * s.output];
        net.forward(&x, batch, &mut h, &mut y);
        // Garbage in the buffer: the backward pass must overwrite every element.
        let mut g = vec![f32::NAN; s.parameter_count()];
        net.backward_one_hot(&x, &h, batch, &cols, &c, &mut g);
        let eps = 1e-2f32;
        let mut checked = 0;
        for (k, &analytic) in g.iter().enumerate() {
            let mut plus = net.clone();
            plus.params_mut()[k] += eps;
            let mut minus = net.clone();
            minus.params_mut()[k] -= eps;
            let fd = (loss(&plus, &x, batch, &cols, &c) - loss(&minus, &x, batch, &cols, &c))
                / (2.0 * eps as f64);
            let tol = 2e-3 * (1.0 + fd.abs());
            assert!(
                (analytic as f64 - fd).abs() < tol,
                "{input}-{hidden}-{output}, param {k}: analytic {analytic} vs numeric {fd}"
            );
            checked += 1;
        }
        assert_eq!(checked, s.parameter_count()); // both layers, weights and biases
    }

    #[test]
    fn one_hot_backward_equals_dense_backward() {
        for (input, hidden, output) in BACKWARD_SHAPES {
            one_hot_equals_dense(input, hidden, output);
        }
    }

    fn one_hot_equals_dense(input: usize, hidden: usize, output: usize) {
        let (net, x, batch) = net_of(input, hidden, output);
        let s = net.shape();
        let cols = [2, 2, 0, 3, 1, 2];
        let c = [0.1, -0.4, 0.9, 1.5, -2.0, 0.25];
        let mut h = vec![0.0; batch * s.hidden];
        let mut y = vec![0.0; batch * s.output];
        net.forward(&x, batch, &mut h, &mut y);
        let mut dense = vec![0.0f32; batch * s.output];
        for i in 0..batch {
            dense[i * s.output + cols[i]] = c[i];
        }
        let mut dz = vec![0.0; batch * s.hidden];
        let mut g1 = vec![7.0; s.parameter_count()];
        let mut g2 = vec![7.0; s.parameter_count()];
        net.backward_one_hot(&x, &h, batch, &cols, &c, &mut g1);
        net.backward_dense(&x, &h, batch, &dense, &mut dz, &mut g2);
        for (k, (a, b)) in g1.iter().zip(&g2).enumerate() {
            assert!(
                (a - b).abs() < 1e-5,
                "{input}-{hidden}-{output}, param {k}: {a} vs {b}"
            );
        }
    }

    #[test]
    fn glorot_init_has_zero_biases_and_bounded_weights() {
        let shape = MlpShape {
            input: 8,
            hidden: 64,
            output: 81,
        };
        let mut r = stream(1, Stream::NetworkInit);
        let net = Mlp::new(shape, Init::Glorot, &mut r);
        let l = net.layers(net.params());
        assert!(l.b1.iter().chain(l.b2).all(|&b| b == 0.0));
        let bound = (6.0f32 / 72.0).sqrt();
        assert!(l.w1.iter().all(|w| w.abs() <= bound));
        assert!(l.w1.iter().any(|w| w.abs() > bound * 0.9));
    }
}
