//! The first layer and its tanh over a minibatch, `tanh(bias + x W1ᵀ)`.

use super::{AVX2, AVX512, LANES};
use crate::tanh::tanh;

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

kernel! {
    /// The first layer for a batch: `out[r][j] = tanh(bias[j] + Σ_k x[r][k] w_t[k][j])` for
    /// `bias.len()` units, where `x` is `rows x n_in` (packed), `w_t` input-major (row `k` starts
    /// at `k * stride`) and row `r` of `out` starts at `r * stride`.
    ///
    /// Weights stay put while the rows go by: for I's 4 and P's 8 inputs each block of units loads
    /// its weight vectors and bias into registers once and runs every row through them, where a
    /// row at a time read all of `W1ᵀ` (33 KiB for P) once per row. In AVX-512 that loop is
    /// written with intrinsics, two rows at a time (`first_x86`), and in AVX2 for one to eight
    /// inputs, two registers per block (`first_avx2`); the gains are measured in
    /// `docs/performance.md`. Each unit's operations are those of `dense_tanh_row_any`, in the
    /// same order, so the bits are the same whatever the path.
    pub fn dense_tanh_rows / dense_tanh_rows_on(
        x: &[f32],
        n_in: usize,
        w_t: &[f32],
        stride: usize,
        bias: &[f32],
        out: &mut [f32],
    ) = dense_tanh_rows_body;
}

#[inline(always)]
fn dense_tanh_rows_body<const ISA: u8>(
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
    // SAFETY (the intrinsics arms): ISA is AVX512 (AVX2) only in the version of this body
    // compiled for AVX-512F (AVX2 and FMA), which runs only on a CPU that has it.
    #[cfg(target_arch = "x86_64")]
    #[allow(unused_unsafe)]
    match (n_in, ISA) {
        // SAFETY: this arm is compiled into the AVX-512F version only (see above).
        (4, AVX512) => return unsafe { first_x86::rows::<4>(x, w_t, stride, bias, out, rows) },
        // SAFETY: as the arm above.
        (8, AVX512) => return unsafe { first_x86::rows::<8>(x, w_t, stride, bias, out, rows) },
        (1..=8, AVX2) => {
            macro_rules! avx2 {
                ($($k:literal)*) => {
                    match n_in {
                        // SAFETY: this arm is compiled into the AVX2 and FMA version only.
                        $($k => unsafe { first_avx2::rows::<$k>(x, w_t, stride, bias, out, rows) },)*
                        _ => unreachable!("1 to 8 inputs"),
                    }
                };
            }
            return avx2!(1 2 3 4 5 6 7 8);
        }
        _ => {}
    }
    // The portable version (and AVX-512's for other input counts). In AVX2's 16 registers,
    // eight weight vectors of 8 lanes, not 16.
    match n_in {
        4 => dense_tanh_rows_fixed::<4, LANES>(x, w_t, stride, bias, out, rows),
        8 => dense_tanh_rows_fixed::<8, { LANES / 2 }>(x, w_t, stride, bias, out, rows),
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
pub(super) fn dense_tanh_rows_from(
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

/// The AVX-512 version of [`dense_tanh_rows`] for four and eight inputs.
#[cfg(target_arch = "x86_64")]
mod first_x86 {
    use std::arch::x86_64::*;

    use super::dense_tanh_rows_from;
    use crate::kernels::{LANES, rows_of};
    use crate::tanh::tanh16;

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

/// The AVX2 version of [`dense_tanh_rows`] for one to eight inputs.
#[cfg(target_arch = "x86_64")]
mod first_avx2 {
    use std::arch::x86_64::*;

    use super::dense_tanh_rows_from;
    use crate::kernels::rows_of;
    use crate::tanh::tanh8;

    /// [`super::dense_tanh_rows`] for `K` inputs, the AVX-512 version's loop (`first_x86`) in
    /// 8-lane registers: each block of `W1ᵀ` and the bias in registers while the rows pass,
    /// the operations of `dense_tanh_row_any` in its order (the same bits). Blocks of
    /// `B` registers (`8 B` units) by `R` rows: see [`rows`].
    #[target_feature(enable = "avx2,fma")]
    fn rows_by<const K: usize, const B: usize, const R: usize>(
        x: &[f32],
        w_t: &[f32],
        stride: usize,
        bias: &[f32],
        out: &mut [f32],
        rows: usize,
    ) {
        let h = bias.len();
        let units = 8 * B;
        let blocks = h / units;
        // Every access below is inside these bounds (as in `first_x86::rows`).
        assert!(x.len() / K.max(1) >= rows, "x has a row per output row");
        assert!(
            stride >= h && rows_of(out.len(), h, stride) >= rows,
            "out holds its rows"
        );
        assert!(rows_of(w_t.len(), h, stride) >= K, "W1ᵀ has K rows");
        let (xp, wp, bp, op) = (x.as_ptr(), w_t.as_ptr(), bias.as_ptr(), out.as_mut_ptr());
        for c in 0..blocks {
            let o = c * units;
            // SAFETY: units `o..o + 8 B <= h` of rows `k < K` of `W1ᵀ`, and of the bias.
            let (w, b) = unsafe {
                let w: [[__m256; B]; K] = std::array::from_fn(|k| {
                    std::array::from_fn(|j| _mm256_loadu_ps(wp.add(k * stride + o + 8 * j)))
                });
                let b: [__m256; B] = std::array::from_fn(|j| _mm256_loadu_ps(bp.add(o + 8 * j)));
                (w, b)
            };
            let mut r = 0;
            while r + R <= rows {
                // SAFETY: rows r..r + R <= rows of `x` and `out`, units o..o + 8 B <= h.
                unsafe {
                    tanh_block::<K, B, R>(xp.add(r * K), &w, &b, op.add(r * stride + o), stride)
                };
                r += R;
            }
            while r < rows {
                // SAFETY: row r < rows, as above.
                unsafe {
                    tanh_block::<K, B, 1>(xp.add(r * K), &w, &b, op.add(r * stride + o), stride)
                };
                r += 1;
            }
        }
        dense_tanh_rows_from(blocks * units, x, K, w_t, stride, bias, out, rows);
    }

    /// [`rows_by`] with the block shape measured fastest for `K` inputs.
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn rows<const K: usize>(
        x: &[f32],
        w_t: &[f32],
        stride: usize,
        bias: &[f32],
        out: &mut [f32],
        rows: usize,
    ) {
        // Two registers (16 units) per block; for four inputs two rows at a time as well
        // (10 registers of weights and bias, 4 of sums). Measured with `slicc bench --kernels`
        // on an AVX2 EPYC, over one register by one to four rows and two by one or two rows:
        // eight inputs 41 µs (one register by one row: 54, by two: 51, the slice version 59),
        // four inputs 32 µs (33-39; slice 35), one input 24 µs (25-29; slice 27).
        if K == 4 {
            rows_by::<K, 2, 2>(x, w_t, stride, bias, out, rows)
        } else {
            rows_by::<K, 2, 1>(x, w_t, stride, bias, out, rows)
        }
    }

    /// `R` rows of one block of `B` registers:
    /// `out[i * stride..][..8 B] = tanh(b + Σ_k x[i K + k] w[k])`.
    ///
    /// # Safety
    /// `x` points to `R * K` values and `out` to `R` rows of `8 B`, `stride` apart.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn tanh_block<const K: usize, const B: usize, const R: usize>(
        x: *const f32,
        w: &[[__m256; B]; K],
        b: &[__m256; B],
        out: *mut f32,
        stride: usize,
    ) {
        let mut a = [*b; R];
        for (k, wk) in w.iter().enumerate() {
            for (i, ai) in a.iter_mut().enumerate() {
                // SAFETY: value k of row i < R of `x`.
                let xi = _mm256_set1_ps(unsafe { *x.add(i * K + k) });
                for j in 0..B {
                    ai[j] = _mm256_fmadd_ps(xi, wk[j], ai[j]);
                }
            }
        }
        for (i, ai) in a.iter().enumerate() {
            for (j, aij) in ai.iter().enumerate() {
                // SAFETY: row i < R of `out`, register j < B of the block.
                unsafe { _mm256_storeu_ps(out.add(i * stride + 8 * j), tanh8(*aij)) };
            }
        }
    }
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
        let cases = [1usize, 2, 3].map(|rows| [0usize, 1, 3, 4, 5, 8, 9].map(|n_in| (rows, n_in)));
        let paths = crate::kernels::path::for_test("dense_tanh_rows_matches_the_definition");
        for (path, (rows, n_in)) in paths
            .into_iter()
            .flat_map(|p| cases.into_iter().flatten().map(move |c| (p, c)))
        {
            let x: Vec<f32> = (0..rows * n_in)
                .map(|k| (k as f32 * 1.3).sin() * 2.0)
                .collect();
            let w: Vec<f32> = (0..n_in * stride)
                .map(|i| ((i * 7) % 11) as f32 / 11.0 - 0.5)
                .collect();
            let b: Vec<f32> = (0..h).map(|j| j as f32 * 0.01).collect();
            let mut out = vec![f32::NAN; rows * stride];
            dense_tanh_rows_on(path, &x, n_in, &w, stride, &b, &mut out);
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
                        assert_eq!(
                            a.to_bits(),
                            c.to_bits(),
                            "{path}: {n_in} inputs, row {r}, unit {j}"
                        );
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
                        "{path}: {n_in} inputs, row {r}, unit {j}"
                    );
                    assert_eq!(
                        got.to_bits(),
                        one[j].to_bits(),
                        "{path}: {n_in} inputs, row {r}, unit {j}"
                    );
                }
            }
        }
    }
}
