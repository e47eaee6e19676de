//! The elementwise and row-wise loops of the network, each compiled for AVX-512, AVX2+FMA and
//! baseline x86-64 (by `multiversion`, chosen once at run time). They are written so LLVM
//! vectorises them: fixed blocks of [`LANES`] values with explicit accumulators. Rust never
//! contracts `a * b + c` into an FMA, so every version computes bit-identical results.

use multiversion::multiversion;

use super::tanh::tanh;

/// Block width: one AVX-512 register of `f32`, two AVX2 registers.
pub const LANES: usize = 16;

/// `y += alpha * x`.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn axpy(alpha: f32, x: &[f32], y: &mut [f32]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += alpha * x;
    }
}

/// `y += x`.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn add_assign(y: &mut [f32], x: &[f32]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += x;
    }
}

/// Independent accumulators of a dot product: four registers' worth, so the loop is bound by
/// throughput rather than by the latency of one accumulator.
const DOT_ACC: usize = 4 * LANES;

#[inline(always)]
fn dot_inline(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f32; DOT_ACC];
    let blocks = n / DOT_ACC;
    for c in 0..blocks {
        let (x, y) = (
            &a[c * DOT_ACC..(c + 1) * DOT_ACC],
            &b[c * DOT_ACC..(c + 1) * DOT_ACC],
        );
        for l in 0..DOT_ACC {
            acc[l] += x[l] * y[l];
        }
    }
    let mut tail = 0.0;
    for i in blocks * DOT_ACC..n {
        tail += a[i] * b[i];
    }
    // A fixed pairwise reduction, so the result does not depend on the instruction set.
    let mut width = DOT_ACC / 2;
    while width > 0 {
        for l in 0..width {
            acc[l] += acc[l + width];
        }
        width /= 2;
    }
    acc[0] + tail
}

/// `a · b` over the common length.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    dot_inline(a, b)
}

/// `out[o] = bias[o] + w[o] · h` for every output `o` (`w` is `outputs x h.len()`).
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn dense_row(h: &[f32], w: &[f32], bias: &[f32], out: &mut [f32]) {
    let n = h.len();
    for (o, (y, b)) in out.iter_mut().zip(bias).enumerate() {
        *y = b + dot_inline(&w[o * n..(o + 1) * n], h);
    }
}

/// The first layer for one input row: `out[j] = tanh(bias[j] + Σ_k x[k] w_t[k][j])`, where
/// `w_t` is `x.len() x out.len()` (input-major, so each input adds one contiguous row).
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn dense_tanh_row(x: &[f32], w_t: &[f32], bias: &[f32], out: &mut [f32]) {
    let h = out.len();
    // Four blocks of LANES units at a time: each unit's sum and tanh are a long chain of
    // dependent operations, and four independent chains keep the vector units busy where one
    // left them waiting on latency. Every unit's operations and their order are unchanged,
    // so results are bit-identical to one block at a time.
    const WIDE: usize = 4 * LANES;
    let wide = h / WIDE;
    for (c, (out_blk, b_blk)) in out
        .chunks_exact_mut(WIDE)
        .zip(bias.chunks_exact(WIDE))
        .enumerate()
    {
        let mut acc: [f32; WIDE] = b_blk.try_into().expect("WIDE values");
        for (k, &xk) in x.iter().enumerate() {
            let w: &[f32; WIDE] = w_t[k * h + c * WIDE..][..WIDE]
                .try_into()
                .expect("WIDE values");
            for l in 0..WIDE {
                acc[l] += xk * w[l];
            }
        }
        for (o, a) in out_blk.iter_mut().zip(acc) {
            *o = tanh(a);
        }
    }
    let blocks = h / LANES;
    for c in wide * (WIDE / LANES)..blocks {
        let mut acc: [f32; LANES] = bias[c * LANES..][..LANES].try_into().expect("LANES values");
        for (k, &xk) in x.iter().enumerate() {
            let w: &[f32; LANES] = w_t[k * h + c * LANES..][..LANES]
                .try_into()
                .expect("LANES values");
            for l in 0..LANES {
                acc[l] += xk * w[l];
            }
        }
        for (o, a) in out[c * LANES..][..LANES].iter_mut().zip(acc) {
            *o = tanh(a);
        }
    }
    for j in blocks * LANES..h {
        let mut acc = bias[j];
        for (k, &xk) in x.iter().enumerate() {
            acc += xk * w_t[k * h + j];
        }
        out[j] = tanh(acc);
    }
}

/// The backward pass of one row through a one-hot output gradient `g` at output row `w2_row`
/// of `W2`, into the gradients:
/// ```text
/// dW2[a] += g h          dz = g W2[a] ⊙ (1 - h²)
/// db1    += dz           dW1_t[k] += x[k] dz
/// ```
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn backward_row(
    g: f32,
    x: &[f32],
    h: &[f32],
    w2_row: &[f32],
    gw2_row: &mut [f32],
    gb1: &mut [f32],
    gw1_t: &mut [f32],
) {
    let n = h.len();
    let blocks = n / LANES;
    for c in 0..blocks {
        let j = c * LANES;
        let hb: &[f32; LANES] = h[j..j + LANES].try_into().expect("LANES values");
        let wb: &[f32; LANES] = w2_row[j..j + LANES].try_into().expect("LANES values");
        let gw2: &mut [f32; LANES] = (&mut gw2_row[j..j + LANES])
            .try_into()
            .expect("LANES values");
        let gb: &mut [f32; LANES] = (&mut gb1[j..j + LANES]).try_into().expect("LANES values");
        let mut dz = [0.0f32; LANES];
        for l in 0..LANES {
            gw2[l] += g * hb[l];
            dz[l] = g * wb[l] * (1.0 - hb[l] * hb[l]);
            gb[l] += dz[l];
        }
        for (k, &xk) in x.iter().enumerate() {
            let row: &mut [f32; LANES] = (&mut gw1_t[k * n + j..k * n + j + LANES])
                .try_into()
                .expect("LANES values");
            for l in 0..LANES {
                row[l] += xk * dz[l];
            }
        }
    }
    for j in blocks * LANES..n {
        let a = h[j];
        gw2_row[j] += g * a;
        let dz = g * w2_row[j] * (1.0 - a * a);
        gb1[j] += dz;
        for (k, &xk) in x.iter().enumerate() {
            gw1_t[k * n + j] += xk * dz;
        }
    }
}

/// Adam over a parameter vector (PyTorch's formulation, see [`super::adam`]).
#[allow(clippy::too_many_arguments)] // the optimiser's scalars, named
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn adam(
    params: &mut [f32],
    grads: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    beta1: f32,
    beta2: f32,
    step_size: f32,
    bias2_sqrt: f32,
    eps: f32,
) {
    for (((p, &g), m), v) in params
        .iter_mut()
        .zip(grads)
        .zip(m.iter_mut())
        .zip(v.iter_mut())
    {
        *m = beta1 * *m + (1.0 - beta1) * g;
        *v = beta2 * *v + (1.0 - beta2) * g * g;
        *p -= step_size * *m / (v.sqrt() / bias2_sqrt + eps);
    }
}

/// A memory-bandwidth probe with Adam's access pattern (four streams read, three written), so
/// benchmarks can state Adam's floor from a rate measured on the same machine.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn stream_probe(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]) {
    for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *m += g;
        *v += g;
        *p += *m;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_tanh_row_matches_the_definition_with_tails() {
        let (n_in, h) = (3, 37);
        let x = [0.5f32, -1.0, 2.0];
        let w: Vec<f32> = (0..n_in * h)
            .map(|i| ((i * 7) % 11) as f32 / 11.0 - 0.5)
            .collect();
        let b: Vec<f32> = (0..h).map(|j| j as f32 * 0.01).collect();
        let mut out = vec![0.0; h];
        dense_tanh_row(&x, &w, &b, &mut out);
        for j in 0..h {
            let z: f64 = b[j] as f64 + (0..n_in).map(|k| (x[k] * w[k * h + j]) as f64).sum::<f64>();
            assert!((out[j] as f64 - z.tanh()).abs() < 1e-6, "unit {j}");
        }
    }

    #[test]
    fn dot_and_dense_row_match_naive_sums() {
        let a: Vec<f32> = (0..50).map(|i| (i as f32).sin()).collect();
        let b: Vec<f32> = (0..50).map(|i| (i as f32 * 0.3).cos()).collect();
        let want: f64 = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (*x as f64) * (*y as f64))
            .sum();
        assert!((dot(&a, &b) as f64 - want).abs() < 1e-5);
        let mut out = [0.0; 2];
        let w = [a.clone(), b.clone()].concat();
        dense_row(&b, &w, &[1.0, 2.0], &mut out);
        assert!((out[0] as f64 - (1.0 + want)).abs() < 1e-5);
        let bb: f64 = b.iter().map(|x| (*x as f64).powi(2)).sum();
        assert!((out[1] as f64 - (2.0 + bb)).abs() < 1e-4);
        assert!((sum_of_squares(&b) - bb).abs() < 1e-9);
    }
}
