//! Each network kernel timed alone at the training loop's sizes (the default minibatch and
//! hidden width), in µs per call and ns per 16-wide vector of work, with hot caches (the
//! training loop runs them colder): where docs/performance.md looks for what bounds each
//! kernel. `slicc bench --kernels` prints them.
//!
//! Buffers are laid out as the networks lay them out: cache-line aligned, rows
//! `MlpShape::row_stride` apart.

use std::hint::black_box;
use std::time::Instant;

use crate::nn::buffer::{self, AlignedVec};
use crate::nn::{MlpShape, kernels};

/// One kernel's time.
#[derive(Debug, Clone, PartialEq)]
pub struct KernelTime {
    /// The kernel and its shape (`"dense_rows 64 x (1024 -> 81)"`).
    pub name: String,
    /// Median microseconds per call.
    pub micros: f64,
    /// Nanoseconds per 16-wide vector of its work.
    pub ns_per_vector: f64,
    /// What a vector of work is (`"vector"`, `"FMA vector"`).
    pub unit: &'static str,
}

/// Median nanoseconds per call of `f`, after a warm-up, over `samples` samples of `reps`
/// calls.
fn median_ns(samples: usize, reps: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..reps.min(50) {
        f();
    }
    let mut out: Vec<f64> = (0..samples.max(1))
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                f();
            }
            t.elapsed().as_secs_f64() * 1e9 / reps as f64
        })
        .collect();
    out.sort_by(f64::total_cmp);
    out[out.len() / 2]
}

/// `n` values, cache-line aligned as the networks store them.
fn filled(n: usize, seed: f32) -> AlignedVec {
    let mut v = buffer::zeros(n);
    for (i, x) in v.iter_mut().enumerate() {
        *x = ((i as f32 + seed) * 0.618).sin() * 0.5;
    }
    v
}

/// Times every kernel of the networks for a minibatch of `b` and a hidden width of `h`, at
/// the task's shapes (P: `obs_p` inputs, `n_p * n_i` outputs; I: `obs_i` inputs, `n_i`
/// outputs), each the median of `samples` samples of `reps` calls (41 and 200 are what
/// docs/performance.md quotes).
pub fn time_kernels(
    b: usize,
    h: usize,
    (obs_p, obs_i): (usize, usize),
    (n_p, n_i): (usize, usize),
    samples: usize,
    reps: usize,
) -> Vec<KernelTime> {
    let n_joint = n_p * n_i;
    let mut timer = Timer {
        b,
        h,
        // Rows of W1ᵀ, W2 and the hidden activations start this far apart, as in `Mlp`.
        stride: MlpShape {
            input: obs_p,
            hidden: h,
            output: n_joint,
        }
        .row_stride(),
        samples,
        reps,
        rows: Vec::new(),
    };
    for n_in in [obs_p, obs_i, 1] {
        timer.first_layer(n_in);
    }
    let hid = filled(b * timer.stride, 4.0);
    for outputs in [n_i, n_joint] {
        timer.output_layer(&hid, outputs);
    }
    timer.picked_outputs(&hid, n_p, n_i);
    for (n_in, outputs) in [(obs_p, n_joint), (obs_i, n_i)] {
        timer.backward(&hid, n_in, outputs);
    }
    // Adam runs over the stored parameters, pads included.
    let stored = |input, output| {
        MlpShape {
            input,
            hidden: h,
            output,
        }
        .storage_len()
    };
    for n in [stored(obs_p, n_joint), stored(obs_i, n_i), 1024] {
        timer.adam(n);
    }
    timer.rows
}

/// The shapes being timed, and the times so far.
struct Timer {
    b: usize,
    h: usize,
    stride: usize,
    samples: usize,
    reps: usize,
    rows: Vec<KernelTime>,
}

impl Timer {
    /// Times `f` and records it as `name`, `work` vectors of `unit`.
    fn time(&mut self, name: String, work: f64, unit: &'static str, f: impl FnMut()) {
        let t_ns = median_ns(self.samples, self.reps, f);
        self.rows.push(KernelTime {
            name,
            micros: t_ns / 1e3,
            ns_per_vector: t_ns / work,
            unit,
        });
    }

    /// Vectors of hidden units in a minibatch: the work of the first layer and the backward
    /// pass.
    fn hidden_vectors(&self) -> f64 {
        (self.b * self.h / 16) as f64
    }

    /// The first layer with its tanh, for `n_in` inputs.
    fn first_layer(&mut self, n_in: usize) {
        let (b, h, stride) = (self.b, self.h, self.stride);
        let x = filled(b * n_in, 1.0);
        let w = filled(n_in * stride, 2.0);
        let bias = filled(h, 3.0);
        let mut out = buffer::zeros(b * stride);
        let work = self.hidden_vectors();
        self.time(
            format!("dense_tanh_rows {b} x ({n_in} -> {h})"),
            work,
            "vector",
            || {
                kernels::dense_tanh_rows(&x, n_in, &w, stride, &bias[..h], &mut out);
                black_box(&out);
            },
        );
    }

    /// The output layer for `outputs` outputs, a row at a time and a minibatch at once.
    fn output_layer(&mut self, hid: &[f32], outputs: usize) {
        let (b, h, stride) = (self.b, self.h, self.stride);
        let w2 = filled(outputs * stride, 5.0);
        let b2 = filled(outputs, 6.0);
        let mut y = vec![0.0f32; b * outputs];
        let fmas = (b * outputs * h / 16) as f64;
        self.time(
            format!("dense_row {b} x ({h} -> {outputs})"),
            fmas,
            "FMA vector",
            || {
                for (hr, yr) in hid.chunks_exact(stride).zip(y.chunks_exact_mut(outputs)) {
                    kernels::dense_row(&hr[..h], &w2, stride, &b2, yr);
                }
                black_box(&y);
            },
        );
        self.time(
            format!("dense_rows {b} x ({h} -> {outputs})"),
            fmas,
            "FMA vector",
            || {
                kernels::dense_rows(hid, h, stride, b, &w2, &b2, &mut y);
                black_box(&y);
            },
        );
    }

    /// Column F^I of P's table (outputs `n_I u + F^I`), as P's target reads it: a row at a
    /// time, and two rows of equal F^I at a time.
    fn picked_outputs(&mut self, hid: &[f32], n_p: usize, n_i: usize) {
        let (b, h, stride) = (self.b, self.h, self.stride);
        let n_joint = n_p * n_i;
        let w2 = filled(n_joint * stride, 5.0);
        let b2 = filled(n_joint, 6.0);
        let column = |f: usize| -> Vec<usize> { (0..n_p).map(|u| n_i * u + f % n_i).collect() };
        let fmas = (n_p * h / 16 * b) as f64;
        let mut picked = vec![0.0f32; n_p];
        self.time(
            format!("dense_row_at {b} x {n_p} of {n_joint} (P's target)"),
            fmas,
            "FMA vector",
            || {
                let mut s = 0.0;
                for i in 0..b {
                    let row = &hid[i * stride..][..h];
                    kernels::dense_row_at(row, &w2, stride, &b2, &column(i), &mut picked);
                    s += picked[0];
                }
                black_box(s);
            },
        );
        let (mut p0, mut p1) = (vec![0.0f32; n_p], vec![0.0f32; n_p]);
        self.time(
            format!("dense_row_pair_at {} x 2 x {n_p} of {n_joint}", b / 2),
            fmas,
            "FMA vector",
            || {
                let mut s = 0.0;
                for i in 0..b / 2 {
                    let (h0, h1) = (
                        &hid[2 * i * stride..][..h],
                        &hid[(2 * i + 1) * stride..][..h],
                    );
                    let cols = column(i);
                    kernels::dense_row_pair_at(h0, h1, &w2, stride, &b2, &cols, &mut p0, &mut p1);
                    s += p0[0] + p1[0];
                }
                black_box(s);
            },
        );
    }

    /// The backward pass of a one-hot output gradient, `n_in` inputs and `outputs` outputs.
    fn backward(&mut self, hid: &[f32], n_in: usize, outputs: usize) {
        let (b, h, stride) = (self.b, self.h, self.stride);
        let x = filled(b * n_in, 7.0);
        let w2 = filled(outputs * stride, 8.0);
        let cols: Vec<usize> = (0..b).map(|i| (i * 7) % outputs).collect();
        let fresh: Vec<bool> = (0..b).map(|i| !cols[..i].contains(&cols[i])).collect();
        let g = filled(b, 9.0);
        let mut gw2 = buffer::zeros(outputs * stride);
        let mut gb1 = buffer::zeros(h);
        let mut gw1 = buffer::zeros(n_in * stride);
        let work = self.hidden_vectors();
        self.time(
            format!("backward_one_hot {b} x ({n_in}, {outputs})"),
            work,
            "vector",
            || {
                kernels::backward_one_hot(
                    &x, n_in, hid, stride, &cols, &fresh, &g, &w2, &mut gw2, &mut gb1, &mut gw1,
                );
                black_box(&gw1);
            },
        );
    }

    /// One Adam step over `n` parameters.
    fn adam(&mut self, n: usize) {
        let mut p = filled(n, 1.0);
        let g = filled(n, 2.0);
        let mut m = buffer::zeros(n);
        let mut v = buffer::zeros(n);
        let step = kernels::AdamStep {
            beta1: 0.9,
            beta2: 0.999,
            step_size: 1e-4,
            inv_bias2_sqrt: 1.0,
            eps: 1e-8,
        };
        self.time(
            format!("adam {n} parameters"),
            n as f64 / 16.0,
            "vector",
            || {
                kernels::adam(&mut p, &g, &mut m, &mut v, step);
                black_box(&p);
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kernel_is_timed_at_the_shapes_given() {
        let rows = time_kernels(4, 16, (8, 4), (9, 9), 1, 1);
        assert_eq!(rows.len(), 14);
        assert_eq!(rows[0].name, "dense_tanh_rows 4 x (8 -> 16)");
        assert_eq!(rows[6].name, "dense_rows 4 x (16 -> 81)");
        assert_eq!(rows[7].name, "dense_row_at 4 x 9 of 81 (P's target)");
        assert!(
            rows.iter()
                .all(|r| r.micros >= 0.0 && r.ns_per_vector.is_finite())
        );
    }
}
