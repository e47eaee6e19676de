//! Times each network kernel at the training loop's sizes (batch 64, hidden 1024), in ns per
//! call and per 16-wide vector of work, with hot caches (the training loop runs them colder):
//! where `docs/performance.md` looks for what bounds each kernel.
//!
//! Buffers are laid out as the networks lay them out: cache-line aligned, rows
//! `MlpShape::row_stride` apart.
//!
//! `cargo run --release -p slicc --example kernel_times`

use std::hint::black_box;
use std::time::Instant;

use slicc::nn::buffer::{self, AlignedVec};
use slicc::nn::{MlpShape, kernels};

fn median_ns(mut f: impl FnMut()) -> f64 {
    for _ in 0..50 {
        f();
    }
    let mut samples: Vec<f64> = (0..41)
        .map(|_| {
            let reps = 200;
            let t = Instant::now();
            for _ in 0..reps {
                f();
            }
            t.elapsed().as_secs_f64() * 1e9 / reps as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// `n` values, cache-line aligned as the networks store them.
fn filled(n: usize, seed: f32) -> AlignedVec {
    let mut v = buffer::zeros(n);
    for (i, x) in v.iter_mut().enumerate() {
        *x = ((i as f32 + seed) * 0.618).sin() * 0.5;
    }
    v
}

fn main() {
    let (b, h) = (64usize, 1024usize);
    // Rows of W1ᵀ, W2 and the hidden activations start this far apart, as in `Mlp`.
    let stride = MlpShape {
        input: 8,
        hidden: h,
        output: 81,
    }
    .row_stride();
    let vectors = (b * h / 16) as f64;
    for n_in in [8usize, 4, 1] {
        let x = filled(b * n_in, 1.0);
        let w = filled(n_in * stride, 2.0);
        let bias = filled(h, 3.0);
        let mut out = buffer::zeros(b * stride);
        let t = median_ns(|| {
            kernels::dense_tanh_rows(&x, n_in, &w, stride, &bias[..h], &mut out);
            black_box(&out);
        });
        println!(
            "dense_tanh_rows 64 x ({n_in} -> 1024): {:8.1} us  {:5.2} ns/vector",
            t / 1e3,
            t / vectors
        );
    }
    let hid = filled(b * stride, 4.0);
    for outputs in [9usize, 81] {
        let w2 = filled(outputs * stride, 5.0);
        let b2 = filled(outputs, 6.0);
        let mut y = vec![0.0f32; b * outputs];
        let t = median_ns(|| {
            for (hr, yr) in hid.chunks_exact(stride).zip(y.chunks_exact_mut(outputs)) {
                kernels::dense_row(&hr[..h], &w2, stride, &b2, yr);
            }
            black_box(&y);
        });
        let fmas = (b * outputs * h / 16) as f64;
        println!(
            "dense_row 64 x (1024 -> {outputs}):      {:8.1} us  {:5.2} ns/FMA vector",
            t / 1e3,
            t / fmas
        );
        let t = median_ns(|| {
            kernels::dense_rows(&hid, h, stride, b, &w2, &b2, &mut y);
            black_box(&y);
        });
        println!(
            "dense_rows 64 x (1024 -> {outputs}):     {:8.1} us  {:5.2} ns/FMA vector",
            t / 1e3,
            t / fmas
        );
    }
    let w2 = filled(81 * stride, 5.0);
    let b2 = filled(81, 6.0);
    let mut picked = [0.0f32; 9];
    let t = median_ns(|| {
        let mut s = 0.0;
        for i in 0..b {
            // Column F^I of the 9x9 table: outputs 9u + F^I, as P's target reads them.
            let cols: [usize; 9] = std::array::from_fn(|u| 9 * u + i % 9);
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
    println!(
        "dense_row_at 64 x 9 of 81 (P's target): {:6.1} us  {:5.2} ns/FMA vector",
        t / 1e3,
        t / (576.0 * 64.0)
    );
    let (mut p0, mut p1) = ([0.0f32; 9], [0.0f32; 9]);
    let t = median_ns(|| {
        let mut s = 0.0;
        for i in 0..b / 2 {
            // Rows paired by equal F^I, as P's target pairs them.
            let cols: [usize; 9] = std::array::from_fn(|u| 9 * u + i % 9);
            let (h0, h1) = (
                &hid[2 * i * stride..][..h],
                &hid[(2 * i + 1) * stride..][..h],
            );
            kernels::dense_row_pair_at(h0, h1, &w2, stride, &b2, &cols, &mut p0, &mut p1);
            s += p0[0] + p1[0];
        }
        black_box(s);
    });
    println!(
        "dense_row_pair_at 32 x 2 x 9 of 81:    {:6.1} us  {:5.2} ns/FMA vector",
        t / 1e3,
        t / (576.0 * 64.0)
    );
    for (n_in, outputs) in [(8usize, 81usize), (4, 9)] {
        let x = filled(b * n_in, 7.0);
        let w2 = filled(outputs * stride, 8.0);
        let cols: Vec<usize> = (0..b).map(|i| (i * 7) % outputs).collect();
        let fresh: Vec<bool> = (0..b).map(|i| !cols[..i].contains(&cols[i])).collect();
        let g = filled(b, 9.0);
        let mut gw2 = buffer::zeros(outputs * stride);
        let mut gb1 = buffer::zeros(h);
        let mut gw1 = buffer::zeros(n_in * stride);
        let t = median_ns(|| {
            kernels::backward_one_hot(
                &x, n_in, &hid, stride, &cols, &fresh, &g, &w2, &mut gw2, &mut gb1, &mut gw1,
            );
            black_box(&gw1);
        });
        println!(
            "backward_one_hot 64 x ({n_in}, {outputs}):  {:8.1} us  {:5.2} ns/vector",
            t / 1e3,
            t / vectors
        );
    }
    // Adam runs over the stored parameters, pads included: P's 93 681, I's 14 569.
    let stored = |input, output| {
        MlpShape {
            input,
            hidden: h,
            output,
        }
        .storage_len()
    };
    for n in [stored(8, 81), stored(4, 9), 1024] {
        let mut p = filled(n, 1.0);
        let g = filled(n, 2.0);
        let mut m = buffer::zeros(n);
        let mut v = buffer::zeros(n);
        let t = median_ns(|| {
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
        println!(
            "adam {n:6} parameters:          {:8.1} us  {:5.2} ns/vector",
            t / 1e3,
            t / (n as f64 / 16.0)
        );
    }
}
