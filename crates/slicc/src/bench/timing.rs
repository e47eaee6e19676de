//! Median timing of a closure, and the two machine rates the floors are made of.

use std::hint::black_box;
use std::time::Instant;

use crate::nn::kernels::stream_probe;
use crate::nn::matmul::{Strided, matmul};

/// Median seconds per call of `f`, over `samples` samples of enough calls to last ~20 ms.
pub fn time(samples: usize, f: impl FnMut()) -> f64 {
    median_by(sample_times(samples, f), |&t| t)
}

/// The fastest of `samples` samples (seconds per call), as [`time`] takes them: what the
/// machine can do, for the floor's rates. A slow spell of a shared or virtual machine
/// lowers a median rate, and so the floor, for every ratio of the run; the fastest sample
/// is what the machine did when nothing else held it.
pub fn time_fastest(samples: usize, f: impl FnMut()) -> f64 {
    sample_times(samples, f)
        .into_iter()
        .fold(f64::INFINITY, f64::min)
}

/// Seconds per call of `f` in each of `samples` samples of enough calls to last ~20 ms.
fn sample_times(samples: usize, mut f: impl FnMut()) -> Vec<f64> {
    let start = Instant::now();
    let mut calls = 0u64;
    while start.elapsed().as_secs_f64() < 0.02 {
        f();
        calls += 1;
    }
    let per = calls.max(1);
    (0..samples.max(1))
        .map(|_| {
            let t = Instant::now();
            for _ in 0..per {
                f();
            }
            t.elapsed().as_secs_f64() / per as f64
        })
        .collect()
}

/// The middle element by `key` (for an even count, the upper of the two middle ones). Panics
/// on an empty list.
pub fn median_by<T: Copy>(mut items: Vec<T>, key: impl Fn(&T) -> f64) -> T {
    items.sort_by(|a, b| key(a).total_cmp(&key(b)));
    items[items.len() / 2]
}

/// This machine's compute and memory rates, one thread, measured now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    /// Floating-point operations per second of a single-threaded GEMM of
    /// [`Rates::GEMM_SHAPE`], its fastest sample.
    pub flops: f64,
    /// Bytes per second of Adam's memory traffic (four reads and three writes of `f32` per
    /// parameter) over arrays of the probed parameter count, its fastest sample.
    pub bytes_per_s: f64,
}

impl Rates {
    /// `(m, n, k)` of the GEMM probe: a minibatch of 64 through a 1024-wide layer, the paper's
    /// hidden width.
    pub const GEMM_SHAPE: (usize, usize, usize) = (64, 1024, 1024);

    /// Measures both rates, the bandwidth over arrays of `params` values.
    pub fn measure(samples: usize, params: usize) -> Self {
        let (m, n, k) = Self::GEMM_SHAPE;
        let a = vec![0.5f32; m * k];
        let b = vec![0.25f32; k * n];
        let mut c = vec![0.0f32; m * n];
        let t = time_fastest(samples, || {
            let (a, b) = (Strided::rows(&a, k), Strided::rows(&b, n));
            matmul(&mut c, false, a, b, m, n, k);
            black_box(&c);
        });
        let flops = 2.0 * (m * n * k) as f64 / t;
        let mut p = vec![1.0f32; params];
        let g = vec![0.1f32; params];
        let mut mm = vec![0.0f32; params];
        let mut v = vec![0.0f32; params];
        let t = time_fastest(samples, || {
            stream_probe(&mut p, &g, &mut mm, &mut v);
            black_box((&p, &mm, &v));
        });
        Self {
            flops,
            bytes_per_s: Self::adam_bytes(params) as f64 / t,
        }
    }

    /// The floor of a part: `macs` multiply-adds at the GEMM rate plus Adam's pass over
    /// `adam_params` parameters at the streaming rate.
    pub fn floor(&self, macs: usize, adam_params: usize) -> f64 {
        2.0 * macs as f64 / self.flops + Self::adam_bytes(adam_params) as f64 / self.bytes_per_s
    }

    fn adam_bytes(params: usize) -> usize {
        7 * 4 * params
    }
}
