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
//! layer. Every row of `W1ᵀ` and `W2`, and `b1`, is padded with zeros to
//! [`MlpShape::row_stride`] values in a cache-line-aligned vector, so consecutive rows fall in
//! different L1 sets and no vector load straddles two cache lines; the pads are never read as weights, stay zero under
//! Adam, and change no result. Saved weights use PyTorch's layout for both, without pads (see
//! `safetensors_io`).
//!
//! The DQN loss touches one output per minibatch row (the Q-value of the action taken), so the
//! backward pass takes one output gradient per row (`Mlp::backward_one_hot`) instead of a
//! dense `batch x output` matrix, and a forward pass can compute only the outputs it needs
//! (`Mlp::output_at`).

use serde::{Deserialize, Serialize};

use super::buffer::{self, AlignedVec};
use super::kernels;
#[cfg(test)]
use super::matmul::{Strided, matmul};

/// How weights start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Init {
    /// Glorot/Xavier uniform weights, zero biases (Keras' `Dense` default).
    Glorot,
    /// PyTorch's `nn.Linear` default: weights and biases `U(-1/sqrt(fan_in), 1/sqrt(fan_in))`.
    /// The default: larger first-layer weights and random biases, so the small inputs (a speed
    /// step is 0.02 m/s) move the hidden units (docs/learning.md).
    #[default]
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
    /// Number of parameters (the pads of the storage layout not counted).
    pub fn parameter_count(&self) -> usize {
        self.hidden * self.input + self.hidden + self.output * self.hidden + self.output
    }

    /// Distance in values between the starts of consecutive rows of `hidden` values: of
    /// `W1ᵀ`, of `W2` and of a batch of hidden activations. `hidden` rounded up to whole
    /// 64-byte cache lines, and to an odd number of them. With 1024 units a row would be 4 KiB
    /// and every row's `j`-th value would fall in the same L1 set (so the backward pass, which
    /// reads up to 81 rows of `W2` and `dW2` at once, missed L1 on nearly every access) and
    /// alias a store 4 KiB away; with 1040 consecutive rows go to different sets.
    pub fn row_stride(&self) -> usize {
        let lines = self.hidden.div_ceil(buffer::LINE_VALUES);
        (lines | 1) * buffer::LINE_VALUES
    }

    /// Length of the stored parameter vector: `[W1ᵀ | b1 | W2 | b2]` with every row of `W1ᵀ`
    /// and `W2`, and `b1`, padded to [`MlpShape::row_stride`] with zeros.
    pub fn storage_len(&self) -> usize {
        (self.input + 1 + self.output) * self.row_stride() + self.output
    }

    /// Length of a buffer of hidden activations for `batch` rows.
    pub fn hidden_len(&self, batch: usize) -> usize {
        batch * self.row_stride()
    }

    fn w1(&self) -> std::ops::Range<usize> {
        0..self.input * self.row_stride()
    }
    fn b1(&self) -> std::ops::Range<usize> {
        let s = self.w1().end;
        s..s + self.hidden
    }
    fn w2(&self) -> std::ops::Range<usize> {
        let s = self.w1().end + self.row_stride();
        s..s + self.output * self.row_stride()
    }
    fn b2(&self) -> std::ops::Range<usize> {
        let s = self.w2().end;
        s..s + self.output
    }

    /// The stored ranges, ascending, of the parameters a one-hot backward pass gives a
    /// gradient when it writes the rows `w2_rows` (ascending) of `dW2`: `W1ᵀ` and `b1`, those
    /// rows (adjacent ones merged), and `b2` (pads included: their gradient is zero).
    pub fn ranges_with_gradient<'a>(
        &self,
        w2_rows: &'a [usize],
    ) -> impl Iterator<Item = std::ops::Range<usize>> + use<'a> {
        let (stride, w2, end) = (self.row_stride(), self.w2(), self.storage_len());
        let row = move |r: usize| w2.start + r * stride..w2.start + (r + 1) * stride;
        let mut rows = w2_rows.iter().map(move |&r| row(r)).peekable();
        let merged = std::iter::from_fn(move || {
            let mut r = rows.next()?;
            while let Some(next) = rows.next_if(|n| n.start == r.end) {
                r.end = next.end;
            }
            Some(r)
        });
        std::iter::once(0..w2.start)
            .chain(merged)
            .chain(std::iter::once(w2.end..end))
    }

    /// The stored ranges of the parameters in their logical order `[W1ᵀ | b1 | W2 | b2]`:
    /// the rows of `W1ᵀ`, `b1`, the rows of `W2`, then `b2` (the pads between them left out).
    fn segments(&self) -> impl Iterator<Item = std::ops::Range<usize>> + use<> {
        let (stride, hidden, output) = (self.row_stride(), self.hidden, self.output);
        let b2 = self.b2();
        (0..self.input + 1 + output)
            .map(move |r| r * stride..r * stride + hidden)
            .chain(std::iter::once(b2))
    }

    /// The four tensors of a vector in the logical layout `[W1ᵀ | b1 | W2 | b2]` (rows of
    /// `hidden` values, no pads), as files and the GEMM reference use it.
    pub fn logical_layers<'a>(&self, logical: &'a [f32]) -> Layers<'a> {
        let (w1, rest) = logical.split_at(self.input * self.hidden);
        let (b1, rest) = rest.split_at(self.hidden);
        let (w2, b2) = rest.split_at(self.output * self.hidden);
        Layers { w1, b1, w2, b2 }
    }

    /// The logical parameters of a vector in the storage layout.
    pub fn gather(&self, stored: &[f32]) -> Vec<f32> {
        self.segments()
            .flat_map(|r| stored[r].iter().copied())
            .collect()
    }

    /// Writes `logical` (`[W1ᵀ | b1 | W2 | b2]`) into the storage layout, leaving the pads
    /// as they are; `false` (and nothing written) if the lengths are not this shape's.
    pub fn scatter(&self, logical: &[f32], stored: &mut [f32]) -> bool {
        if logical.len() != self.parameter_count() || stored.len() != self.storage_len() {
            return false;
        }
        let mut rest = logical;
        for r in self.segments() {
            let (head, tail) = rest.split_at(r.len());
            stored[r].copy_from_slice(head);
            rest = tail;
        }
        true
    }
}

/// Which rows of `dW2` a reused gradient buffer holds values in
/// (`Mlp::backward_one_hot_reusing`), and which minibatch rows write rather than add;
/// preallocated, so keeping it up to date never allocates after the first call.
#[derive(Debug, Clone)]
pub struct GradRows {
    /// The rows of `dW2` the last call wrote, ascending.
    rows: Vec<usize>,
    /// Scratch: the outputs this call's minibatch takes (all false between calls).
    taken: Vec<bool>,
    /// Per minibatch row: the first to take its output.
    fresh: Vec<bool>,
    /// Whether the rows of `dW2` this call does not write are zero afterwards (a dense
    /// gradient), or left as they were ([`GradRows::sparse`]).
    dense: bool,
}

impl GradRows {
    /// None yet, for a network with `outputs` outputs: the gradient stays dense, every row of
    /// `dW2` the minibatch does not take is zero.
    pub fn new(outputs: usize) -> Self {
        Self {
            // The last call's rows and this one's, at most `outputs` each, while renewing.
            rows: Vec::with_capacity(2 * outputs),
            taken: vec![false; outputs],
            fresh: Vec::new(),
            dense: true,
        }
    }

    /// As [`GradRows::new`], but the rows of `dW2` a call does not write keep stale values
    /// (nothing zeroes them): the gradient is only valid on the rows [`GradRows::written`]
    /// lists and the parameters outside `W2`, as `MlpShape::ranges_with_gradient` gives them
    /// to [`crate::Adam::step_sparse`]. Saves zeroing rows and reading them back.
    pub fn sparse(outputs: usize) -> Self {
        Self {
            dense: false,
            ..Self::new(outputs)
        }
    }

    /// The rows of `dW2` the last call wrote, ascending.
    pub fn written(&self) -> &[usize] {
        &self.rows
    }

    /// Records this call's outputs `cols` and which minibatch row writes each first; zeroes
    /// (if dense) the rows of `gw2` (`stride` apart) the last call wrote and this one will
    /// not (the others the backward pass overwrites).
    fn renew(&mut self, gw2: &mut [f32], stride: usize, cols: &[usize]) {
        let old = self.rows.len();
        self.fresh.clear();
        for &a in cols {
            let first = !self.taken[a];
            self.fresh.push(first);
            if first {
                self.taken[a] = true;
                self.rows.push(a);
            }
        }
        if self.dense {
            for &r in &self.rows[..old] {
                if !self.taken[r] {
                    gw2[r * stride..(r + 1) * stride].fill(0.0);
                }
            }
        }
        self.rows.drain(..old);
        self.rows.sort_unstable();
        for &r in &self.rows {
            self.taken[r] = false;
        }
    }
}

/// A one-hidden-layer tanh network.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    shape: MlpShape,
    params: AlignedVec,
    /// A fixed factor per input (`learn.scale_inputs`), part of the network: it computes
    /// `W2 tanh(W1 (s ⊙ x) + b1) + b2` of the raw observation `x`. Not learned.
    input_scale: Option<Box<[f32]>>,
}

/// The four parameter tensors of an [`Mlp`] (or of its gradient), borrowed from one vector in
/// the storage layout: the rows of `w1` and `w2` start [`MlpShape::row_stride`] values apart.
pub struct Layers<'a> {
    /// `W1ᵀ`, `input` rows of `hidden` (row `k` holds input `k`'s weights into every hidden
    /// unit).
    pub w1: &'a [f32],
    /// `b1`, `hidden`.
    pub b1: &'a [f32],
    /// `W2`, `output` rows of `hidden`.
    pub w2: &'a [f32],
    /// `b2`, `output`.
    pub b2: &'a [f32],
}

impl Mlp {
    /// A freshly initialised network.
    pub fn new(shape: MlpShape, init: Init, rng: &mut (impl rand::Rng + ?Sized)) -> Self {
        let mut params = buffer::zeros(shape.storage_len());
        let stride = shape.row_stride();
        // Values are drawn row by row in the logical order, so the pads change no draw.
        let mut fill = |rows: std::ops::Range<usize>, len: usize, bound: f64| {
            for r in rows {
                for p in &mut params[r * stride..r * stride + len] {
                    *p = crate::uniform(rng, -bound, bound) as f32;
                }
            }
        };
        let (i, h, o) = (shape.input as f64, shape.hidden as f64, shape.output as f64);
        let (w1_rows, b1_row) = (0..shape.input, shape.input..shape.input + 1);
        let w2_rows = shape.input + 1..shape.input + 1 + shape.output;
        // b2 starts where a row after W2's would.
        let b2_row = w2_rows.end..w2_rows.end + 1;
        match init {
            Init::Glorot => {
                fill(w1_rows, shape.hidden, (6.0 / (i + h)).sqrt());
                fill(w2_rows, shape.hidden, (6.0 / (h + o)).sqrt());
            }
            Init::Pytorch => {
                fill(w1_rows, shape.hidden, 1.0 / i.sqrt());
                fill(b1_row, shape.hidden, 1.0 / i.sqrt());
                fill(w2_rows, shape.hidden, 1.0 / h.sqrt());
                fill(b2_row, shape.output, 1.0 / h.sqrt());
            }
        }
        Self {
            shape,
            params,
            input_scale: None,
        }
    }

    /// A network with the given parameters, in the logical layout `[W1ᵀ | b1 | W2 | b2]`
    /// ([`MlpShape::parameter_count`] values); `None` if the length differs.
    pub fn from_params(shape: MlpShape, params: &[f32]) -> Option<Self> {
        let mut stored = buffer::zeros(shape.storage_len());
        shape.scatter(params, &mut stored).then_some(Self {
            shape,
            params: stored,
            input_scale: None,
        })
    }

    /// Gives the network a fixed factor per input (or none). Panics unless there is one
    /// factor per input, each finite and non-zero.
    pub fn set_input_scale(&mut self, scale: Option<&[f32]>) {
        if let Some(s) = scale {
            assert!(
                s.len() == self.shape.input && s.iter().all(|v| v.is_finite() && *v != 0.0),
                "an input scale needs {} finite non-zero factors, got {s:?}",
                self.shape.input
            );
        }
        self.input_scale = scale.map(Into::into);
    }

    /// The fixed factor per input, if the network has one.
    pub fn input_scale(&self) -> Option<&[f32]> {
        self.input_scale.as_deref()
    }

    /// The network's actual inputs for raw observations `x` (rows of `input` values): `x`
    /// itself without an input scale, else `s ⊙ x` written into `scratch` (grown if needed).
    /// Every forward and backward pass of a caller that holds raw observations goes through
    /// this.
    pub fn scaled_inputs<'a>(&self, x: &'a [f32], scratch: &'a mut Vec<f32>) -> &'a [f32] {
        let Some(scale) = &self.input_scale else {
            return x;
        };
        if scratch.len() < x.len() {
            scratch.resize(x.len(), 0.0);
        }
        let out = &mut scratch[..x.len()];
        for (row_out, row) in out
            .chunks_exact_mut(scale.len())
            .zip(x.chunks_exact(scale.len()))
        {
            for ((o, &v), &s) in row_out.iter_mut().zip(row).zip(scale.iter()) {
                *o = v * s;
            }
        }
        out
    }

    /// Layer sizes.
    pub fn shape(&self) -> MlpShape {
        self.shape
    }

    /// All parameters in the storage layout (rows padded with zeros, see
    /// [`MlpShape::storage_len`]): what the optimiser, clipping and target copies run over.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// All parameters in the storage layout, mutable (for the optimiser).
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// The parameters in the logical layout `[W1ᵀ | b1 | W2 | b2]`, without pads.
    pub fn logical_params(&self) -> Vec<f32> {
        self.shape.gather(&self.params)
    }

    /// Copies another network's parameters and input scale (a target-network sync). Shapes
    /// must match.
    pub fn copy_from(&mut self, other: &Mlp) {
        assert_eq!(self.shape, other.shape, "copy_from: shape mismatch");
        self.params.copy_from_slice(&other.params);
        if self.input_scale != other.input_scale {
            self.input_scale.clone_from(&other.input_scale);
        }
    }

    /// Moves every parameter a fraction `rate` of the way to `other`'s: `θ ← θ + rate (θ' − θ)`
    /// (a running average of `other`'s iterates). Pads stay zero. Shapes must match.
    pub fn average_towards(&mut self, other: &Mlp, rate: f32) {
        assert_eq!(self.shape, other.shape, "average_towards: shape mismatch");
        super::kernels::lerp_towards(&mut self.params, &other.params, rate);
    }

    /// The four tensors of a vector in the storage layout (the parameters or a gradient).
    pub fn layers<'a>(&self, flat: &'a [f32]) -> Layers<'a> {
        let s = self.shape;
        Layers {
            w1: &flat[s.w1()],
            b1: &flat[s.b1()],
            w2: &flat[s.w2()],
            b2: &flat[s.b2()],
        }
    }

    /// Row `i` of a buffer of hidden activations.
    pub fn hidden_row<'a>(&self, hidden: &'a [f32], i: usize) -> &'a [f32] {
        let start = i * self.shape.row_stride();
        &hidden[start..start + self.shape.hidden]
    }

    /// `hidden = tanh(x W1^T + b1)` for `x` of `batch x input`, one row of `hidden` per row
    /// of `x` (`hidden` holds [`MlpShape::hidden_len`] values). `x` is the network's input:
    /// raw observations go through [`Mlp::scaled_inputs`] first.
    pub fn forward_hidden(&self, x: &[f32], batch: usize, hidden: &mut [f32]) {
        let s = self.shape;
        let l = self.layers(&self.params);
        kernels::dense_tanh_rows(
            &x[..batch * s.input],
            s.input,
            l.w1,
            s.row_stride(),
            l.b1,
            &mut hidden[..s.hidden_len(batch)],
        );
    }

    /// `out (batch x O) = hidden W2^T + b2`: every output, by dot products two rows and three
    /// outputs at a time (`kernels::dense_rows`; no allocation, unlike a GEMM call, and as fast
    /// at these sizes).
    pub fn forward_output(&self, hidden: &[f32], batch: usize, out: &mut [f32]) {
        let s = self.shape;
        let l = self.layers(&self.params);
        kernels::dense_rows(
            hidden,
            s.hidden,
            s.row_stride(),
            batch,
            l.w2,
            l.b2,
            &mut out[..batch * s.output],
        );
    }

    /// Both layers: `out = W2 tanh(W1 x + b1) + b2`. `hidden` is scratch of
    /// [`MlpShape::hidden_len`] values.
    pub fn forward(&self, x: &[f32], batch: usize, hidden: &mut [f32], out: &mut [f32]) {
        self.forward_hidden(x, batch, hidden);
        self.forward_output(hidden, batch, out);
    }

    /// The outputs `cols[k]` only, from one row of hidden activations, into `out[k]`: each
    /// the same value as `Mlp::output_at`, four sharing each load of the row.
    pub fn outputs_at(&self, hidden_row: &[f32], cols: &[usize], out: &mut [f32]) {
        let s = self.shape;
        debug_assert_eq!(hidden_row.len(), s.hidden, "one row of hidden activations");
        let l = self.layers(&self.params);
        kernels::dense_row_at(hidden_row, l.w2, s.row_stride(), l.b2, cols, out);
    }

    /// [`Mlp::outputs_at`] for two rows of hidden activations that need the same outputs,
    /// into `out0` and `out1`: the same values, with each block of `W2` loaded once for both.
    pub fn outputs_at_pair(
        &self,
        rows: [&[f32]; 2],
        cols: &[usize],
        out0: &mut [f32],
        out1: &mut [f32],
    ) {
        let s = self.shape;
        debug_assert!(
            rows.iter().all(|r| r.len() == s.hidden),
            "rows of hidden activations"
        );
        let l = self.layers(&self.params);
        kernels::dense_row_pair_at(
            rows[0],
            rows[1],
            l.w2,
            s.row_stride(),
            l.b2,
            cols,
            out0,
            out1,
        );
    }

    /// One output `j` from one row of hidden activations: `b2[j] + W2[j] · h`.
    #[inline]
    pub fn output_at(&self, hidden_row: &[f32], j: usize) -> f32 {
        let s = self.shape;
        let l = self.layers(&self.params);
        debug_assert_eq!(hidden_row.len(), s.hidden, "one row of hidden activations");
        let start = j * s.row_stride();
        l.b2[j] + kernels::dot(&l.w2[start..start + s.hidden], hidden_row)
    }

    /// Backward pass for a loss that depends on one output per row: row `i` has gradient
    /// `grad_out[i]` at output `cols[i]` and zero elsewhere. Writes the parameter gradient into
    /// `grads` (storage layout, overwritten, pads zero). `x` and `hidden` are the inputs and
    /// activations of the forward pass. Allocates its bookkeeping; the training loop uses
    /// `Mlp::backward_one_hot_reusing`.
    #[cfg(test)]
    pub fn backward_one_hot(
        &self,
        x: &[f32],
        hidden: &[f32],
        batch: usize,
        cols: &[usize],
        grad_out: &[f32],
        grads: &mut [f32],
    ) {
        // A fresh GradRows knows of no earlier rows, so all of dW2 starts from zero here.
        grads.fill(0.0);
        let mut rows = GradRows::new(self.shape.output);
        self.backward_one_hot_reusing(x, hidden, batch, cols, grad_out, grads, &mut rows);
    }

    /// `Mlp::backward_one_hot` into a gradient buffer used step after step: the first
    /// minibatch row to take each output writes its row of `dW2` (the others add), and only the
    /// rows `rows` says the previous call wrote and this one does not are zeroed, not all of
    /// `dW2`; `rows` then holds this call's. The same gradient. Start from a buffer of zeros
    /// and an empty [`GradRows`], and let nothing else write `dW2`'s other rows (scaling is
    /// fine). The DQN loss reaches only the actions in the minibatch: P's update zeroed all 81
    /// rows (332 KB) every step, and then added into them. With [`GradRows::sparse`] nothing
    /// is zeroed, and only the rows [`GradRows::written`] lists hold this call's gradient.
    #[allow(clippy::too_many_arguments)] // the forward pass's tensors, the result, its rows
    pub fn backward_one_hot_reusing(
        &self,
        x: &[f32],
        hidden: &[f32],
        batch: usize,
        cols: &[usize],
        grad_out: &[f32],
        grads: &mut [f32],
        rows: &mut GradRows,
    ) {
        let s = self.shape;
        let (h, stride) = (s.hidden, s.row_stride());
        let l = self.layers(&self.params);
        let (gw1, rest) = grads.split_at_mut(s.w1().end);
        let (gb1, rest) = rest.split_at_mut(stride);
        let (gw2, gb2) = rest.split_at_mut(s.output * stride);
        // dW1ᵀ and db1 are written whole (and their pads zeroed here); dW2's rows as above,
        // and db2 is a sum over the rows that took each output, from zero.
        for row in gw1.chunks_exact_mut(stride) {
            row[h..].fill(0.0);
        }
        gb1[h..].fill(0.0);
        rows.renew(gw2, stride, &cols[..batch]);
        gb2.fill(0.0);
        kernels::backward_one_hot(
            &x[..batch * s.input],
            s.input,
            &hidden[..s.hidden_len(batch)],
            stride,
            &cols[..batch],
            &rows.fresh,
            &grad_out[..batch],
            l.w2,
            gw2,
            &mut gb1[..h],
            gw1,
        );
        for (&j, &g) in cols[..batch].iter().zip(&grad_out[..batch]) {
            gb2[j] += g;
        }
    }

    /// Backward pass for a dense output gradient `grad_out` (`batch x O`), by GEMM in the
    /// logical layout. Same contract as `Mlp::backward_one_hot`; the reference that checks
    /// it. Allocates its temporaries.
    #[cfg(test)]
    pub fn backward_dense(
        &self,
        x: &[f32],
        hidden: &[f32],
        batch: usize,
        grad_out: &[f32],
        grads: &mut [f32],
    ) {
        let s = self.shape;
        let (h, o) = (s.hidden, s.output);
        let logical = self.logical_params();
        let w2 = s.logical_layers(&logical).w2;
        let hidden: Vec<f32> = (0..batch)
            .flat_map(|i| self.hidden_row(hidden, i).iter().copied())
            .collect();
        let mut g = vec![0.0f32; s.parameter_count()];
        let (g_w1_b1, g_w2_b2) = g.split_at_mut(h * s.input + h);
        let (gw2, gb2) = g_w2_b2.split_at_mut(o * h);
        let grad_out = &grad_out[..batch * o];
        // dW2 = dY^T H
        matmul(
            gw2,
            false,
            Strided::transposed(grad_out, o),
            Strided::rows(&hidden, h),
            o,
            h,
            batch,
        );
        for row in grad_out.chunks_exact(o) {
            kernels::add_assign(gb2, row);
        }
        // dH = dY W2, then dz = dH ⊙ (1 - h²)
        let mut dz = vec![0.0f32; batch * h];
        matmul(
            &mut dz,
            false,
            Strided::rows(grad_out, o),
            Strided::rows(w2, h),
            batch,
            h,
            o,
        );
        for (d, &a) in dz.iter_mut().zip(&hidden) {
            *d *= 1.0 - a * a;
        }
        // dW1ᵀ = xᵀ dz, db1 = Σ_i dz_i
        let (gw1, gb1) = g_w1_b1.split_at_mut(h * s.input);
        matmul(
            gw1,
            false,
            Strided::transposed(&x[..batch * s.input], s.input),
            Strided::rows(&dz, h),
            s.input,
            h,
            batch,
        );
        for row in dz.chunks_exact(h) {
            kernels::add_assign(gb1, row);
        }
        grads[..s.storage_len()].fill(0.0);
        let written = s.scatter(&g, &mut grads[..s.storage_len()]);
        assert!(
            written,
            "backward_dense: a gradient of this shape's parameter count"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_stream as stream;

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
        let mut r = stream(3);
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
        let mut h = vec![0.0; s.hidden_len(batch)];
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
        let mut h = vec![0.0; s.hidden_len(batch)];
        let mut y = vec![0.0; batch * s.output];
        net.forward(&x, batch, &mut h, &mut y);
        for i in 0..batch {
            for j in 0..s.output {
                let a = net.output_at(net.hidden_row(&h, i), j);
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
        let mut h = vec![0.0; s.hidden_len(batch)];
        let mut y = vec![0.0; batch * s.output];
        net.forward(&x, batch, &mut h, &mut y);
        // Garbage in the buffer: the backward pass must overwrite every element, the pads too
        // (their numeric gradient is zero).
        let mut g = vec![f32::NAN; s.storage_len()];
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
        assert_eq!(checked, s.storage_len()); // both layers, weights, biases and pads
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
        let mut h = vec![0.0; s.hidden_len(batch)];
        let mut y = vec![0.0; batch * s.output];
        net.forward(&x, batch, &mut h, &mut y);
        let mut dense = vec![0.0f32; batch * s.output];
        for i in 0..batch {
            dense[i * s.output + cols[i]] = c[i];
        }
        let mut g1 = vec![7.0; s.storage_len()];
        let mut g2 = vec![7.0; s.storage_len()];
        net.backward_one_hot(&x, &h, batch, &cols, &c, &mut g1);
        net.backward_dense(&x, &h, batch, &dense, &mut g2);
        for (k, (a, b)) in g1.iter().zip(&g2).enumerate() {
            assert!(
                (a - b).abs() < 1e-5,
                "{input}-{hidden}-{output}, param {k}: {a} vs {b}"
            );
        }
    }

    #[test]
    fn a_reused_gradient_buffer_gets_the_same_gradient_as_a_fresh_one() {
        for (input, hidden, output) in BACKWARD_SHAPES {
            let (net, x, batch) = net_of(input, hidden, output);
            let s = net.shape();
            let mut h = vec![0.0; s.hidden_len(batch)];
            let mut y = vec![0.0; batch * s.output];
            net.forward(&x, batch, &mut h, &mut y);
            let mut reused = vec![0.0; s.storage_len()];
            let mut rows = GradRows::new(s.output);
            // Different actions each step, so rows written before must be cleared.
            for step in 0..5 {
                let cols: Vec<usize> = (0..batch).map(|i| (i * (step + 1)) % s.output).collect();
                let c: Vec<f32> = (0..batch)
                    .map(|i| ((i + step) as f32 * 0.7).cos())
                    .collect();
                let mut fresh = vec![f32::NAN; s.storage_len()];
                net.backward_one_hot(&x, &h, batch, &cols, &c, &mut fresh);
                net.backward_one_hot_reusing(&x, &h, batch, &cols, &c, &mut reused, &mut rows);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&reused),
                    bits(&fresh),
                    "{input}-{hidden}-{output}, step {step}"
                );
                // Scaling (gradient clipping) keeps the untouched rows zero.
                reused.iter_mut().for_each(|g| *g *= 0.5);
            }
        }
    }

    #[test]
    fn a_sparse_gradient_with_step_sparse_updates_like_a_dense_one() {
        use crate::{Adam, AdamConfig};
        for (input, hidden, output) in BACKWARD_SHAPES {
            let (net, x, batch) = net_of(input, hidden, output);
            let s = net.shape();
            let (mut dense_net, mut sparse_net) = (net.clone(), net);
            let mut h = vec![0.0; s.hidden_len(batch)];
            let mut y = vec![0.0; batch * s.output];
            let mut dense = (vec![0.0; s.storage_len()], GradRows::new(s.output));
            let mut sparse = (vec![0.0; s.storage_len()], GradRows::sparse(s.output));
            let config = AdamConfig {
                learning_rate: 0.01,
                ..AdamConfig::default()
            };
            let mut adam_d = Adam::new(config, s.storage_len());
            let mut adam_s = adam_d.clone();
            // Different actions each step (some rows taken once, then never), so stale rows
            // in the sparse buffer would show if they were read.
            for step in 0..6 {
                let cols: Vec<usize> = (0..batch)
                    .map(|i| (i * (step % 3 + 1) + step) % s.output)
                    .collect();
                let c: Vec<f32> = (0..batch)
                    .map(|i| ((i + step) as f32 * 0.7).cos())
                    .collect();
                dense_net.forward(&x, batch, &mut h, &mut y);
                dense_net.backward_one_hot_reusing(
                    &x,
                    &h,
                    batch,
                    &cols,
                    &c,
                    &mut dense.0,
                    &mut dense.1,
                );
                adam_d.step(dense_net.params_mut(), &dense.0);
                sparse_net.forward(&x, batch, &mut h, &mut y);
                sparse_net.backward_one_hot_reusing(
                    &x,
                    &h,
                    batch,
                    &cols,
                    &c,
                    &mut sparse.0,
                    &mut sparse.1,
                );
                let mut written = sparse.1.written().to_vec();
                written.dedup();
                assert!(written.is_sorted() && written.len() == sparse.1.written().len());
                let ranges = s.ranges_with_gradient(sparse.1.written());
                adam_s.step_sparse(sparse_net.params_mut(), &sparse.0, ranges);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(sparse_net.params_mut()),
                    bits(dense_net.params_mut()),
                    "{input}-{hidden}-{output}, step {step}"
                );
            }
        }
    }

    #[test]
    fn ranges_with_gradient_cover_w1_b1_the_written_rows_and_b2() {
        let s = MlpShape {
            input: 2,
            hidden: 5,
            output: 6,
        };
        let stride = s.row_stride();
        let w2 = 3 * stride;
        let ranges: Vec<_> = s.ranges_with_gradient(&[0, 2, 3, 5]).collect();
        assert_eq!(
            ranges,
            [
                0..w2,
                w2..w2 + stride,
                w2 + 2 * stride..w2 + 4 * stride,
                w2 + 5 * stride..w2 + 6 * stride,
                w2 + 6 * stride..s.storage_len(),
            ]
        );
    }

    #[test]
    fn storage_layout_pads_rows_to_an_odd_number_of_cache_lines() {
        for (hidden, stride) in [(1024, 1040), (37, 48), (32, 48), (5, 16), (16, 16)] {
            let shape = MlpShape {
                input: 3,
                hidden,
                output: 4,
            };
            assert_eq!(shape.row_stride(), stride, "{hidden} units");
            assert_eq!(shape.storage_len(), 8 * stride + 4);
        }
        let (net, _, _) = net_of(3, 37, 4);
        let s = net.shape();
        let logical = net.logical_params();
        assert_eq!(logical.len(), s.parameter_count());
        let back = Mlp::from_params(s, &logical).expect("same shape");
        assert_eq!(back, net);
        // Eight rows of 48 (three of W1ᵀ, b1, four of W2), then b2: 11 pad values per row.
        let pads: Vec<f32> = (0..8)
            .flat_map(|r| net.params()[r * 48 + 37..(r + 1) * 48].to_vec())
            .collect();
        assert_eq!(pads, vec![0.0; 8 * 11]);
        assert!(Mlp::from_params(s, &logical[1..]).is_none());
        // Logical order: W1ᵀ row 1 starts at 37, W2 row 0 right after b1.
        assert_eq!(logical[37], net.params()[48]);
        assert_eq!(logical[4 * 37], net.params()[4 * 48]);
    }

    #[test]
    fn glorot_init_has_zero_biases_and_bounded_weights() {
        let shape = MlpShape {
            input: 8,
            hidden: 64,
            output: 81,
        };
        let mut r = stream(1);
        let net = Mlp::new(shape, Init::Glorot, &mut r);
        let l = net.layers(net.params());
        assert!(l.b1.iter().chain(l.b2).all(|&b| b == 0.0));
        let bound = (6.0f32 / 72.0).sqrt();
        assert!(l.w1.iter().all(|w| w.abs() <= bound));
        assert!(l.w1.iter().any(|w| w.abs() > bound * 0.9));
    }
}
