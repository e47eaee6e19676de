//! A dot product's accumulators and the fixed pairwise tree that sums them: the same additions
//! in the same order in portable code and in AVX2 and AVX-512 registers, so a dot product has
//! the same bits whichever instruction set computed it.

use super::{AVX2, AVX512, LANES};

/// Independent accumulators of a dot product: four registers' worth, so the loop is bound by
/// throughput rather than by the latency of one accumulator.
pub(super) const DOT_ACC: usize = 4 * LANES;

#[inline(always)]
pub(super) fn dot_inline<const ISA: u8>(a: &[f32], b: &[f32]) -> f32 {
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
    reduce::<ISA>(acc, tail)
}

/// The fixed pairwise reduction of [`dot_inline`]'s accumulators: lane `l` adds lane
/// `l + 32`, then `l + 16`, ... then `l + 1`, then the tail. LLVM compiles the portable
/// loop partly to scalar adds through the stack; the AVX2 and AVX-512 versions do the same
/// additions in registers, faster (`docs/performance.md`).
///
/// `ISA` must name an instruction set the calling code was compiled for (a kernel body's own
/// `ISA`, see `kernel!`).
#[inline(always)]
pub(super) fn reduce<const ISA: u8>(acc: [f32; DOT_ACC], tail: f32) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: a kernel body has ISA == AVX512 (AVX2) only in its version compiled for
        // AVX-512F (AVX2), which `kernel!` runs only on a CPU that has it.
        if ISA == AVX512 {
            // SAFETY: as said above, for AVX-512F.
            return unsafe { tree_x86::reduce_avx512(&acc, tail) };
        }
        if ISA == AVX2 {
            // SAFETY: as said above, for AVX2.
            return unsafe { tree_x86::reduce_avx2(&acc, tail) };
        }
    }
    reduce_portable(acc, tail)
}

/// [`reduce`] in portable code: the definition the vector versions follow.
#[inline(always)]
pub(super) fn reduce_portable(mut acc: [f32; DOT_ACC], tail: f32) -> f32 {
    let mut width = DOT_ACC / 2;
    while width > 0 {
        for l in 0..width {
            acc[l] += acc[l + width];
        }
        width /= 2;
    }
    acc[0] + tail
}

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

#[cfg(test)]
mod tests {
    use super::*;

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
        crate::say_path(test, avx2, "AVX2");
        crate::say_path(test, avx512, "AVX-512F");
        for _ in 0..2000 {
            let acc: [f32; DOT_ACC] = std::array::from_fn(|_| next());
            let tail = next();
            let want = reduce_portable(acc, tail).to_bits();
            // SAFETY: each version runs only where the CPU has its instructions.
            if avx2 {
                // SAFETY: this CPU has AVX2 (checked above).
                let got = unsafe { tree_x86::reduce_avx2(&acc, tail) };
                assert_eq!(got.to_bits(), want);
            }
            if avx512 {
                // SAFETY: this CPU has AVX-512F (checked above).
                let got = unsafe { tree_x86::reduce_avx512(&acc, tail) };
                assert_eq!(got.to_bits(), want);
            }
        }
    }
}
