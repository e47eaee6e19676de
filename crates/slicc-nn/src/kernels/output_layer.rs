//! The output layer's dot products `bias[o] + w[o] · h`: one row ([`dense_row`]), a minibatch
//! ([`dense_rows`]), chosen outputs ([`dense_row_at`], [`dense_row_pair_at`]), every value the
//! bits of one [`dot`].

use super::reduce::{DOT_ACC, dot_inline, reduce};
use super::{AVX2, AVX512};

/// Four dot products `h · w_o` at once, each exactly as [`dot_inline`] computes it (so the
/// results are bit-identical to four [`dot`] calls, so an output's value does not depend
/// on which path computed it): every block of `h` is loaded once for
/// four rows of weights: five loads per four multiply-adds instead of eight.
#[inline(always)]
fn dot4_inline<const ISA: u8>(h: &[f32], w: [&[f32]; 4]) -> [f32; 4] {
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
        reduce::<ISA>(a0, tails[0]),
        reduce::<ISA>(a1, tails[1]),
        reduce::<ISA>(a2, tails[2]),
        reduce::<ISA>(a3, tails[3]),
    ]
}

kernel! {
    /// `a · b` over the common length.
    pub fn dot / dot_on(
        a: &[f32],
        b: &[f32],
    ) -> f32 = dot_body;
}

#[inline(always)]
fn dot_body<const ISA: u8>(a: &[f32], b: &[f32]) -> f32 {
    #[cfg(target_arch = "x86_64")]
    if ISA == AVX2 {
        let n = a.len().min(b.len());
        // SAFETY: ISA is AVX2 only in the version of this body compiled for AVX2 and FMA.
        #[allow(unused_unsafe)]
        return unsafe { dots_avx2::dots::<1, 1, 8>([&a[..n]], [&b[..n]]) }[0][0];
    }
    dot_inline::<ISA>(a, b)
}

kernel! {
    /// `out[o] = bias[o] + w[o] · h` for every output `o` (row `o` of `w` starts at `o * stride`).
    pub fn dense_row / dense_row_on(
        h: &[f32],
        w: &[f32],
        stride: usize,
        bias: &[f32],
        out: &mut [f32],
    ) = dense_row_body;
}

#[inline(always)]
fn dense_row_body<const ISA: u8>(
    h: &[f32],
    w: &[f32],
    stride: usize,
    bias: &[f32],
    out: &mut [f32],
) {
    let outputs = out.len();
    outputs_of_row::<ISA>(h, w, stride, bias, outputs, |k| k, out);
}

kernel! {
    /// [`dense_row`] for `rows` rows of `h` (row `r` starts at `r * stride`, `n` values each) into
    /// `out` (`rows x bias.len()`, packed): each value bit-identical to [`dot`].
    ///
    /// Two rows by three outputs at a time in AVX-512: 24 registers of sums, and per 64 values 8
    /// loads of `h` and 12 of `w` for 24 multiply-adds, where [`dense_row`] loads 20 for 16. The
    /// rest (an odd last row, outputs past a multiple of three; everything in AVX2, whose 16
    /// registers cannot hold the sums) as in [`dense_row`].
    pub fn dense_rows / dense_rows_on(
        h: &[f32],
        n: usize,
        stride: usize,
        rows: usize,
        w: &[f32],
        bias: &[f32],
        out: &mut [f32],
    ) = dense_rows_body;
}

#[inline(always)]
fn dense_rows_body<const ISA: u8>(
    h: &[f32],
    n: usize,
    stride: usize,
    rows: usize,
    w: &[f32],
    bias: &[f32],
    out: &mut [f32],
) {
    let avx512 = ISA == AVX512;
    let outputs = bias.len();
    debug_assert!(stride >= n && out.len() >= rows * outputs);
    let h_row = |r: usize| &h[r * stride..r * stride + n];
    let w_row = |o: usize| &w[o * stride..o * stride + n];
    #[cfg(target_arch = "x86_64")]
    if ISA == AVX2 {
        // SAFETY: ISA is AVX2 only in the version of this body compiled for AVX2 and FMA.
        unsafe { dense_rows_avx2(h, n, stride, rows, w, bias, out) };
        return;
    }
    let (pairs, triples) = if avx512 {
        (rows / 2, outputs / 3)
    } else {
        (0, 0)
    };
    for t in 0..triples {
        for p in 0..pairs {
            let (r0, r1) = (2 * p, 2 * p + 1);
            let o = 3 * t;
            let d = dot2x3_inline::<ISA>(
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
            outputs_of_row::<ISA>(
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
        outputs_of_row::<ISA>(h_row(r), w, stride, bias, outputs, |k| k, y);
    }
}

/// [`dense_rows`] in AVX2.
///
/// # Safety
/// The CPU has AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn dense_rows_avx2(
    h: &[f32],
    n: usize,
    stride: usize,
    rows: usize,
    w: &[f32],
    bias: &[f32],
    out: &mut [f32],
) {
    let outputs = bias.len();
    let h_row = |r: usize| &h[r * stride..r * stride + n];
    let w_row = |o: usize| &w[o * stride..o * stride + n];
    // Two rows by two outputs at a time (`dots_avx2`), then an odd last output for both
    // rows, then an odd last row as in `dense_row`.
    for p in 0..rows / 2 {
        let (r0, r1) = (2 * p, 2 * p + 1);
        let hs = [h_row(r0), h_row(r1)];
        for q in 0..outputs / 2 {
            let o = 2 * q;
            // SAFETY: the caller's: the CPU has AVX2 and FMA.
            let d = unsafe { dots_avx2::dots::<2, 2, 2>(hs, [w_row(o), w_row(o + 1)]) };
            for (r, dr) in [r0, r1].into_iter().zip(d) {
                for k in 0..2 {
                    out[r * outputs + o + k] = bias[o + k] + dr[k];
                }
            }
        }
        if outputs % 2 == 1 {
            let o = outputs - 1;
            // SAFETY: as above.
            let d = unsafe { dots_avx2::dots::<2, 1, 4>(hs, [w_row(o)]) };
            out[r0 * outputs + o] = bias[o] + d[0][0];
            out[r1 * outputs + o] = bias[o] + d[1][0];
        }
    }
    if rows % 2 == 1 {
        let r = rows - 1;
        let y = &mut out[r * outputs..(r + 1) * outputs];
        outputs_of_row::<AVX2>(h_row(r), w, stride, bias, outputs, |k| k, y);
    }
}

/// Six dot products, rows `h[0..2]` by weight rows `w[0..3]`, each exactly as [`dot_inline`]
/// computes it: every block of a row of `h` is loaded once for three weight rows and every
/// block of a weight row once for two rows of `h`.
#[inline(always)]
fn dot2x3_inline<const ISA: u8>(h: [&[f32]; 2], w: [&[f32]; 3]) -> [[f32; 3]; 2] {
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
    std::array::from_fn(|i| std::array::from_fn(|o| reduce::<ISA>(acc[i][o], tails[i][o])))
}

kernel! {
    /// `out[k] = bias[c] + w[c] · h` for the outputs `c = cols[k]` only (row `c` of `w` starts at
    /// `c * stride`), four at a time as in [`dense_row`]: each value bit-identical to [`dot`].
    pub fn dense_row_at / dense_row_at_on(
        h: &[f32],
        w: &[f32],
        stride: usize,
        bias: &[f32],
        cols: &[usize],
        out: &mut [f32],
    ) = dense_row_at_body;
}

#[inline(always)]
fn dense_row_at_body<const ISA: u8>(
    h: &[f32],
    w: &[f32],
    stride: usize,
    bias: &[f32],
    cols: &[usize],
    out: &mut [f32],
) {
    debug_assert!(cols.len() <= out.len());
    outputs_of_row::<ISA>(h, w, stride, bias, cols.len(), |k| cols[k], out);
}

kernel! {
    /// [`dense_row_at`] for two rows `h0` and `h1` that need the same outputs `cols`, into `out0`
    /// and `out1`: three outputs by both rows at a time in AVX-512 (as [`dense_rows`] does), the
    /// rest as [`dense_row_at`]. Each value bit-identical to [`dot`].
    pub fn dense_row_pair_at / dense_row_pair_at_on(
        h0: &[f32],
        h1: &[f32],
        w: &[f32],
        stride: usize,
        bias: &[f32],
        cols: &[usize],
        out0: &mut [f32],
        out1: &mut [f32],
    ) = dense_row_pair_at_body;
}

#[inline(always)]
#[allow(clippy::too_many_arguments)] // the kernel's tensors, named
fn dense_row_pair_at_body<const ISA: u8>(
    h0: &[f32],
    h1: &[f32],
    w: &[f32],
    stride: usize,
    bias: &[f32],
    cols: &[usize],
    out0: &mut [f32],
    out1: &mut [f32],
) {
    let avx512 = ISA == AVX512;
    let n = h0.len();
    debug_assert!(h1.len() == n && stride >= n);
    let w_row = |c: usize| &w[c * stride..c * stride + n];
    #[cfg(target_arch = "x86_64")]
    if ISA == AVX2 {
        // Both rows by two outputs at a time (`dots_avx2`), then an odd last one.
        for q in 0..cols.len() / 2 {
            let c = [cols[2 * q], cols[2 * q + 1]];
            // SAFETY: ISA is AVX2 only in the version compiled for AVX2 and FMA.
            #[allow(unused_unsafe)]
            let d = unsafe { dots_avx2::dots::<2, 2, 2>([h0, h1], c.map(w_row)) };
            for k in 0..2 {
                out0[2 * q + k] = bias[c[k]] + d[0][k];
                out1[2 * q + k] = bias[c[k]] + d[1][k];
            }
        }
        if cols.len() % 2 == 1 {
            let (k, c) = (cols.len() - 1, cols[cols.len() - 1]);
            // SAFETY: as above.
            #[allow(unused_unsafe)]
            let d = unsafe { dots_avx2::dots::<2, 1, 4>([h0, h1], [w_row(c)]) };
            out0[k] = bias[c] + d[0][0];
            out1[k] = bias[c] + d[1][0];
        }
        return;
    }
    let triples = if avx512 { cols.len() / 3 } else { 0 };
    for t in 0..triples {
        let c = [cols[3 * t], cols[3 * t + 1], cols[3 * t + 2]];
        let d = dot2x3_inline::<ISA>([h0, h1], c.map(w_row));
        for k in 0..3 {
            out0[3 * t + k] = bias[c[k]] + d[0][k];
            out1[3 * t + k] = bias[c[k]] + d[1][k];
        }
    }
    let done = 3 * triples;
    let rest = &cols[done..];
    for (h, out) in [(h0, &mut out0[done..]), (h1, &mut out1[done..])] {
        outputs_of_row::<ISA>(h, w, stride, bias, rest.len(), |k| rest[k], out);
    }
}

/// `out[k] = bias[c] + w[c] · h` for `c = col(k)`, `k < count`: four outputs per load of `h`
/// ([`dot4_inline`]), the rest one at a time, each bit-identical to [`dot`].
#[inline(always)]
fn outputs_of_row<const ISA: u8>(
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
    #[cfg(target_arch = "x86_64")]
    if ISA == AVX2 {
        // Four outputs per pass over `h` (`dots_avx2`), then one at a time.
        for q in 0..count / 4 {
            let c: [usize; 4] = std::array::from_fn(|k| col(4 * q + k));
            // SAFETY: ISA is AVX2 only in the version compiled for AVX2 and FMA.
            #[allow(unused_unsafe)]
            let d = unsafe { dots_avx2::dots::<1, 4, 2>([h], c.map(row)) };
            for k in 0..4 {
                out[4 * q + k] = bias[c[k]] + d[0][k];
            }
        }
        for k in count / 4 * 4..count {
            // SAFETY: as above.
            #[allow(unused_unsafe)]
            let d = unsafe { dots_avx2::dots::<1, 1, 8>([h], [row(col(k))]) };
            out[k] = bias[col(k)] + d[0][0];
        }
        return;
    }
    let quads = count / 4;
    for q in 0..quads {
        let c: [usize; 4] = std::array::from_fn(|k| col(4 * q + k));
        let d = dot4_inline::<ISA>(h, c.map(row));
        for k in 0..4 {
            out[4 * q + k] = bias[c[k]] + d[k];
        }
    }
    for k in 4 * quads..count {
        out[k] = bias[col(k)] + dot_inline::<ISA>(row(col(k)), h);
    }
}

/// The output layer's dot products in AVX2: several at once, with every loaded vector used
/// for more than one product where the shapes allow.
#[cfg(target_arch = "x86_64")]
mod dots_avx2 {
    use std::arch::x86_64::*;

    use crate::kernels::AVX2;
    use crate::kernels::reduce::{DOT_ACC, reduce};

    /// The `R x O` dot products `h[r] · w[o]` (all of one length), each the bits of
    /// [`super::dot`]: lane `l` of its [`DOT_ACC`] accumulators sums the products of the
    /// elements `l`, `l + 64`, ... in order, then the tail's products follow in one scalar
    /// chain, then the fixed tree sums them ([`reduce`]).
    ///
    /// Only the order of each lane's own sum matters, so the 64 lanes are taken `8 Q` at a time
    /// (`8 / Q` passes over the vectors): `R O Q` registers of sums fit AVX2's 16 beside the
    /// loaded vectors, where all 64 lanes of four products (32 registers) spilled. Each vector
    /// of `h` then serves `O` products and each of `w` serves `R`. `R O Q` should be at least 8,
    /// so that enough sums are in flight to cover the multiply-add's latency.
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn dots<const R: usize, const O: usize, const Q: usize>(
        h: [&[f32]; R],
        w: [&[f32]; O],
    ) -> [[f32; O]; R] {
        const { assert!(Q > 0 && (DOT_ACC / 8).is_multiple_of(Q)) };
        let n = h[0].len();
        assert!(
            h.iter().all(|x| x.len() == n) && w.iter().all(|x| x.len() == n),
            "dots of one length"
        );
        let blocks = n / DOT_ACC;
        let (hp, wp) = (h.map(<[f32]>::as_ptr), w.map(<[f32]>::as_ptr));
        let mut acc = [[[0.0f32; DOT_ACC]; O]; R];
        for pass in 0..DOT_ACC / (8 * Q) {
            let lane0 = pass * 8 * Q;
            let mut sums = [[[_mm256_setzero_ps(); Q]; O]; R];
            for c in 0..blocks {
                let at = c * DOT_ACC + lane0;
                // SAFETY: at + 8 Q <= blocks * 64 <= n, the length of every row.
                unsafe {
                    let hv: [[__m256; Q]; R] = std::array::from_fn(|r| {
                        std::array::from_fn(|q| _mm256_loadu_ps(hp[r].add(at + 8 * q)))
                    });
                    for o in 0..O {
                        for q in 0..Q {
                            let wv = _mm256_loadu_ps(wp[o].add(at + 8 * q));
                            for r in 0..R {
                                sums[r][o][q] = _mm256_fmadd_ps(hv[r][q], wv, sums[r][o][q]);
                            }
                        }
                    }
                }
            }
            for r in 0..R {
                for o in 0..O {
                    for q in 0..Q {
                        let lanes = &mut acc[r][o][lane0 + 8 * q..lane0 + 8 * q + 8];
                        // SAFETY: 8 values.
                        unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), sums[r][o][q]) };
                    }
                }
            }
        }
        std::array::from_fn(|r| {
            std::array::from_fn(|o| {
                let mut tail = 0.0f32;
                for i in blocks * DOT_ACC..n {
                    tail = h[r][i].mul_add(w[o][i], tail);
                }
                reduce::<AVX2>(acc[r][o], tail)
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::sum_of_squares;
    use crate::kernels::{KernelPath, path::for_test};

    #[test]
    fn dot_and_dense_row_match_naive_sums() {
        for path in for_test("dot_and_dense_row_match_naive_sums") {
            let a: Vec<f32> = (0..50).map(|i| (i as f32).sin()).collect();
            let b: Vec<f32> = (0..50).map(|i| (i as f32 * 0.3).cos()).collect();
            let want: f64 = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (*x as f64) * (*y as f64))
                .sum();
            assert!((dot_on(path, &a, &b) as f64 - want).abs() < 1e-5);
            let mut out = [0.0; 2];
            let w = [a.clone(), b.clone()].concat();
            dense_row_on(path, &b, &w, 50, &[1.0, 2.0], &mut out);
            assert!((out[0] as f64 - (1.0 + want)).abs() < 1e-5);
            let bb: f64 = b.iter().map(|x| (*x as f64).powi(2)).sum();
            // Seven outputs: one group of four and three single dot products, all bit-identical
            // to `dot` (the hidden length 200 also leaves a tail past the last whole block).
            let h: Vec<f32> = (0..200).map(|i| (i as f32 * 0.37).sin()).collect();
            let w7: Vec<f32> = (0..7 * 200).map(|i| (i as f32 * 0.11).cos()).collect();
            let bias7 = [0.5f32, -1.0, 0.0, 2.0, 0.25, -0.75, 1.5];
            let mut out7 = [0.0f32; 7];
            dense_row_on(path, &h, &w7, 200, &bias7, &mut out7);
            for o in 0..7 {
                let want = bias7[o] + dot_on(KernelPath::Portable, &w7[o * 200..(o + 1) * 200], &h);
                assert_eq!(out7[o].to_bits(), want.to_bits(), "output {o}");
            }
            // Chosen outputs, in any order and repeated: the same bits as `dense_row`.
            let cols = [6usize, 0, 3, 3, 5, 1];
            let mut picked = [0.0f32; 6];
            dense_row_at_on(path, &h, &w7, 200, &bias7, &cols, &mut picked);
            for (k, &c) in cols.iter().enumerate() {
                assert_eq!(picked[k].to_bits(), out7[c].to_bits(), "column {c}");
            }
            assert!((out[1] as f64 - (2.0 + bb)).abs() < 1e-4);
            assert!((sum_of_squares(&b) - bb).abs() < 1e-9);
        }
    }

    #[test]
    fn dense_rows_gives_each_rows_dense_row_bits() {
        for path in for_test("dense_rows_gives_each_rows_dense_row_bits") {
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
            dense_rows_on(path, &h, n, stride, rows, &w, &bias, &mut out);
            for r in 0..rows {
                let mut one = vec![0.0f32; outputs];
                dense_row_on(
                    KernelPath::Portable,
                    &h[r * stride..r * stride + n],
                    &w,
                    stride,
                    &bias,
                    &mut one,
                );
                for o in 0..outputs {
                    assert_eq!(
                        out[r * outputs + o].to_bits(),
                        one[o].to_bits(),
                        "row {r}, output {o}"
                    );
                }
            }
        }
    }

    #[test]
    fn dense_row_pair_at_gives_each_values_dot_bits() {
        for path in for_test("dense_row_pair_at_gives_each_values_dot_bits") {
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
                dense_row_pair_at_on(path, h0, h1, &w, stride, &bias, &cols, &mut out0, &mut out1);
                for (k, &c) in cols.iter().enumerate() {
                    let row = &w[c * stride..c * stride + n];
                    for (got, hr) in [(out0[k], h0), (out1[k], h1)] {
                        let want = bias[c] + dot_on(KernelPath::Portable, row, hr);
                        assert_eq!(got.to_bits(), want.to_bits(), "{count} outputs, output {c}");
                    }
                }
            }
        }
    }
}
