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
    let mut rows = Vec::new();
    let mut push = |name: String, t_ns: f64, work: f64, unit: &'static str| {
        rows.push(KernelTime {
            name,
            micros: t_ns / 1e3,
            ns_per_vector: t_ns / work,
            unit,
        })
    };
    let time = |f: &mut dyn FnMut()| median_ns(samples, reps, f);
    let n_joint = n_p * n_i;
    // Rows of W1ᵀ, W2 and the hidden activations start this far apart, as in `Mlp`.
    let stride = MlpShape {
        input: obs_p,
        hidden: h,
        output: n_joint,
    }
    .row_stride();
    let vectors = (b * h / 16) as f64;
    for n_in in [obs_p, obs_i, 1] {
        let x = filled(b * n_in, 1.0);
        let w = filled(n_in * stride, 2.0);
        let bias = filled(h, 3.0);
        let mut out = buffer::zeros(b * stride);
        let t = time(&mut || {
            kernels::dense_tanh_rows(&x, n_in, &w, stride, &bias[..h], &mut out);
            black_box(&out);
        });
        push(
            format!("dense_tanh_rows {b} x ({n_in} -> {h})"),
            t,
            vectors,
            "vector",
        );
    }
    let hid = filled(b * stride, 4.0);
    for outputs in [n_i, n_joint] {
        let w2 = filled(outputs * stride, 5.0);
        let b2 = filled(outputs, 6.0);
        let mut y = vec![0.0f32; b * outputs];
        let fmas = (b * outputs * h / 16) as f64;
        let t = time(&mut || {
            for (hr, yr) in hid.chunks_exact(stride).zip(y.chunks_exact_mut(outputs)) {
                kernels::dense_row(&hr[..h], &w2, stride, &b2, yr);
            }
            black_box(&y);
        });
        push(
            format!("dense_row {b} x ({h} -> {outputs})"),
            t,
            fmas,
            "FMA vector",
        );
        let t = time(&mut || {
            kernels::dense_rows(&hid, h, stride, b, &w2, &b2, &mut y);
            black_box(&y);
        });
        push(
            format!("dense_rows {b} x ({h} -> {outputs})"),
            t,
            fmas,
            "FMA vector",
        );
    }
    let w2 = filled(n_joint * stride, 5.0);
    let b2 = filled(n_joint, 6.0);
    // Column F^I of P's table: outputs n_I u + F^I, as P's target reads them.
    let column = |f: usize| -> Vec<usize> { (0..n_p).map(|u| n_i * u + f % n_i).collect() };
    let picked_fmas = (n_p * h / 16 * b) as f64;
    let mut picked = vec![0.0f32; n_p];
    let t = time(&mut || {
        let mut s = 0.0;
        for i in 0..b {
            let cols = column(i);
            kernels::dense_row_at(
                &hid[i * stride..][..h],
                &w2,
                stride,
                &b2,
                &cols,
                &mut picked,
            );
            s += picked[0];
        }
        black_box(s);
    });
    push(
        format!("dense_row_at {b} x {n_p} of {n_joint} (P's target)"),
        t,
        picked_fmas,
        "FMA vector",
    );
    let (mut p0, mut p1) = (vec![0.0f32; n_p], vec![0.0f32; n_p]);
    let t = time(&mut || {
        let mut s = 0.0;
        for i in 0..b / 2 {
            // Rows paired by equal F^I, as P's target pairs them.
            let cols = column(i);
            let (h0, h1) = (
                &hid[2 * i * stride..][..h],
                &hid[(2 * i + 1) * stride..][..h],
            );
            kernels::dense_row_pair_at(h0, h1, &w2, stride, &b2, &cols, &mut p0, &mut p1);
            s += p0[0] + p1[0];
        }
        black_box(s);
    });
    push(
        format!("dense_row_pair_at {} x 2 x {n_p} of {n_joint}", b / 2),
        t,
        picked_fmas,
        "FMA vector",
    );
    for (n_in, outputs) in [(obs_p, n_joint), (obs_i, n_i)] {
        let x = filled(b * n_in, 7.0);
        let w2 = filled(outputs * stride, 8.0);
        let cols: Vec<usize> = (0..b).map(|i| (i * 7) % outputs).collect();
        let fresh: Vec<bool> = (0..b).map(|i| !cols[..i].contains(&cols[i])).collect();
        let g = filled(b, 9.0);
        let mut gw2 = buffer::zeros(outputs * stride);
        let mut gb1 = buffer::zeros(h);
        let mut gw1 = buffer::zeros(n_in * stride);
        let t = time(&mut || {
            kernels::backward_one_hot(
                &x, n_in, &hid, stride, &cols, &fresh, &g, &w2, &mut gw2, &mut gb1, &mut gw1,
            );
            black_box(&gw1);
        });
        push(
            format!("backward_one_hot {b} x ({n_in}, {outputs})"),
            t,
            vectors,
            "vector",
        );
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
        let mut p = filled(n, 1.0);
        let g = filled(n, 2.0);
        let mut m = buffer::zeros(n);
        let mut v = buffer::zeros(n);
        let t = time(&mut || {
            let s = kernels::AdamStep {
                beta1: 0.9,
                beta2: 0.999,
                step_size: 1e-4,
                inv_bias2_sqrt: 1.0,
                eps: 1e-8,
            };
            kernels::adam(&mut p, &g, &mut m, &mut v, s);
            black_box(&p);
        });
        push(format!("adam {n} parameters"), t, n as f64 / 16.0, "vector");
    }
    rows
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
