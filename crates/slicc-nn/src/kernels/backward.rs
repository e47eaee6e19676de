//! The backward pass through one-hot output gradients (one TD error per minibatch row).

use super::{AVX2, AVX512, LANES};

/// Inputs per pass of [`backward_one_hot`]: its first-layer gradient sums stay in registers,
/// one block of units by this many inputs at a time. Eight spilled them to the stack, and P's
/// update ran more than twice as long (`docs/performance.md`).
const BACKWARD_INPUTS: usize = 4;

kernel! {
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
    pub fn backward_one_hot / backward_one_hot_on(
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
    ) = backward_one_hot_body;
}

#[inline(always)]
#[allow(clippy::too_many_arguments)] // the kernel's tensors, named
fn backward_one_hot_body<const ISA: u8>(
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
    let avx512 = ISA == AVX512;
    // In AVX-512 and AVX2, up to eight inputs (P's 8, I's 4) take one pass of explicit blocks
    // with all the sums in registers: for five to eight, instead of two passes that each
    // recompute dz (LLVM does not keep eight inputs' sums in registers by itself; the times
    // are in docs/performance.md), and for all, without the slice version's bounds checks.
    #[cfg(target_arch = "x86_64")]
    if (avx512 || ISA == AVX2) && (1..=8).contains(&n_in) {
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
        // SAFETY: ISA is AVX512 (AVX2) only in the version of this body compiled for
        // AVX-512F (AVX2 and FMA), which runs only on a CPU that has it.
        unsafe { one_pass::<ISA>(&pass, gw2, gb1, gw1_t) };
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
        // One monomorphised pass per input count, so the sums are a fixed set of registers.
        macro_rules! passes {
            ($w:expr) => {
                match width {
                    0 => pass.run::<0, { $w }>(gw2, gb1, gw1_t),
                    1 => pass.run::<1, { $w }>(gw2, gb1, gw1_t),
                    2 => pass.run::<2, { $w }>(gw2, gb1, gw1_t),
                    3 => pass.run::<3, { $w }>(gw2, gb1, gw1_t),
                    BACKWARD_INPUTS => pass.run::<BACKWARD_INPUTS, { $w }>(gw2, gb1, gw1_t),
                    _ => unreachable!("a pass takes at most BACKWARD_INPUTS inputs"),
                }
            };
        }
        if avx512 {
            passes!(4 * LANES)
        } else {
            passes!(LANES)
        }
        k0 += width;
        if k0 >= n_in {
            break;
        }
    }
}

/// [`backward_one_hot`] in one pass over all of `1..=8` inputs, in intrinsics: blocks of
/// registers (`backward_x86` in AVX-512, `backward_avx2` in AVX2), then single registers, then
/// single units.
///
/// # Safety
/// `ISA` is [`AVX512`] or [`AVX2`], and the CPU has its instructions.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn one_pass<const ISA: u8>(
    pass: &BackwardPass,
    gw2: &mut [f32],
    gb1: &mut [f32],
    gw1_t: &mut [f32],
) {
    let n = gb1.len();
    if ISA == AVX512 {
        // Registers per block: 32 units for five to eight inputs (the sums of 64 would not fit
        // the 32 registers), 64 for fewer; then single registers (16 units), then single units.
        let width = if pass.n_in > 4 { 2 * LANES } else { 4 * LANES };
        let (wide, narrow) = (n / width * width, n / LANES * LANES);
        macro_rules! one_pass {
            ($k:literal, $r:literal) => {{
                backward_x86::blocks::<$k, $r>(pass, 0..wide, gw2, gb1, gw1_t);
                backward_x86::blocks::<$k, 1>(pass, wide..narrow, gw2, gb1, gw1_t);
                pass.units::<$k>(narrow..n, gw2, gb1, gw1_t);
            }};
        }
        // SAFETY: the caller's: the CPU has AVX-512F.
        unsafe {
            match pass.n_in {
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
    } else {
        // Two registers (16 units) per block for every input count: for P's eight inputs 18
        // registers of sums, a few spilled, and still faster than one register (measured with
        // `slicc bench --kernels` on an AVX2 EPYC: 32 µs against 38-42, the slice version's two
        // passes 43; I's four inputs 15 µs against 17 for one register and 19 for three, the
        // slice version 22). Then single registers (8 units), then single units.
        let (wide, narrow) = (n / 16 * 16, n / 8 * 8);
        macro_rules! one_pass {
            ($k:literal) => {{
                backward_avx2::blocks::<$k, 2>(pass, 0..wide, gw2, gb1, gw1_t);
                backward_avx2::blocks::<$k, 1>(pass, wide..narrow, gw2, gb1, gw1_t);
                pass.units::<$k>(narrow..n, gw2, gb1, gw1_t);
            }};
        }
        // SAFETY: the caller's: the CPU has AVX2 and FMA.
        unsafe {
            match pass.n_in {
                1 => one_pass!(1),
                2 => one_pass!(2),
                3 => one_pass!(3),
                4 => one_pass!(4),
                5 => one_pass!(5),
                6 => one_pass!(6),
                7 => one_pass!(7),
                _ => one_pass!(8),
            }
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

/// The AVX-512 pass of [`backward_one_hot`] for one to eight inputs.
#[cfg(target_arch = "x86_64")]
mod backward_x86 {
    use std::arch::x86_64::*;

    use super::BackwardPass;
    use crate::kernels::{LANES, rows_of};

    /// [`BackwardPass::blocks`] for all `K` inputs in one pass, `R` registers (`16 R` units)
    /// at a time over `units` (a multiple of `16 R` long), with `dz`, the `K` sums of
    /// `dW1` and the sums of `db1` in registers: the same operations in the same order, so the
    /// same bits. P's 8 inputs take `R = 2` (one register, 16 units, waited on the sums'
    /// latency, measured in `docs/performance.md`), I's 4 take `R = 4`.
    ///
    /// Pointers, with every bound checked once before the loops: the slice version spent
    /// about as many scalar instructions on bounds checks as vector ones on the gradient, and
    /// they share the vector ports.
    ///
    /// Long (about 90 lines) on purpose: one loop nest whose accumulators must stay in
    /// registers across it; split into functions, they would be spilled at each call.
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

/// The AVX2 pass of [`backward_one_hot`] for one to eight inputs: `backward_x86` in 8-lane
/// registers.
#[cfg(target_arch = "x86_64")]
mod backward_avx2 {
    use std::arch::x86_64::*;

    use super::BackwardPass;
    use crate::kernels::rows_of;

    /// [`BackwardPass::blocks`] for all `K` inputs in one pass, `R` registers (`8 R` units) at
    /// a time over `units` (a multiple of `8 R` long), with `dz`, the `K` sums of `dW1` and the
    /// sums of `db1` in registers: the same operations in the same order, so the same bits.
    /// Bounds are checked once before the loops, as in `backward_x86::blocks`. Long for the
    /// same reason as that one: the accumulators stay in registers across one loop nest.
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn blocks<const K: usize, const R: usize>(
        pass: &BackwardPass,
        units: std::ops::Range<usize>,
        gw2: &mut [f32],
        gb1: &mut [f32],
        gw1_t: &mut [f32],
    ) {
        const LANES: usize = 8;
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
        let one = _mm256_set1_ps(1.0);
        let (hp, wp, gwp) = (pass.h.as_ptr(), pass.w2.as_ptr(), gw2.as_mut_ptr());
        for j in units.step_by(width) {
            let mut acc = [[_mm256_setzero_ps(); R]; K];
            let mut acc_b = [_mm256_setzero_ps(); R];
            let rows = pass
                .cols
                .iter()
                .zip(pass.g)
                .zip(pass.fresh)
                .zip(pass.x.chunks_exact(pass.n_in));
            for (i, (((&a, &g), &fresh), xi)) in rows.enumerate() {
                let gi = _mm256_set1_ps(g);
                let xi: &[f32; K] = xi[..K].try_into().expect("K inputs");
                for r in 0..R {
                    let u = j + r * LANES;
                    // SAFETY: row i < batch of h and row a < top of W2 and dW2, units
                    // u..u + 8 <= end, all checked above.
                    unsafe {
                        let hb = _mm256_loadu_ps(hp.add(i * stride + u));
                        let wb = _mm256_loadu_ps(wp.add(a * stride + u));
                        // dz = (g_i W2[a_i]) ⊙ (1 - h²), with 1 - h² in one rounding.
                        let dz =
                            _mm256_mul_ps(_mm256_mul_ps(gi, wb), _mm256_fnmadd_ps(hb, hb, one));
                        let gw = gwp.add(a * stride + u);
                        let sum = if fresh {
                            _mm256_setzero_ps()
                        } else {
                            _mm256_loadu_ps(gw)
                        };
                        _mm256_storeu_ps(gw, _mm256_fmadd_ps(gi, hb, sum));
                        acc_b[r] = _mm256_add_ps(acc_b[r], dz);
                        for k in 0..K {
                            acc[k][r] = _mm256_fmadd_ps(_mm256_set1_ps(xi[k]), dz, acc[k][r]);
                        }
                    }
                }
            }
            for r in 0..R {
                let u = j + r * LANES;
                let store = |v: &mut [f32], x: __m256| {
                    let v: &mut [f32; LANES] = (&mut v[..LANES]).try_into().expect("LANES");
                    // SAFETY: 8 values.
                    unsafe { _mm256_storeu_ps(v.as_mut_ptr(), x) }
                };
                for (k, sums) in acc.iter().enumerate() {
                    store(&mut gw1_t[k * stride + u..], sums[r]);
                }
                store(&mut gb1[u..], acc_b[r]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::{KernelPath, path::for_test};

    #[test]
    fn backward_one_hot_matches_an_f64_reference_for_any_input_count() {
        // 93 units: in AVX-512 a block of 64 (up to four inputs) or two of 32 (more), one of
        // 16 and 13 single units; in AVX2 five blocks of 16, one of 8 and five single units.
        // Output 3 is taken by no row: its dW2 row must be left as it was.
        let (batch, n, outputs) = (5, 93, 4);
        // Up to 8 inputs take AVX-512's one-pass version (64-unit blocks for up to 4, 32 for
        // more), 9 two passes of the slice version.
        let paths = for_test("backward_one_hot_matches_an_f64_reference");
        let counts = [0usize, 1, 2, 3, 4, 5, 6, 7, 8, 9];
        for (path, n_in) in paths
            .into_iter()
            .flat_map(|p| counts.into_iter().map(move |k| (p, k)))
        {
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
            backward_one_hot_on(
                path, &x, n_in, &h, n, &cols, &fresh, &g, &w2, &mut gw2, &mut gb1, &mut gw1,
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
                backward_one_hot_on(
                    KernelPath::Portable,
                    &x,
                    n_in,
                    &hj,
                    1,
                    &cols,
                    &fresh,
                    &g,
                    &w2j,
                    &mut gw2j,
                    &mut gb1j,
                    &mut gw1j,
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
        let paths = for_test("backward_one_hot_with_pads_gives_each_units_bits");
        for (path, n_in) in paths
            .into_iter()
            .flat_map(|p| (1..=8usize).map(move |k| (p, k)))
        {
            let x: Vec<f32> = (0..batch * n_in).map(|i| (i as f32 * 0.9).cos()).collect();
            let h: Vec<f32> = (0..batch * stride).map(|i| value(i, 0.3) * 0.9).collect();
            let w2: Vec<f32> = (0..outputs * stride).map(|i| value(i, 0.7)).collect();
            let cols = [3usize, 0, 3, 1, 4, 0, 3];
            let fresh = [true, true, false, true, true, false, false];
            let g = [0.5f32, -1.5, 0.25, 2.0, -0.75, 1.25, -0.5];
            let mut gw2 = vec![7.0f32; outputs * stride];
            let mut gb1 = vec![f32::NAN; n];
            let mut gw1 = vec![f32::NAN; (n_in - 1) * stride + n];
            backward_one_hot_on(
                path, &x, n_in, &h, stride, &cols, &fresh, &g, &w2, &mut gw2, &mut gb1, &mut gw1,
            );
            for j in 0..n {
                let hj: Vec<f32> = (0..batch).map(|i| h[i * stride + j]).collect();
                let w2j: Vec<f32> = (0..outputs).map(|a| w2[a * stride + j]).collect();
                let mut gw2j = vec![7.0f32; outputs];
                let (mut gb1j, mut gw1j) = ([0.0f32], vec![0.0f32; n_in]);
                backward_one_hot_on(
                    KernelPath::Portable,
                    &x,
                    n_in,
                    &hj,
                    1,
                    &cols,
                    &fresh,
                    &g,
                    &w2j,
                    &mut gw2j,
                    &mut gb1j,
                    &mut gw1j,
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
}
