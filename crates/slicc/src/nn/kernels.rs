//! The elementwise and row-wise loops of the network, each compiled for AVX-512, AVX2+FMA and
//! baseline x86-64 (by `multiversion`, chosen once at run time). They are written so LLVM
//! vectorises them: fixed blocks of [`LANES`] values with explicit accumulators. The hottest
//! (the first layer, the backward pass, reductions; Adam in `fma_sqrt`) also have AVX-512
//! versions in intrinsics, the same operations in the same order, tested for the same bits.
//!
//! Multiply-adds are written as `mul_add`, a fused multiply-add with one rounding: one
//! instruction on AVX2+FMA and AVX-512. Rust never contracts a separate `a * b + c` into one,
//! and every reduction has a fixed order, so the AVX2 and AVX-512 versions compute bit-identical
//! results. On a CPU without FMA the baseline version calls the C library's `fmaf` per element
//! (correctly rounded in glibc and musl, so the same bits on Linux; not in every Windows C
//! runtime), which does not vectorise: expect such machines to train several times slower.

use multiversion::multiversion;

use super::tanh::tanh;

/// Block width: one AVX-512 register of `f32`, two AVX2 registers.
pub const LANES: usize = 16;

/// The AVX2 and AVX-512 versions of [`reduce`].
#[cfg(target_arch = "x86_64")]
mod tree_x86 {
    use std::arch::x86_64::*;

    use super::DOT_ACC;

    /// Lanes `l += l + 4`, `+ 2`, `+ 1` of eight, then the tail.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn finish8(y: __m256, tail: f32) -> f32 {
        let x = _mm_add_ps(_mm256_castps256_ps128(y), _mm256_extractf128_ps::<1>(y));
        let x = _mm_add_ps(x, _mm_movehl_ps(x, x));
        let x = _mm_add_ss(x, _mm_movehdup_ps(x));
        _mm_cvtss_f32(x) + tail
    }

    /// [`super::reduce`] in 512-bit registers.
    ///
    /// # Safety
    /// The CPU must have AVX-512F.
    #[inline]
    #[target_feature(enable = "avx512f,avx2")]
    pub unsafe fn reduce_avx512(acc: &[f32; DOT_ACC], tail: f32) -> f32 {
        let p = acc.as_ptr();
        // SAFETY: the four 16-value loads are within the 64 values of `acc`.
        let (q0, q1, q2, q3) = unsafe {
            (
                _mm512_loadu_ps(p),
                _mm512_loadu_ps(p.add(16)),
                _mm512_loadu_ps(p.add(32)),
                _mm512_loadu_ps(p.add(48)),
            )
        };
        // l += l + 32 (lanes 0..16 and 16..32), then l += l + 16.
        let z = _mm512_add_ps(_mm512_add_ps(q0, q2), _mm512_add_ps(q1, q3));
        // l += l + 8.
        let lo = _mm512_castps512_ps256(z);
        let hi = _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(z)));
        finish8(_mm256_add_ps(lo, hi), tail)
    }

    /// [`super::reduce`] in 256-bit registers.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub unsafe fn reduce_avx2(acc: &[f32; DOT_ACC], tail: f32) -> f32 {
        let p = acc.as_ptr();
        // SAFETY: the eight 8-value loads are within the 64 values of `acc`.
        let y: [__m256; 8] = std::array::from_fn(|k| unsafe { _mm256_loadu_ps(p.add(8 * k)) });
        // l += l + 32: lanes 8k..8k+8 with 8k+32..; then l += l + 16; then l += l + 8.
        let a = [0, 1, 2, 3].map(|k| _mm256_add_ps(y[k], y[k + 4]));
        let b0 = _mm256_add_ps(a[0], a[2]);
        let b1 = _mm256_add_ps(a[1], a[3]);
        finish8(_mm256_add_ps(b0, b1), tail)
    }
}

/// `y += alpha * x`.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn axpy(alpha: f32, x: &[f32], y: &mut [f32]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y = alpha.mul_add(*x, *y);
    }
}

/// `y += x`.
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

/// Independent accumulators of a dot product: four registers' worth, so the loop is bound by
/// throughput rather than by the latency of one accumulator.
const DOT_ACC: usize = 4 * LANES;

#[inline(always)]
fn dot_inline<const TREE: u8>(a: &[f32], b: &[f32]) -> f32 {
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
            acc[l] = x[l].mul_add(y[l], acc[l]);
        }
    }
    let mut tail = 0.0;
    for i in blocks * DOT_ACC..n {
        tail = a[i].mul_add(b[i], tail);
    }
    // A fixed pairwise reduction, so the result does not depend on the instruction set.
    reduce::<TREE>(acc, tail)
}

/// Which instructions sum a dot product's accumulators ([`reduce`]): the same tree, so the
/// same bits, in each. Chosen by [`tree!`] in each multiversioned kernel.
const TREE_PORTABLE: u8 = 0;
const TREE_AVX2: u8 = 1;
const TREE_AVX512: u8 = 2;

/// Whether the multiversioned function this is used in is its AVX-512 version (a constant in
/// each version): kernels pick their block sizes and AVX-512-only paths by it.
macro_rules! avx512 {
    () => {
        multiversion::target::target_cfg_f!(all(target_arch = "x86_64", target_feature = "avx512f"))
    };
}

/// The [`reduce`] tree for the instruction set of the multiversioned function it is used in.
macro_rules! tree {
    () => {
        if multiversion::target::target_cfg_f!(all(
            target_arch = "x86_64",
            target_feature = "avx512f"
        )) {
            TREE_AVX512
        } else if multiversion::target::target_cfg_f!(all(
            target_arch = "x86_64",
            target_feature = "avx2"
        )) {
            TREE_AVX2
        } else {
            TREE_PORTABLE
        }
    };
}

/// The fixed pairwise reduction of [`dot_inline`]'s accumulators: lane `l` adds lane
/// `l + 32`, then `l + 16`, ... then `l + 1`, then the tail. LLVM compiles the portable
/// loop partly to scalar adds through the stack; the AVX2 and AVX-512 versions do the same
/// additions in registers, faster (`docs/performance.md`).
///
/// `TREE` must name an instruction set the calling code was compiled for ([`tree!`]).
#[inline(always)]
fn reduce<const TREE: u8>(acc: [f32; DOT_ACC], tail: f32) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: `tree!` chose TREE_AVX512 (TREE_AVX2) only inside a function compiled for
        // AVX-512F (AVX2), which `multiversion` runs only on a CPU that has it.
        if TREE == TREE_AVX512 {
            return unsafe { tree_x86::reduce_avx512(&acc, tail) };
        }
        if TREE == TREE_AVX2 {
            return unsafe { tree_x86::reduce_avx2(&acc, tail) };
        }
    }
    reduce_portable(acc, tail)
}

/// [`reduce`] in portable code: the definition the vector versions follow.
#[inline(always)]
fn reduce_portable(mut acc: [f32; DOT_ACC], tail: f32) -> f32 {
    let mut width = DOT_ACC / 2;
    while width > 0 {
        for l in 0..width {
            acc[l] += acc[l + width];
        }
        width /= 2;
    }
    acc[0] + tail
}

/// Four dot products `h · w_o` at once, each exactly as [`dot_inline`] computes it (so the
/// results are bit-identical to four [`dot`] calls, so an output's value does not depend
/// on which path computed it): every block of `h` is loaded once for
/// four rows of weights: five loads per four multiply-adds instead of eight.
#[inline(always)]
fn dot4_inline<const TREE: u8>(h: &[f32], w: [&[f32]; 4]) -> [f32; 4] {
    let n = h.len();
    let [w0, w1, w2, w3] = w.map(|w| &w[..n]);
    let (mut a0, mut a1, mut a2, mut a3) = (
        [0.0f32; DOT_ACC],
        [0.0f32; DOT_ACC],
        [0.0f32; DOT_ACC],
        [0.0f32; DOT_ACC],
    );
    let blocks = n / DOT_ACC;
    for c in 0..blocks {
        let r = c * DOT_ACC..(c + 1) * DOT_ACC;
        let x: &[f32; DOT_ACC] = h[r.clone()].try_into().expect("DOT_ACC values");
        let y0: &[f32; DOT_ACC] = w0[r.clone()].try_into().expect("DOT_ACC values");
        let y1: &[f32; DOT_ACC] = w1[r.clone()].try_into().expect("DOT_ACC values");
        let y2: &[f32; DOT_ACC] = w2[r.clone()].try_into().expect("DOT_ACC values");
        let y3: &[f32; DOT_ACC] = w3[r].try_into().expect("DOT_ACC values");
        for l in 0..DOT_ACC {
            a0[l] = x[l].mul_add(y0[l], a0[l]);
            a1[l] = x[l].mul_add(y1[l], a1[l]);
            a2[l] = x[l].mul_add(y2[l], a2[l]);
            a3[l] = x[l].mul_add(y3[l], a3[l]);
        }
    }
    let mut tails = [0.0f32; 4];
    for i in blocks * DOT_ACC..n {
        tails[0] = h[i].mul_add(w0[i], tails[0]);
        tails[1] = h[i].mul_add(w1[i], tails[1]);
        tails[2] = h[i].mul_add(w2[i], tails[2]);
        tails[3] = h[i].mul_add(w3[i], tails[3]);
    }
    [
        reduce::<TREE>(a0, tails[0]),
        reduce::<TREE>(a1, tails[1]),
        reduce::<TREE>(a2, tails[2]),
        reduce::<TREE>(a3, tails[3]),
    ]
}

/// `a · b` over the common length.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    dot_inline::<{ tree!() }>(a, b)
}

/// `out[o] = bias[o] + w[o] · h` for every output `o` (row `o` of `w` starts at `o * stride`).
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn dense_row(h: &[f32], w: &[f32], stride: usize, bias: &[f32], out: &mut [f32]) {
    let outputs = out.len();
    outputs_of_row::<{ tree!() }>(h, w, stride, bias, outputs, |k| k, out);
}

/// [`dense_row`] for `rows` rows of `h` (row `r` starts at `r * stride`, `n` values each) into
/// `out` (`rows x bias.len()`, packed): each value bit-identical to [`dot`].
///
/// Two rows by three outputs at a time in AVX-512: 24 registers of sums, and per 64 values 8
/// loads of `h` and 12 of `w` for 24 multiply-adds, where [`dense_row`] loads 20 for 16. The
/// rest (an odd last row, outputs past a multiple of three; everything in AVX2, whose 16
/// registers cannot hold the sums) as in [`dense_row`].
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn dense_rows(
    h: &[f32],
    n: usize,
    stride: usize,
    rows: usize,
    w: &[f32],
    bias: &[f32],
    out: &mut [f32],
) {
    const AVX512: bool = avx512!();
    let outputs = bias.len();
    debug_assert!(stride >= n && out.len() >= rows * outputs);
    let h_row = |r: usize| &h[r * stride..r * stride + n];
    let w_row = |o: usize| &w[o * stride..o * stride + n];
    let (pairs, triples) = if AVX512 {
        (rows / 2, outputs / 3)
    } else {
        (0, 0)
    };
    for t in 0..triples {
        for p in 0..pairs {
            let (r0, r1) = (2 * p, 2 * p + 1);
            let o = 3 * t;
            let d = dot2x3_inline::<{ tree!() }>(
                [h_row(r0), h_row(r1)],
                [w_row(o), w_row(o + 1), w_row(o + 2)],
            );
            for (r, dr) in [r0, r1].into_iter().zip(d) {
                for k in 0..3 {
                    out[r * outputs + o + k] = bias[o + k] + dr[k];
                }
            }
        }
    }
    for p in 0..pairs {
        let (r0, r1) = (2 * p, 2 * p + 1);
        let done = 3 * triples;
        for r in [r0, r1] {
            let y = &mut out[r * outputs + done..(r + 1) * outputs];
            outputs_of_row::<{ tree!() }>(
                h_row(r),
                &w[done * stride..],
                stride,
                &bias[done..],
                outputs - done,
                |k| k,
                y,
            );
        }
    }
    for r in 2 * pairs..rows {
        let y = &mut out[r * outputs..(r + 1) * outputs];
        outputs_of_row::<{ tree!() }>(h_row(r), w, stride, bias, outputs, |k| k, y);
    }
}

/// Six dot products, rows `h[0..2]` by weight rows `w[0..3]`, each exactly as [`dot_inline`]
/// computes it: every block of a row of `h` is loaded once for three weight rows and every
/// block of a weight row once for two rows of `h`.
#[inline(always)]
fn dot2x3_inline<const TREE: u8>(h: [&[f32]; 2], w: [&[f32]; 3]) -> [[f32; 3]; 2] {
    let n = h[0].len();
    let h = h.map(|h| &h[..n]);
    let w = w.map(|w| &w[..n]);
    let mut acc = [[[0.0f32; DOT_ACC]; 3]; 2];
    let blocks = n / DOT_ACC;
    for c in 0..blocks {
        let r = c * DOT_ACC..(c + 1) * DOT_ACC;
        let x: [&[f32; DOT_ACC]; 2] = h.map(|h| h[r.clone()].try_into().expect("DOT_ACC values"));
        let y: [&[f32; DOT_ACC]; 3] = w.map(|w| w[r.clone()].try_into().expect("DOT_ACC values"));
        for l in 0..DOT_ACC {
            for i in 0..2 {
                for o in 0..3 {
                    acc[i][o][l] = x[i][l].mul_add(y[o][l], acc[i][o][l]);
                }
            }
        }
    }
    let mut tails = [[0.0f32; 3]; 2];
    for j in blocks * DOT_ACC..n {
        for i in 0..2 {
            for o in 0..3 {
                tails[i][o] = h[i][j].mul_add(w[o][j], tails[i][o]);
            }
        }
    }
    std::array::from_fn(|i| std::array::from_fn(|o| reduce::<TREE>(acc[i][o], tails[i][o])))
}

/// `out[k] = bias[c] + w[c] · h` for the outputs `c = cols[k]` only (row `c` of `w` starts at
/// `c * stride`), four at a time as in [`dense_row`]: each value bit-identical to [`dot`].
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn dense_row_at(
    h: &[f32],
    w: &[f32],
    stride: usize,
    bias: &[f32],
    cols: &[usize],
    out: &mut [f32],
) {
    debug_assert!(cols.len() <= out.len());
    outputs_of_row::<{ tree!() }>(h, w, stride, bias, cols.len(), |k| cols[k], out);
}

/// [`dense_row_at`] for two rows `h0` and `h1` that need the same outputs `cols`, into `out0`
/// and `out1`: three outputs by both rows at a time in AVX-512 (as [`dense_rows`] does), the
/// rest as [`dense_row_at`]. Each value bit-identical to [`dot`].
#[allow(clippy::too_many_arguments)] // two rows in, two out, named
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn dense_row_pair_at(
    h0: &[f32],
    h1: &[f32],
    w: &[f32],
    stride: usize,
    bias: &[f32],
    cols: &[usize],
    out0: &mut [f32],
    out1: &mut [f32],
) {
    const AVX512: bool = avx512!();
    let n = h0.len();
    debug_assert!(h1.len() == n && stride >= n);
    let w_row = |c: usize| &w[c * stride..c * stride + n];
    let triples = if AVX512 { cols.len() / 3 } else { 0 };
    for t in 0..triples {
        let c = [cols[3 * t], cols[3 * t + 1], cols[3 * t + 2]];
        let d = dot2x3_inline::<{ tree!() }>([h0, h1], c.map(w_row));
        for k in 0..3 {
            out0[3 * t + k] = bias[c[k]] + d[0][k];
            out1[3 * t + k] = bias[c[k]] + d[1][k];
        }
    }
    let done = 3 * triples;
    let rest = &cols[done..];
    for (h, out) in [(h0, &mut out0[done..]), (h1, &mut out1[done..])] {
        outputs_of_row::<{ tree!() }>(h, w, stride, bias, rest.len(), |k| rest[k], out);
    }
}

/// `out[k] = bias[c] + w[c] · h` for `c = col(k)`, `k < count`: four outputs per load of `h`
/// ([`dot4_inline`]), the rest one at a time, each bit-identical to [`dot`].
#[inline(always)]
fn outputs_of_row<const TREE: u8>(
    h: &[f32],
    w: &[f32],
    stride: usize,
    bias: &[f32],
    count: usize,
    col: impl Fn(usize) -> usize,
    out: &mut [f32],
) {
    let n = h.len();
    debug_assert!(stride >= n, "rows of w start at least a row apart");
    let row = |c: usize| &w[c * stride..c * stride + n];
    let quads = count / 4;
    for q in 0..quads {
        let c: [usize; 4] = std::array::from_fn(|k| col(4 * q + k));
        let d = dot4_inline::<TREE>(h, c.map(row));
        for k in 0..4 {
            out[4 * q + k] = bias[c[k]] + d[k];
        }
    }
    for k in 4 * quads..count {
        out[k] = bias[col(k)] + dot_inline::<TREE>(row(col(k)), h);
    }
}

/// The first layer for one input row, any number of inputs: `out[j] = tanh(bias[j] +
/// Σ_k x[k] w_t[k][j])`, where `w_t` is input-major (so each input adds one contiguous row;
/// row `k` starts at `k * stride`). The definition [`dense_tanh_rows`] follows.
#[inline(always)]
fn dense_tanh_row_any(x: &[f32], w_t: &[f32], stride: usize, bias: &[f32], out: &mut [f32]) {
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
            let w: &[f32; WIDE] = w_t[k * stride + c * WIDE..][..WIDE]
                .try_into()
                .expect("WIDE values");
            for l in 0..WIDE {
                acc[l] = xk.mul_add(w[l], acc[l]);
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
            let w: &[f32; LANES] = w_t[k * stride + c * LANES..][..LANES]
                .try_into()
                .expect("LANES values");
            for l in 0..LANES {
                acc[l] = xk.mul_add(w[l], acc[l]);
            }
        }
        for (o, a) in out[c * LANES..][..LANES].iter_mut().zip(acc) {
            *o = tanh(a);
        }
    }
    for j in blocks * LANES..h {
        let mut acc = bias[j];
        for (k, &xk) in x.iter().enumerate() {
            acc = xk.mul_add(w_t[k * stride + j], acc);
        }
        out[j] = tanh(acc);
    }
}

/// The first layer for a batch: `out[r][j] = tanh(bias[j] + Σ_k x[r][k] w_t[k][j])` for
/// `bias.len()` units, where `x` is `rows x n_in` (packed), `w_t` input-major (row `k` starts
/// at `k * stride`) and row `r` of `out` starts at `r * stride`.
///
/// Weights stay put while the rows go by: for I's 4 and P's 8 inputs each block of units loads
/// its weight vectors and bias into registers once and runs every row through them, where a
/// row at a time read all of `W1ᵀ` (33 KiB for P) once per row. In AVX-512 that loop is
/// written with intrinsics, two rows at a time (`first_x86`); both gains are measured in
/// `docs/performance.md`. Each unit's operations are those of `dense_tanh_row_any`, in the
/// same order, so the bits are the same whatever the path.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn dense_tanh_rows(
    x: &[f32],
    n_in: usize,
    w_t: &[f32],
    stride: usize,
    bias: &[f32],
    out: &mut [f32],
) {
    let h = bias.len();
    debug_assert!(stride >= h, "rows start at least a row apart");
    // The rows `out` holds (the last may end after its `h` values), so a network without
    // inputs still gets `tanh(bias)` in each.
    let rows = out.len().div_ceil(stride);
    assert!(
        x.len() >= rows * n_in,
        "dense_tanh_rows: x has fewer rows than out"
    );
    // The AVX2 version has 16 registers: eight weight vectors of 8 lanes, not 16.
    const AVX512: bool = avx512!();
    match (n_in, AVX512) {
        // SAFETY (both): AVX512 is true only in the version of this function compiled for
        // AVX-512F, which runs only on a CPU that has it. (That version needs no `unsafe`.)
        #[cfg(target_arch = "x86_64")]
        #[allow(unused_unsafe)]
        (4, true) => unsafe { first_x86::rows::<4>(x, w_t, stride, bias, out, rows) },
        #[cfg(target_arch = "x86_64")]
        #[allow(unused_unsafe)]
        (8, true) => unsafe { first_x86::rows::<8>(x, w_t, stride, bias, out, rows) },
        (4, _) => dense_tanh_rows_fixed::<4, LANES>(x, w_t, stride, bias, out, rows),
        (8, false) => dense_tanh_rows_fixed::<8, { LANES / 2 }>(x, w_t, stride, bias, out, rows),
        _ => dense_tanh_rows_from(0, x, n_in, w_t, stride, bias, out, rows),
    }
}

/// [`dense_tanh_rows`] for `K` inputs, `W` units per block.
#[inline(always)]
fn dense_tanh_rows_fixed<const K: usize, const W: usize>(
    x: &[f32],
    w_t: &[f32],
    stride: usize,
    bias: &[f32],
    out: &mut [f32],
    rows: usize,
) {
    let h = bias.len();
    let blocks = h / W;
    assert!(x.len() >= rows * K && out.len() >= rows.saturating_sub(1) * stride + h);
    for c in 0..blocks {
        let o = c * W;
        let w: [[f32; W]; K] =
            std::array::from_fn(|k| w_t[k * stride + o..][..W].try_into().expect("W values"));
        let b: [f32; W] = bias[o..o + W].try_into().expect("W values");
        for r in 0..rows {
            let xr: &[f32; K] = x[r * K..][..K].try_into().expect("K inputs");
            let mut acc = b;
            for k in 0..K {
                for l in 0..W {
                    acc[l] = xr[k].mul_add(w[k][l], acc[l]);
                }
            }
            let dst: &mut [f32; W] = (&mut out[r * stride + o..][..W])
                .try_into()
                .expect("W values");
            for l in 0..W {
                dst[l] = tanh(acc[l]);
            }
        }
    }
    dense_tanh_rows_from(blocks * W, x, K, w_t, stride, bias, out, rows);
}

/// The units `done..` of [`dense_tanh_rows`] (what whole blocks left), row by row by the
/// definition. Inlined into each instruction-set version of its callers: compiled on its own
/// it would be baseline x86-64, where `mul_add` is a call to `fmaf` (far slower:
/// `docs/performance.md`).
#[inline(always)]
#[allow(clippy::too_many_arguments)] // dense_tanh_rows' tensors and where to start
fn dense_tanh_rows_from(
    done: usize,
    x: &[f32],
    n_in: usize,
    w_t: &[f32],
    stride: usize,
    bias: &[f32],
    out: &mut [f32],
    rows: usize,
) {
    let h = bias.len();
    if done < h {
        for r in 0..rows {
            dense_tanh_row_any(
                &x[r * n_in..(r + 1) * n_in],
                &w_t[done..],
                stride,
                &bias[done..],
                &mut out[r * stride + done..r * stride + h],
            );
        }
    }
}

/// Inputs per pass of [`backward_one_hot`]: its first-layer gradient sums stay in registers,
/// one block of units by this many inputs at a time. Eight spilled them to the stack, and P's
/// update ran more than twice as long (`docs/performance.md`).
const BACKWARD_INPUTS: usize = 4;

/// The backward pass of a minibatch through one-hot output gradients: row `i` of `x`
/// (`batch x n_in`) and `h` has gradient `g[i]` at output `cols[i]`. The rows of `h`, `W2`,
/// `dW2` and `dW1ᵀ` hold `H` values each and start `stride` apart (see `MlpShape::row_stride`).
/// ```text
/// dW2[a_i] += g_i h_i          dz_i = g_i W2[a_i] ⊙ (1 - h_i²)     (tanh' = 1 - tanh²)
/// db1 = Σ_i dz_i               dW1ᵀ[k] = Σ_i x_ik dz_i
/// ```
/// `fresh[i]` says row `i` is the first with its output: it writes `dW2[a_i] = g_i h_i` (as
/// `g_i h_i + 0` in one rounding, the bits of adding into zero) and later rows add, so `dW2`
/// needs no zeroing first (its other rows are left as they are). `gb1` and `gw1_t`
/// (`n_in x H`) are written.
///
/// One block of hidden units (in AVX-512 64 for up to four inputs and 32 for five to eight,
/// then 16, in intrinsics; 16 in AVX2) is finished over every row before the next, with the
/// sums of `db1` and `dW1` in registers: each gradient element is written once instead of once
/// per row. Rows are added in order, so the result does not depend on the instruction set or
/// the block size.
#[allow(clippy::too_many_arguments)] // the forward pass's tensors and the gradient's, named
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn backward_one_hot(
    x: &[f32],
    n_in: usize,
    h: &[f32],
    stride: usize,
    cols: &[usize],
    fresh: &[bool],
    g: &[f32],
    w2: &[f32],
    gw2: &mut [f32],
    gb1: &mut [f32],
    gw1_t: &mut [f32],
) {
    let (n, batch) = (gb1.len(), g.len());
    debug_assert!(x.len() == batch * n_in && cols.len() == batch && fresh.len() == batch);
    let rows_len = |rows: usize| {
        if rows == 0 {
            0
        } else {
            (rows - 1) * stride + n
        }
    };
    debug_assert!(stride >= n && h.len() >= rows_len(batch) && gw2.len() == w2.len());
    debug_assert!(
        gw1_t.len() >= rows_len(n_in) && cols.iter().all(|&a| w2.len() >= rows_len(a + 1))
    );
    const AVX512: bool = avx512!();
    // In AVX-512, up to eight inputs (P's 8, I's 4) take one pass of explicit blocks with all
    // the sums in registers: for five to eight, instead of two passes that each recompute dz
    // (LLVM does not keep eight inputs' sums in registers by itself; the times are in
    // docs/performance.md), and for all, without the slice version's bounds checks.
    #[cfg(target_arch = "x86_64")]
    if AVX512 && (1..=8).contains(&n_in) {
        let pass = BackwardPass {
            x,
            n_in,
            k0: 0,
            with_outputs: true,
            h,
            stride,
            cols,
            fresh,
            g,
            w2,
        };
        // Registers per block: 32 units for five to eight inputs (the sums of 64 would not fit
        // the 32 registers), 64 for fewer; then single registers (16 units), then single units.
        let width = if n_in > 4 { 2 * LANES } else { 4 * LANES };
        let (wide, narrow) = (n / width * width, n / LANES * LANES);
        macro_rules! one_pass {
            ($k:literal, $r:literal) => {{
                backward_x86::blocks::<$k, $r>(&pass, 0..wide, gw2, gb1, gw1_t);
                backward_x86::blocks::<$k, 1>(&pass, wide..narrow, gw2, gb1, gw1_t);
                pass.units::<$k>(narrow..n, gw2, gb1, gw1_t);
            }};
        }
        // SAFETY: AVX512 is true only in the version of this function compiled for AVX-512F,
        // which runs only on a CPU that has it. (That version needs no `unsafe`; the others,
        // where this is dead code, do.)
        #[allow(unused_unsafe)]
        unsafe {
            match n_in {
                1 => one_pass!(1, 4),
                2 => one_pass!(2, 4),
                3 => one_pass!(3, 4),
                4 => one_pass!(4, 4),
                5 => one_pass!(5, 2),
                6 => one_pass!(6, 2),
                7 => one_pass!(7, 2),
                _ => one_pass!(8, 2),
            }
        }
        return;
    }
    let mut k0 = 0;
    loop {
        let width = (n_in - k0).min(BACKWARD_INPUTS);
        let pass = BackwardPass {
            x,
            n_in,
            k0,
            with_outputs: k0 == 0,
            h,
            stride,
            cols,
            fresh,
            g,
            w2,
        };
        // Units per block: four registers' worth in AVX-512 (its 32 registers hold the sums),
        // one (two registers) in AVX2, whose 16 would spill four.
        const W: usize = if AVX512 { 4 * LANES } else { LANES };
        // One monomorphised pass per input count, so the sums are a fixed set of registers.
        match width {
            0 => pass.run::<0, W>(gw2, gb1, gw1_t),
            1 => pass.run::<1, W>(gw2, gb1, gw1_t),
            2 => pass.run::<2, W>(gw2, gb1, gw1_t),
            3 => pass.run::<3, W>(gw2, gb1, gw1_t),
            BACKWARD_INPUTS => pass.run::<BACKWARD_INPUTS, W>(gw2, gb1, gw1_t),
            _ => unreachable!("a pass takes at most BACKWARD_INPUTS inputs"),
        }
        k0 += width;
        if k0 >= n_in {
            break;
        }
    }
}

/// One pass of [`backward_one_hot`] over inputs `k0..k0 + K`; the first (`with_outputs`) also does `dW2`
/// and `db1`.
struct BackwardPass<'a> {
    x: &'a [f32],
    n_in: usize,
    k0: usize,
    with_outputs: bool,
    h: &'a [f32],
    stride: usize,
    cols: &'a [usize],
    fresh: &'a [bool],
    g: &'a [f32],
    w2: &'a [f32],
}

impl BackwardPass<'_> {
    #[inline(always)]
    fn run<const K: usize, const W: usize>(
        &self,
        gw2: &mut [f32],
        gb1: &mut [f32],
        gw1_t: &mut [f32],
    ) {
        let n = gb1.len();
        // Each gradient element sums the minibatch's rows in order, a chain of 64 dependent
        // multiply-adds; blocks of `W` units (four registers' worth in AVX-512) keep several
        // chains in flight, where one register's worth at a time waited on their latency
        // (docs/performance.md). Then single blocks, then single units.
        let wide = n / W * W;
        self.blocks::<K, W>(0..wide, gw2, gb1, gw1_t);
        let blocks = n / LANES * LANES;
        self.blocks::<K, LANES>(wide..blocks, gw2, gb1, gw1_t);
        self.units::<K>(blocks..n, gw2, gb1, gw1_t);
    }

    /// [`BackwardPass::run`] over the units `units`, `W` at a time (`units` is a multiple).
    #[inline(always)]
    fn blocks<const K: usize, const W: usize>(
        &self,
        units: std::ops::Range<usize>,
        gw2: &mut [f32],
        gb1: &mut [f32],
        gw1_t: &mut [f32],
    ) {
        let batch = self.g.len();
        for j in units.step_by(W) {
            let mut acc = [[0.0f32; W]; K];
            let mut acc_b = [0.0f32; W];
            for i in 0..batch {
                let (a, gi) = (self.cols[i], self.g[i]);
                let hb: &[f32; W] = self.h[i * self.stride + j..][..W]
                    .try_into()
                    .expect("W values");
                let wb: &[f32; W] = self.w2[a * self.stride + j..][..W]
                    .try_into()
                    .expect("W values");
                let mut dz = [0.0f32; W];
                for l in 0..W {
                    dz[l] = gi * wb[l] * (-hb[l]).mul_add(hb[l], 1.0);
                }
                if self.with_outputs {
                    let gw: &mut [f32; W] = (&mut gw2[a * self.stride + j..][..W])
                        .try_into()
                        .expect("W values");
                    let sum: [f32; W] = if self.fresh[i] { [0.0; W] } else { *gw };
                    for l in 0..W {
                        gw[l] = gi.mul_add(hb[l], sum[l]);
                        acc_b[l] += dz[l];
                    }
                }
                let xi = &self.x[i * self.n_in + self.k0..][..K];
                for k in 0..K {
                    for l in 0..W {
                        acc[k][l] = xi[k].mul_add(dz[l], acc[k][l]);
                    }
                }
            }
            for (k, sums) in acc.iter().enumerate() {
                gw1_t[(self.k0 + k) * self.stride + j..][..W].copy_from_slice(sums);
            }
            if self.with_outputs {
                gb1[j..j + W].copy_from_slice(&acc_b);
            }
        }
    }

    /// [`BackwardPass::run`] over the units `units`, one at a time.
    #[inline(always)]
    fn units<const K: usize>(
        &self,
        units: std::ops::Range<usize>,
        gw2: &mut [f32],
        gb1: &mut [f32],
        gw1_t: &mut [f32],
    ) {
        let batch = self.g.len();
        for j in units {
            let mut acc = [0.0f32; K];
            let mut acc_b = 0.0f32;
            for i in 0..batch {
                let (a, gi) = (self.cols[i], self.g[i]);
                let hj = self.h[i * self.stride + j];
                let dz = gi * self.w2[a * self.stride + j] * (-hj).mul_add(hj, 1.0);
                if self.with_outputs {
                    let sum = if self.fresh[i] {
                        0.0
                    } else {
                        gw2[a * self.stride + j]
                    };
                    gw2[a * self.stride + j] = gi.mul_add(hj, sum);
                    acc_b += dz;
                }
                let xi = &self.x[i * self.n_in + self.k0..][..K];
                for k in 0..K {
                    acc[k] = xi[k].mul_add(dz, acc[k]);
                }
            }
            for (k, &sum) in acc.iter().enumerate() {
                gw1_t[(self.k0 + k) * self.stride + j] = sum;
            }
            if self.with_outputs {
                gb1[j] = acc_b;
            }
        }
    }
}

/// How many rows of `width` values, `stride` apart, a buffer of `len` values holds (any
/// number if `width` is 0), by division, so no product can wrap: the bound the pointer
/// kernels check once before their loops.
#[cfg(target_arch = "x86_64")]
fn rows_of(len: usize, width: usize, stride: usize) -> usize {
    match (width, len.checked_sub(width)) {
        (0, _) => usize::MAX,
        (_, None) => 0,
        (_, Some(rest)) => rest / stride.max(1) + 1,
    }
}

/// The AVX-512 version of [`dense_tanh_rows`] for four and eight inputs.
#[cfg(target_arch = "x86_64")]
mod first_x86 {
    use std::arch::x86_64::*;

    use super::{LANES, dense_tanh_rows_from, rows_of};
    use crate::nn::tanh::tanh16;

    /// Rows per step of [`rows`]: their chains (K multiply-adds, the tanh's Horner steps and
    /// division) are independent and overlap where one row's alone waits on latency. Measured
    /// with `kernel_times`, two rows beat one and three or four gain nothing more
    /// (`docs/performance.md`).
    const ROWS: usize = 2;

    /// [`super::dense_tanh_rows`] for `K` inputs: each 16-unit block of `W1ᵀ` and the bias in
    /// registers while the rows pass [`ROWS`] at a time, the operations of
    /// `dense_tanh_row_any` in its order (the same bits). Written with intrinsics and pointers
    /// because the compiled slice version spends about a dozen scalar instructions per row and
    /// block on bounds checks and reloads, which compete with the vector work for the two
    /// AVX-512 ports (the times of both are in `docs/performance.md`).
    #[target_feature(enable = "avx512f")]
    pub(super) fn rows<const K: usize>(
        x: &[f32],
        w_t: &[f32],
        stride: usize,
        bias: &[f32],
        out: &mut [f32],
        rows: usize,
    ) {
        let h = bias.len();
        let blocks = h / LANES;
        // Every access below is inside these bounds: rows `r < rows` of `x` (K values) and of
        // `out` (units `< h`, `r * stride` apart), units `< h` of `K` rows of `W1ᵀ`. Counted
        // by division, so no product can wrap.
        assert!(x.len() / K.max(1) >= rows, "x has a row per output row");
        assert!(
            stride >= h && rows_of(out.len(), h, stride) >= rows,
            "out holds its rows"
        );
        assert!(rows_of(w_t.len(), h, stride) >= K, "W1ᵀ has K rows");
        let (xp, wp, bp, op) = (x.as_ptr(), w_t.as_ptr(), bias.as_ptr(), out.as_mut_ptr());
        for c in 0..blocks {
            let o = c * LANES;
            // SAFETY: unit `o + 15 < h` of rows `k < K` of `W1ᵀ`, and of the bias.
            let (w, b) = unsafe {
                let w: [__m512; K] =
                    std::array::from_fn(|k| _mm512_loadu_ps(wp.add(k * stride + o)));
                (w, _mm512_loadu_ps(bp.add(o)))
            };
            let mut r = 0;
            while r + ROWS <= rows {
                // SAFETY: rows r..r + ROWS <= rows of `x` and `out`, units o..o + 16 <= h.
                unsafe {
                    tanh_block::<K, ROWS>(xp.add(r * K), &w, b, op.add(r * stride + o), stride)
                };
                r += ROWS;
            }
            while r < rows {
                // SAFETY: row r < rows, as above.
                unsafe { tanh_block::<K, 1>(xp.add(r * K), &w, b, op.add(r * stride + o), stride) };
                r += 1;
            }
        }
        dense_tanh_rows_from(blocks * LANES, x, K, w_t, stride, bias, out, rows);
    }

    /// `R` rows of one 16-unit block: `out[i * stride..][..16] = tanh(b + Σ_k x[i K + k] w[k])`.
    ///
    /// # Safety
    /// `x` points to `R * K` values and `out` to `R` rows of 16, `stride` apart.
    #[target_feature(enable = "avx512f")]
    #[inline]
    unsafe fn tanh_block<const K: usize, const R: usize>(
        x: *const f32,
        w: &[__m512; K],
        b: __m512,
        out: *mut f32,
        stride: usize,
    ) {
        let mut a = [b; R];
        for (k, wk) in w.iter().enumerate() {
            for (i, ai) in a.iter_mut().enumerate() {
                // SAFETY: value k of row i < R of `x`.
                *ai = _mm512_fmadd_ps(_mm512_set1_ps(unsafe { *x.add(i * K + k) }), *wk, *ai);
            }
        }
        for (i, ai) in a.iter().enumerate() {
            // SAFETY: row i < R of `out`.
            unsafe { _mm512_storeu_ps(out.add(i * stride), tanh16(*ai)) };
        }
    }
}

/// The AVX-512 pass of [`backward_one_hot`] for one to eight inputs.
#[cfg(target_arch = "x86_64")]
mod backward_x86 {
    use std::arch::x86_64::*;

    use super::{BackwardPass, LANES, rows_of};

    /// [`BackwardPass::blocks`] for all `K` inputs in one pass, `R` registers (`16 R` units)
    /// at a time over `units` (a multiple of `16 R` long), with `dz`, the `K` sums of
    /// `dW1` and the sums of `db1` in registers: the same operations in the same order, so the
    /// same bits. P's 8 inputs take `R = 2` (one register, 16 units, waited on the sums'
    /// latency, measured in `docs/performance.md`), I's 4 take `R = 4`.
    ///
    /// Pointers, with every bound checked once before the loops: the slice version spent
    /// about as many scalar instructions on bounds checks as vector ones on the gradient, and
    /// they share the vector ports.
    #[target_feature(enable = "avx512f")]
    pub(super) fn blocks<const K: usize, const R: usize>(
        pass: &BackwardPass,
        units: std::ops::Range<usize>,
        gw2: &mut [f32],
        gb1: &mut [f32],
        gw1_t: &mut [f32],
    ) {
        let (stride, batch) = (pass.stride, pass.g.len());
        let width = R * LANES;
        let end = units.end;
        // Every access below is inside these bounds, counted by division so no product wraps:
        // rows `i < batch` of `h`, rows `a = cols[i]` of `W2` and `dW2`, `K` rows of `dW1ᵀ`,
        // each at units `< end`.
        let rows = |len: usize| rows_of(len, end, stride);
        assert!(
            units.len().is_multiple_of(width) && end <= gb1.len() && end <= stride,
            "whole blocks"
        );
        assert!(
            pass.k0 == 0 && pass.n_in >= K && pass.with_outputs,
            "one pass of all inputs"
        );
        assert!(
            pass.cols.len() == batch && pass.fresh.len() == batch,
            "a column per row"
        );
        assert!(
            pass.x.len() / pass.n_in.max(1) >= batch,
            "x has the batch's rows"
        );
        assert!(rows(pass.h.len()) >= batch, "h has the batch's rows");
        let w2_rows = rows(pass.w2.len().min(gw2.len()));
        assert!(
            pass.cols.iter().all(|&a| a < w2_rows),
            "W2 has every row taken"
        );
        assert!(rows(gw1_t.len()) >= K, "dW1ᵀ has K rows");
        let one = _mm512_set1_ps(1.0);
        let (hp, wp, gwp) = (pass.h.as_ptr(), pass.w2.as_ptr(), gw2.as_mut_ptr());
        for j in units.step_by(width) {
            let mut acc = [[_mm512_setzero_ps(); R]; K];
            let mut acc_b = [_mm512_setzero_ps(); R];
            let rows = pass
                .cols
                .iter()
                .zip(pass.g)
                .zip(pass.fresh)
                .zip(pass.x.chunks_exact(pass.n_in));
            for (i, (((&a, &g), &fresh), xi)) in rows.enumerate() {
                let gi = _mm512_set1_ps(g);
                let xi: &[f32; K] = xi[..K].try_into().expect("K inputs");
                for r in 0..R {
                    let u = j + r * LANES;
                    // SAFETY: row i < batch of h and row a < top of W2 and dW2, units
                    // u..u + 16 <= end, all checked above.
                    unsafe {
                        let hb = _mm512_loadu_ps(hp.add(i * stride + u));
                        let wb = _mm512_loadu_ps(wp.add(a * stride + u));
                        // dz = (g_i W2[a_i]) ⊙ (1 - h²), with 1 - h² in one rounding.
                        let dz =
                            _mm512_mul_ps(_mm512_mul_ps(gi, wb), _mm512_fnmadd_ps(hb, hb, one));
                        let gw = gwp.add(a * stride + u);
                        let sum = if fresh {
                            _mm512_setzero_ps()
                        } else {
                            _mm512_loadu_ps(gw)
                        };
                        _mm512_storeu_ps(gw, _mm512_fmadd_ps(gi, hb, sum));
                        acc_b[r] = _mm512_add_ps(acc_b[r], dz);
                        for k in 0..K {
                            acc[k][r] = _mm512_fmadd_ps(_mm512_set1_ps(xi[k]), dz, acc[k][r]);
                        }
                    }
                }
            }
            for r in 0..R {
                let u = j + r * LANES;
                let store = |v: &mut [f32], x: __m512| {
                    let v: &mut [f32; LANES] = (&mut v[..LANES]).try_into().expect("LANES");
                    // SAFETY: 16 values.
                    unsafe { _mm512_storeu_ps(v.as_mut_ptr(), x) }
                };
                for (k, sums) in acc.iter().enumerate() {
                    store(&mut gw1_t[k * stride + u..], sums[r]);
                }
                store(&mut gb1[u..], acc_b[r]);
            }
        }
    }
}

/// The scalars of one Adam step over a parameter vector (see [`adam`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamStep {
    /// `β1`.
    pub beta1: f32,
    /// `β2`.
    pub beta2: f32,
    /// `lr / (1 - β1^t)`.
    pub step_size: f32,
    /// `1 / sqrt(1 - β2^t)`.
    pub inv_bias2_sqrt: f32,
    /// `ε`.
    pub eps: f32,
}

/// Adam over a parameter vector (PyTorch's formulation, see [`super::adam`]), with the
/// scalars `s` of this step:
/// ```text
/// m ← β1 m + (1 - β1) g      v ← β2 v + ((1 - β2) g) g
/// p ← p - (step_size · m) / (√v · inv_bias2_sqrt + ε)
/// ```
/// On a CPU with AVX-512 the square root runs on the multiply-add units
/// ([`super::fma_sqrt`], the same bits), since the divider it shares with the division was the
/// bound; elsewhere [`adam_portable`].
pub fn adam(params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32], s: AdamStep) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F; `adam16` checks the slices' lengths.
        unsafe { super::fma_sqrt::adam16(params, grads, m, v, s) };
        return;
    }
    adam_portable(params, grads, m, v, s);
}

/// [`adam`] over parameters whose gradient is zero (`+0`), without reading a gradient: the
/// same bits as [`adam`] over a zeroed one, since `(1 - β1) · 0` and `(1 - β2) · 0 · 0` are
/// `+0` for `0 <= β <= 1` (what `Adam::step_sparse` checks). The rows of `W2` no minibatch row
/// took have such gradients (`nn::GradRows`).
pub fn adam_no_grad(params: &mut [f32], m: &mut [f32], v: &mut [f32], s: AdamStep) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU has AVX-512F; `adam16_no_grad` checks the slices' lengths.
        unsafe { super::fma_sqrt::adam16_no_grad(params, m, v, s) };
        return;
    }
    adam_no_grad_portable(params, m, v, s);
}

/// One parameter's Adam update; `g = None` is a zero gradient, added as `+0` directly.
#[inline(always)]
fn adam_one(p: &mut f32, g: Option<f32>, m: &mut f32, v: &mut f32, s: AdamStep) {
    let (gm, gv) = match g {
        Some(g) => ((1.0 - s.beta1) * g, (1.0 - s.beta2) * g * g),
        None => (0.0, 0.0),
    };
    *m = s.beta1.mul_add(*m, gm);
    *v = s.beta2.mul_add(*v, gv);
    *p -= s.step_size * *m / v.sqrt().mul_add(s.inv_bias2_sqrt, s.eps);
}

/// [`adam`] as written, vectorised by the compiler (AVX2 or baseline x86-64).
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn adam_portable(params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32], s: AdamStep) {
    for (((p, &g), m), v) in params
        .iter_mut()
        .zip(grads)
        .zip(m.iter_mut())
        .zip(v.iter_mut())
    {
        adam_one(p, Some(g), m, v, s);
    }
}

/// [`adam_no_grad`] as written, vectorised by the compiler.
#[multiversion(targets("x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"))]
pub fn adam_no_grad_portable(params: &mut [f32], m: &mut [f32], v: &mut [f32], s: AdamStep) {
    for ((p, m), v) in params.iter_mut().zip(m.iter_mut()).zip(v.iter_mut()) {
        adam_one(p, None, m, v, s);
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
    fn dense_tanh_rows_matches_the_definition_with_tails() {
        // One to three rows (AVX-512 takes two at a time, then one) of 101 units, rows 112
        // apart: six whole blocks and a tail. 4 and 8 inputs take the weights-in-registers
        // version, 0 and 3 the general one (0: every unit is tanh of its bias); all must give
        // the bits of the one-row definition.
        let (h, stride) = (101, 112);
        let cases = [1usize, 2, 3].map(|rows| [0usize, 3, 4, 8].map(|n_in| (rows, n_in)));
        for (rows, n_in) in cases.into_iter().flatten() {
            let x: Vec<f32> = (0..rows * n_in)
                .map(|k| (k as f32 * 1.3).sin() * 2.0)
                .collect();
            let w: Vec<f32> = (0..n_in * stride)
                .map(|i| ((i * 7) % 11) as f32 / 11.0 - 0.5)
                .collect();
            let b: Vec<f32> = (0..h).map(|j| j as f32 * 0.01).collect();
            let mut out = vec![f32::NAN; rows * stride];
            dense_tanh_rows(&x, n_in, &w, stride, &b, &mut out);
            // The AVX2 version's 8-unit blocks (this CPU may run the AVX-512 version): the
            // same bits.
            // So does the slice version of the AVX-512 one (AVX2's for 4 inputs; this CPU may
            // take the intrinsics).
            if n_in == 4 || n_in == 8 {
                let mut out8 = vec![f32::NAN; rows * stride];
                if n_in == 8 {
                    dense_tanh_rows_fixed::<8, 8>(&x, &w, stride, &b, &mut out8, rows);
                } else {
                    dense_tanh_rows_fixed::<4, LANES>(&x, &w, stride, &b, &mut out8, rows);
                }
                for r in 0..rows {
                    for j in 0..h {
                        let (a, c) = (out[r * stride + j], out8[r * stride + j]);
                        assert_eq!(a.to_bits(), c.to_bits(), "{n_in} inputs, row {r}, unit {j}");
                    }
                }
            }
            for r in 0..rows {
                let xr = &x[r * n_in..(r + 1) * n_in];
                let mut one = vec![0.0; h];
                dense_tanh_row_any(xr, &w, stride, &b, &mut one);
                for j in 0..h {
                    let z: f64 = b[j] as f64
                        + (0..n_in)
                            .map(|k| (xr[k] * w[k * stride + j]) as f64)
                            .sum::<f64>();
                    let got = out[r * stride + j];
                    assert!(
                        (got as f64 - z.tanh()).abs() < 1e-6,
                        "{n_in} inputs, row {r}, unit {j}"
                    );
                    assert_eq!(
                        got.to_bits(),
                        one[j].to_bits(),
                        "{n_in} inputs, row {r}, unit {j}"
                    );
                }
            }
        }
    }

    #[test]
    fn backward_one_hot_matches_an_f64_reference_for_any_input_count() {
        // 85 units: a block of 64 (AVX-512, up to four inputs) or two of 32 (more), one of
        // 16 and five single units.
        // Output 3 is taken by no row: its dW2 row must be left as it was.
        let (batch, n, outputs) = (5, 85, 4);
        // Up to 8 inputs take AVX-512's one-pass version (64-unit blocks for up to 4, 32 for
        // more), 9 two passes of the slice version.
        for n_in in [0usize, 1, 2, 3, 4, 5, 6, 7, 8, 9] {
            let x: Vec<f32> = (0..batch * n_in).map(|i| (i as f32 * 0.9).cos()).collect();
            let h: Vec<f32> = (0..batch * n)
                .map(|i| (i as f32 * 0.3).sin() * 0.9)
                .collect();
            let w2: Vec<f32> = (0..outputs * n).map(|i| (i as f32 * 0.7).sin()).collect();
            let cols = [2usize, 0, 2, 1, 2];
            let fresh = [true, true, false, true, false];
            let g = [0.5f32, -1.5, 0.25, 2.0, -0.75];
            // Stale values everywhere: the first row of each output overwrites them.
            let mut gw2 = vec![7.0f32; outputs * n];
            let (mut gb1, mut gw1) = (vec![f32::NAN; n], vec![f32::NAN; n_in * n]);
            backward_one_hot(
                &x, n_in, &h, n, &cols, &fresh, &g, &w2, &mut gw2, &mut gb1, &mut gw1,
            );
            let mut want_w2 = vec![0.0f64; outputs * n];
            want_w2[3 * n..].fill(7.0);
            let mut want_b1 = vec![0.0f64; n];
            let mut want_w1 = vec![0.0f64; n_in * n];
            for i in 0..batch {
                let (a, gi) = (cols[i], g[i] as f64);
                for j in 0..n {
                    let hj = h[i * n + j] as f64;
                    want_w2[a * n + j] += gi * hj;
                    let dz = gi * w2[a * n + j] as f64 * (1.0 - hj * hj);
                    want_b1[j] += dz;
                    for k in 0..n_in {
                        want_w1[k * n + j] += x[i * n_in + k] as f64 * dz;
                    }
                }
            }
            let close = |got: &[f32], want: &[f64], what: &str| {
                for (j, (&a, &b)) in got.iter().zip(want).enumerate() {
                    assert!(
                        (a as f64 - b).abs() < 1e-5,
                        "{n_in} inputs, {what}[{j}]: {a} vs {b}"
                    );
                }
            };
            close(&gw2, &want_w2, "dW2");
            close(&gb1, &want_b1, "db1");
            close(&gw1, &want_w1, "dW1");
            // The slice version of the blocks (AVX2's, 16 units per block; this CPU may take
            // the intrinsics) gives the same bits.
            if (1..=BACKWARD_INPUTS).contains(&n_in) {
                let pass = BackwardPass {
                    x: &x,
                    n_in,
                    k0: 0,
                    with_outputs: true,
                    h: &h,
                    stride: n,
                    cols: &cols,
                    fresh: &fresh,
                    g: &g,
                    w2: &w2,
                };
                let mut s_w2 = vec![7.0f32; outputs * n];
                let (mut s_b1, mut s_w1) = (vec![f32::NAN; n], vec![f32::NAN; n_in * n]);
                match n_in {
                    1 => pass.run::<1, LANES>(&mut s_w2, &mut s_b1, &mut s_w1),
                    2 => pass.run::<2, LANES>(&mut s_w2, &mut s_b1, &mut s_w1),
                    3 => pass.run::<3, LANES>(&mut s_w2, &mut s_b1, &mut s_w1),
                    _ => pass.run::<4, LANES>(&mut s_w2, &mut s_b1, &mut s_w1),
                }
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&s_w2),
                    bits(&gw2),
                    "{n_in} inputs: dW2 of the slice version"
                );
                assert_eq!(
                    bits(&s_b1),
                    bits(&gb1),
                    "{n_in} inputs: db1 of the slice version"
                );
                assert_eq!(
                    bits(&s_w1),
                    bits(&gw1),
                    "{n_in} inputs: dW1 of the slice version"
                );
            }
            // Each unit alone (a network of one hidden unit takes the single-unit path) gives
            // the same bits as the blocks did.
            for j in 0..n {
                let hj: Vec<f32> = (0..batch).map(|i| h[i * n + j]).collect();
                let w2j: Vec<f32> = (0..outputs).map(|a| w2[a * n + j]).collect();
                let mut gw2j = vec![7.0f32; outputs];
                let (mut gb1j, mut gw1j) = ([0.0f32], vec![0.0f32; n_in]);
                backward_one_hot(
                    &x, n_in, &hj, 1, &cols, &fresh, &g, &w2j, &mut gw2j, &mut gb1j, &mut gw1j,
                );
                assert_eq!(
                    gb1j[0].to_bits(),
                    gb1[j].to_bits(),
                    "{n_in} inputs, db1[{j}]"
                );
                for a in 0..outputs {
                    assert_eq!(gw2j[a].to_bits(), gw2[a * n + j].to_bits(), "dW2[{a}][{j}]");
                }
                for k in 0..n_in {
                    assert_eq!(gw1j[k].to_bits(), gw1[k * n + j].to_bits(), "dW1[{k}][{j}]");
                }
            }
        }
    }

    #[test]
    fn backward_one_hot_with_pads_gives_each_units_bits_for_every_block_size() {
        // 150 units in rows 160 apart (NaN pads, which must not leak in): two 64-unit blocks
        // (or four of 32), one of 16 and six single units; each unit must match a network of
        // that one unit, which takes the single-unit path.
        let (batch, n, stride, outputs) = (7, 150, 160, 5);
        let value = |i: usize, scale: f32| {
            if i % stride < n {
                (i as f32 * scale).sin()
            } else {
                f32::NAN
            }
        };
        for n_in in 1..=8usize {
            let x: Vec<f32> = (0..batch * n_in).map(|i| (i as f32 * 0.9).cos()).collect();
            let h: Vec<f32> = (0..batch * stride).map(|i| value(i, 0.3) * 0.9).collect();
            let w2: Vec<f32> = (0..outputs * stride).map(|i| value(i, 0.7)).collect();
            let cols = [3usize, 0, 3, 1, 4, 0, 3];
            let fresh = [true, true, false, true, true, false, false];
            let g = [0.5f32, -1.5, 0.25, 2.0, -0.75, 1.25, -0.5];
            let mut gw2 = vec![7.0f32; outputs * stride];
            let mut gb1 = vec![f32::NAN; n];
            let mut gw1 = vec![f32::NAN; (n_in - 1) * stride + n];
            backward_one_hot(
                &x, n_in, &h, stride, &cols, &fresh, &g, &w2, &mut gw2, &mut gb1, &mut gw1,
            );
            for j in 0..n {
                let hj: Vec<f32> = (0..batch).map(|i| h[i * stride + j]).collect();
                let w2j: Vec<f32> = (0..outputs).map(|a| w2[a * stride + j]).collect();
                let mut gw2j = vec![7.0f32; outputs];
                let (mut gb1j, mut gw1j) = ([0.0f32], vec![0.0f32; n_in]);
                backward_one_hot(
                    &x, n_in, &hj, 1, &cols, &fresh, &g, &w2j, &mut gw2j, &mut gb1j, &mut gw1j,
                );
                let what = format!("{n_in} inputs, unit {j}");
                assert_eq!(gb1j[0].to_bits(), gb1[j].to_bits(), "{what}: db1");
                for a in 0..outputs {
                    let got = gw2[a * stride + j];
                    assert_eq!(gw2j[a].to_bits(), got.to_bits(), "{what}: dW2[{a}]");
                }
                for k in 0..n_in {
                    let got = gw1[k * stride + j];
                    assert_eq!(gw1j[k].to_bits(), got.to_bits(), "{what}: dW1[{k}]");
                }
            }
            // The pads of dW2 and dW1ᵀ are left as they were.
            assert!(
                gw2.iter()
                    .enumerate()
                    .all(|(i, &v)| i % stride < n || v == 7.0)
            );
            assert!(
                gw1.iter()
                    .enumerate()
                    .all(|(i, &v)| i % stride < n || v.is_nan())
            );
        }
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn vector_reductions_give_the_portable_trees_bits() {
        let mut state = 0x9e37_79b9_u32;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            // Mixed signs and magnitudes, so the order of additions shows in the rounding.
            (state as f32 / u32::MAX as f32 - 0.5) * 10f32.powi((state % 9) as i32 - 4)
        };
        let (avx2, avx512) = (
            is_x86_feature_detected!("avx2"),
            is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx2"),
        );
        let test = "vector_reductions_give_the_portable_trees_bits";
        crate::nn::say_path(test, avx2, "AVX2");
        crate::nn::say_path(test, avx512, "AVX-512F");
        for _ in 0..2000 {
            let acc: [f32; DOT_ACC] = std::array::from_fn(|_| next());
            let tail = next();
            let want = reduce_portable(acc, tail).to_bits();
            // SAFETY: each version runs only where the CPU has its instructions.
            if avx2 {
                assert_eq!(unsafe { tree_x86::reduce_avx2(&acc, tail) }.to_bits(), want);
            }
            if avx512 {
                assert_eq!(
                    unsafe { tree_x86::reduce_avx512(&acc, tail) }.to_bits(),
                    want
                );
            }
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
        dense_row(&b, &w, 50, &[1.0, 2.0], &mut out);
        assert!((out[0] as f64 - (1.0 + want)).abs() < 1e-5);
        let bb: f64 = b.iter().map(|x| (*x as f64).powi(2)).sum();
        // Seven outputs: one group of four and three single dot products, all bit-identical
        // to `dot` (the hidden length 200 also leaves a tail past the last whole block).
        let h: Vec<f32> = (0..200).map(|i| (i as f32 * 0.37).sin()).collect();
        let w7: Vec<f32> = (0..7 * 200).map(|i| (i as f32 * 0.11).cos()).collect();
        let bias7 = [0.5f32, -1.0, 0.0, 2.0, 0.25, -0.75, 1.5];
        let mut out7 = [0.0f32; 7];
        dense_row(&h, &w7, 200, &bias7, &mut out7);
        for o in 0..7 {
            let want = bias7[o] + dot(&w7[o * 200..(o + 1) * 200], &h);
            assert_eq!(out7[o].to_bits(), want.to_bits(), "output {o}");
        }
        // Chosen outputs, in any order and repeated: the same bits as `dense_row`.
        let cols = [6usize, 0, 3, 3, 5, 1];
        let mut picked = [0.0f32; 6];
        dense_row_at(&h, &w7, 200, &bias7, &cols, &mut picked);
        for (k, &c) in cols.iter().enumerate() {
            assert_eq!(picked[k].to_bits(), out7[c].to_bits(), "column {c}");
        }
        assert!((out[1] as f64 - (2.0 + bb)).abs() < 1e-4);
        assert!((sum_of_squares(&b) - bb).abs() < 1e-9);
    }

    #[test]
    fn dense_rows_gives_each_rows_dense_row_bits() {
        // Five rows of 200 values, rows 208 apart (two pairs and a last row), by seven
        // outputs (two triples and one more): every path of `dense_rows`.
        let (n, stride, rows, outputs) = (200, 208, 5, 7);
        let h: Vec<f32> = (0..rows * stride)
            .map(|i| (i as f32 * 0.37).sin())
            .collect();
        let w: Vec<f32> = (0..outputs * stride)
            .map(|i| (i as f32 * 0.11).cos())
            .collect();
        let bias: Vec<f32> = (0..outputs).map(|o| o as f32 * 0.3 - 1.0).collect();
        let mut out = vec![f32::NAN; rows * outputs];
        dense_rows(&h, n, stride, rows, &w, &bias, &mut out);
        for r in 0..rows {
            let mut one = vec![0.0f32; outputs];
            dense_row(&h[r * stride..r * stride + n], &w, stride, &bias, &mut one);
            for o in 0..outputs {
                assert_eq!(
                    out[r * outputs + o].to_bits(),
                    one[o].to_bits(),
                    "row {r}, output {o}"
                );
            }
        }
    }

    #[test]
    fn dense_row_pair_at_gives_each_values_dot_bits() {
        // Two rows of 200 values (three whole 64-value blocks and a tail) by 1 to 10 chosen
        // outputs of 12: whole triples (AVX-512), then the rest row by row.
        let (n, stride, outputs) = (200, 208, 12);
        let h: Vec<f32> = (0..2 * stride).map(|i| (i as f32 * 0.37).sin()).collect();
        let w: Vec<f32> = (0..outputs * stride)
            .map(|i| (i as f32 * 0.11).cos())
            .collect();
        let bias: Vec<f32> = (0..outputs).map(|o| o as f32 * 0.3 - 1.0).collect();
        let (h0, h1) = (&h[..n], &h[stride..stride + n]);
        for count in 1..=10 {
            let cols: Vec<usize> = (0..count).map(|k| (k * 5 + 3) % outputs).collect();
            let (mut out0, mut out1) = (vec![f32::NAN; count], vec![f32::NAN; count]);
            dense_row_pair_at(h0, h1, &w, stride, &bias, &cols, &mut out0, &mut out1);
            for (k, &c) in cols.iter().enumerate() {
                let row = &w[c * stride..c * stride + n];
                for (got, hr) in [(out0[k], h0), (out1[k], h1)] {
                    let want = bias[c] + dot(row, hr);
                    assert_eq!(got.to_bits(), want.to_bits(), "{count} outputs, output {c}");
                }
            }
        }
    }
}
