//! A fast, vectorisable `tanh` for the hidden layer.
//!
//! `f32::tanh` calls into libm one element at a time (slower than the matrix products around
//! it; `docs/performance.md`). This is the rational minimax approximation used by
//! Eigen and XLA: an odd degree-13 numerator over an even degree-6 denominator on `[-c, c]`,
//! saturating beyond (at 1 - 2^-23, two ulps below 1). Branch-free, so the compiler
//! vectorises the loop.
//!
//! Error bound (checked by a test over `[-10, 10]` against `f64::tanh`): at most
//! [`MAX_ABS_ERROR`] absolute.

// The coefficients are written as published (Eigen's `generic_fast_tanh_float`).
#![allow(clippy::excessive_precision)]

/// The largest absolute difference from the exact `tanh` over all finite inputs (what the
/// tests check).
#[cfg_attr(not(test), expect(dead_code))]
pub const MAX_ABS_ERROR: f32 = 5e-7;

/// Beyond this, `tanh` rounds to ±1 in `f32`.
const CLAMP: f32 = 7.905_311;

const ALPHA_1: f32 = 4.893_524_6e-3;
const ALPHA_3: f32 = 6.372_619_3e-4;
const ALPHA_5: f32 = 1.485_722_4e-5;
const ALPHA_7: f32 = 5.122_297e-8;
const ALPHA_9: f32 = -8.604_671_5e-11;
const ALPHA_11: f32 = 2.000_188e-13;
const ALPHA_13: f32 = -2.760_768_5e-16;
const BETA_0: f32 = 4.893_525e-3;
const BETA_2: f32 = 2.268_434_6e-3;
const BETA_4: f32 = 1.185_347e-4;
const BETA_6: f32 = 1.198_258_4e-6;

/// `tanh(x)` within [`MAX_ABS_ERROR`]. NaN in, NaN out.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    // Horner's rule with fused multiply-adds (one rounding per step; see `kernels`).
    let mut p = x2.mul_add(ALPHA_13, ALPHA_11);
    p = p.mul_add(x2, ALPHA_9);
    p = p.mul_add(x2, ALPHA_7);
    p = p.mul_add(x2, ALPHA_5);
    p = p.mul_add(x2, ALPHA_3);
    p = p.mul_add(x2, ALPHA_1);
    p *= x;
    let mut q = x2.mul_add(BETA_6, BETA_4);
    q = q.mul_add(x2, BETA_2);
    q = q.mul_add(x2, BETA_0);
    p / q
}

/// [`tanh`] of 16 lanes in AVX-512: the same operations in the same order, so the same bits
/// lane by lane (the clamp's operand order keeps NaN, as `f32::clamp` does).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) fn tanh16(x: std::arch::x86_64::__m512) -> std::arch::x86_64::__m512 {
    use std::arch::x86_64::*;
    let c = _mm512_set1_ps;
    // max(-c, x) and min(c, x) return their second operand when either is NaN.
    let x = _mm512_min_ps(c(CLAMP), _mm512_max_ps(c(-CLAMP), x));
    let x2 = _mm512_mul_ps(x, x);
    let mut p = _mm512_fmadd_ps(x2, c(ALPHA_13), c(ALPHA_11));
    for a in [ALPHA_9, ALPHA_7, ALPHA_5, ALPHA_3, ALPHA_1] {
        p = _mm512_fmadd_ps(p, x2, c(a));
    }
    p = _mm512_mul_ps(p, x);
    let mut q = _mm512_fmadd_ps(x2, c(BETA_6), c(BETA_4));
    q = _mm512_fmadd_ps(q, x2, c(BETA_2));
    q = _mm512_fmadd_ps(q, x2, c(BETA_0));
    _mm512_div_ps(p, q)
}

/// [`tanh`] of 8 lanes in AVX2 (with FMA): the operations of [`tanh16`], so the same bits lane
/// by lane.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(crate) fn tanh8(x: std::arch::x86_64::__m256) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let c = _mm256_set1_ps;
    // max(-c, x) and min(c, x) return their second operand when either is NaN.
    let x = _mm256_min_ps(c(CLAMP), _mm256_max_ps(c(-CLAMP), x));
    let x2 = _mm256_mul_ps(x, x);
    let mut p = _mm256_fmadd_ps(x2, c(ALPHA_13), c(ALPHA_11));
    for a in [ALPHA_9, ALPHA_7, ALPHA_5, ALPHA_3, ALPHA_1] {
        p = _mm256_fmadd_ps(p, x2, c(a));
    }
    p = _mm256_mul_ps(p, x);
    let mut q = _mm256_fmadd_ps(x2, c(BETA_6), c(BETA_4));
    q = _mm256_fmadd_ps(q, x2, c(BETA_2));
    q = _mm256_fmadd_ps(q, x2, c(BETA_0));
    _mm256_div_ps(p, q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stays_within_its_error_bound() {
        let mut worst = 0.0f64;
        let n = 2_000_000;
        for k in 0..=n {
            let x = -10.0 + 20.0 * k as f64 / n as f64;
            let t = tanh(x as f32);
            assert!(t.abs() <= 1.0, "tanh out of range at {x}");
            worst = worst.max((t as f64 - (x as f32 as f64).tanh()).abs());
        }
        assert!(worst <= MAX_ABS_ERROR as f64, "worst error {worst:e}");
        assert_eq!(tanh(0.0), 0.0);
        // Saturated: the fused Horner steps land two ulps short of ±1 (1 - 2^-23).
        assert_eq!(tanh(50.0), 1.0 - f32::EPSILON);
        assert_eq!(tanh(-50.0), -tanh(50.0));
        assert!(tanh(f32::NAN).is_nan());
        // Odd, and monotone on a fine grid up to rounding wobble near saturation.
        let mut last = -1.0f32;
        for k in -4000..=4000 {
            let x = k as f32 / 400.0;
            assert_eq!(tanh(-x), -tanh(x));
            assert!(tanh(x) >= last - MAX_ABS_ERROR, "not monotone at {x}");
            last = tanh(x);
        }
    }

    /// Every 251st bit pattern and the edges, padded with NaN to a multiple of 16.
    #[cfg(target_arch = "x86_64")]
    fn bit_patterns() -> Vec<f32> {
        // Every 251st bit pattern (2^24 of them, over every binade of both signs, NaNs
        // included), then the edges: zeros, infinities, the clamp and its neighbours.
        let mut inputs: Vec<f32> = (0..1u32 << 24)
            .map(|i| f32::from_bits(i.wrapping_mul(251)))
            .collect();
        for x in [0.0f32, f32::INFINITY, f32::MIN_POSITIVE, CLAMP, 1.0, 8.0] {
            // The next value up (a NaN after infinity) and down (below 0: a NaN pattern).
            let (up, down) = (x.to_bits() + 1, x.to_bits().wrapping_sub(1));
            inputs.extend([x, -x, f32::from_bits(up), -f32::from_bits(up)]);
            inputs.push(f32::from_bits(down));
        }
        inputs.resize(inputs.len().next_multiple_of(16), f32::NAN);
        inputs
    }

    #[cfg(target_arch = "x86_64")]
    fn assert_same_bits(x: f32, g: f32) {
        let want = tanh(x);
        assert!(
            g.to_bits() == want.to_bits() || (g.is_nan() && want.is_nan()),
            "tanh of {x:e} = {:#010x} gave {g:e}, tanh gives {want:e}",
            x.to_bits()
        );
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn tanh8_gives_the_bits_of_tanh() {
        use std::arch::x86_64::*;
        let avx2 = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
        crate::say_path("tanh8_gives_the_bits_of_tanh", avx2, "AVX2");
        if !avx2 {
            return;
        }
        for chunk in bit_patterns().chunks_exact(8) {
            let mut got = [0.0f32; 8];
            // SAFETY: the CPU has AVX2 and FMA; 8 values each way.
            unsafe { _mm256_storeu_ps(got.as_mut_ptr(), tanh8(_mm256_loadu_ps(chunk.as_ptr()))) };
            for (&x, g) in chunk.iter().zip(got) {
                assert_same_bits(x, g);
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn tanh16_gives_the_bits_of_tanh() {
        use std::arch::x86_64::*;
        let avx512 = is_x86_feature_detected!("avx512f");
        crate::say_path("tanh16_gives_the_bits_of_tanh", avx512, "AVX-512F");
        if !avx512 {
            return;
        }
        for chunk in bit_patterns().chunks_exact(16) {
            let mut got = [0.0f32; 16];
            // SAFETY: the CPU has AVX-512F; 16 values each way.
            unsafe { _mm512_storeu_ps(got.as_mut_ptr(), tanh16(_mm512_loadu_ps(chunk.as_ptr()))) };
            for (&x, g) in chunk.iter().zip(got) {
                assert_same_bits(x, g);
            }
        }
    }
}
