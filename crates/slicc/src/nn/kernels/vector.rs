//! Elementwise loops over parameter-sized vectors, vectorised by the compiler.

use multiversion::multiversion;

/// `y += x` (the dense reference backward pass the tests check the kernels against).
#[cfg(test)]
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn add_assign(y: &mut [f32], x: &[f32]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += x;
    }
}

/// `y += rate * (x - y)`: a running average's step towards `x` (the policy average of
/// `learn.policy_average`). A subtraction, a product and a sum, never fused, so every
/// instruction set gives the same bits.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn lerp_towards(y: &mut [f32], x: &[f32], rate: f32) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += rate * (x - *y);
    }
}

/// `Σ g²` in f64, for the gradient norm.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn sum_of_squares(g: &[f32]) -> f64 {
    let mut acc = [0.0f64; 8];
    let blocks = g.len() / 8;
    for c in 0..blocks {
        for l in 0..8 {
            let x = g[c * 8 + l] as f64;
            acc[l] += x * x;
        }
    }
    let mut total: f64 = acc.iter().sum();
    for &x in &g[blocks * 8..] {
        total += (x as f64) * (x as f64);
    }
    total
}
