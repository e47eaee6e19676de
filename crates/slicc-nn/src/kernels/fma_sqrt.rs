//! A correctly rounded square root on the multiply-add units, for Adam in AVX-512.
//!
//! Adam's update takes a square root and a division per parameter, and on x86 both run on
//! one divider that is not pipelined for 512-bit vectors: they bound Adam, whose other work
//! needs a fraction of their time (`docs/performance.md`). This square
//! root starts from the hardware's 14-bit reciprocal square root estimate and refines it with
//! multiply-adds (Goldschmidt's iteration, then a final correction from the exact residual
//! `v - s²`), leaving the divider to the division alone.
//!
//! It returns the same bits as `f32::sqrt` (IEEE 754, correctly rounded) for every one of the
//! 2³² inputs: `matches_the_ieee_square_root_on_every_input` checks them all. So Adam's results
//! do not change with this kernel, nor between machines with and without AVX-512.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

#[cfg(target_arch = "x86_64")]
use super::AdamStep;

/// `sqrt(v)` in each lane, bit-identical to `_mm512_sqrt_ps` (and `f32::sqrt`) for every input
/// except NaN, where both give some NaN.
///
/// # Safety
/// Outside code compiled for AVX-512F, callers must check that the CPU has it.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f")]
pub fn sqrt16(v: __m512) -> __m512 {
    let half = _mm512_set1_ps(0.5);
    // y ≈ 1/√v within 2⁻¹⁴ (relative); s ≈ √v and h ≈ 1/(2√v) to the same accuracy.
    let y = _mm512_rsqrt14_ps(v);
    let s = _mm512_mul_ps(v, y);
    let h = _mm512_mul_ps(y, half);
    // One Goldschmidt step: e = 1/2 - s h, then s and h to about 2⁻²⁸. (With h left at 2⁻¹⁴,
    // about one input in 10⁵ rounds the other way.)
    let e = _mm512_fnmadd_ps(s, h, half);
    let s = _mm512_fmadd_ps(s, e, s);
    let h = _mm512_fmadd_ps(h, e, h);
    // The residual v - s² in one rounding, and the correction s + r h rounded once.
    let r = _mm512_fnmadd_ps(s, s, v);
    let s = _mm512_fmadd_ps(r, h, s);
    // Lanes outside [2⁻⁶⁴, ∞) (as bits: zero, tiny values whose residual would underflow,
    // negatives, infinity, NaN) take the divider's root. In Adam that is v = 0: the pads, and
    // rows of W2 no action has touched yet.
    let offset = _mm512_sub_epi32(_mm512_castps_si512(v), _mm512_set1_epi32(0x1f80_0000));
    let usual = _mm512_cmplt_epu32_mask(offset, _mm512_set1_epi32(0x7f80_0000 - 0x1f80_0000));
    if usual == 0xffff {
        s
    } else {
        _mm512_mask_sqrt_ps(s, !usual, v)
    }
}

/// Adam over a parameter vector exactly as `kernels::adam` defines it, 16 parameters at a time
/// with [`sqrt16`]; the last `n % 16` by `kernels::adam_portable`.
///
/// # Safety
/// The CPU must have AVX-512F. All four slices must have the same length.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub unsafe fn adam16(params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32], s: AdamStep) {
    assert_eq!(grads.len(), params.len(), "a gradient per parameter");
    adam16_any::<true>(params, grads, m, v, s);
    let done = params.len() / 16 * 16;
    super::adam_portable(
        &mut params[done..],
        &grads[done..],
        &mut m[done..],
        &mut v[done..],
        s,
    );
}

/// [`adam16`] for a zero gradient, which it does not read: `kernels::adam_no_grad`.
///
/// # Safety
/// The CPU must have AVX-512F. All three slices must have the same length.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub unsafe fn adam16_no_grad(params: &mut [f32], m: &mut [f32], v: &mut [f32], s: AdamStep) {
    adam16_any::<false>(params, &[], m, v, s);
    let done = params.len() / 16 * 16;
    super::adam_no_grad_portable(&mut params[done..], &mut m[done..], &mut v[done..], s);
}

/// The whole 16-value blocks of [`adam16`] (`GRAD`) or [`adam16_no_grad`], where the
/// gradient's terms `(1 - β1) g` and `(1 - β2) g g` are `+0` and `grads` is not read.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn adam16_any<const GRAD: bool>(
    params: &mut [f32],
    grads: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    s: AdamStep,
) {
    let n = params.len();
    assert!(m.len() == n && v.len() == n && (!GRAD || grads.len() == n));
    let AdamStep {
        beta1,
        beta2,
        step_size,
        inv_bias2_sqrt,
        eps,
    } = s;
    let (b1, b2) = (_mm512_set1_ps(beta1), _mm512_set1_ps(beta2));
    let (c1, c2) = (_mm512_set1_ps(1.0 - beta1), _mm512_set1_ps(1.0 - beta2));
    let (step, inv, eps16) = (
        _mm512_set1_ps(step_size),
        _mm512_set1_ps(inv_bias2_sqrt),
        _mm512_set1_ps(eps),
    );
    let blocks = n / 16;
    let (pp, gp, mp, vp) = (
        params.as_mut_ptr(),
        grads.as_ptr(),
        m.as_mut_ptr(),
        v.as_mut_ptr(),
    );
    for c in 0..blocks {
        let o = c * 16;
        // SAFETY: o + 16 <= n, and each slice read holds n values (`grads` only if GRAD).
        unsafe {
            // m ← β1 m + (1 - β1) g ;  v ← β2 v + ((1 - β2) g) g
            let (gm, gv) = if GRAD {
                let g = _mm512_loadu_ps(gp.add(o));
                (_mm512_mul_ps(c1, g), _mm512_mul_ps(_mm512_mul_ps(c2, g), g))
            } else {
                (_mm512_setzero_ps(), _mm512_setzero_ps())
            };
            let m1 = _mm512_fmadd_ps(b1, _mm512_loadu_ps(mp.add(o)), gm);
            let v1 = _mm512_fmadd_ps(b2, _mm512_loadu_ps(vp.add(o)), gv);
            _mm512_storeu_ps(mp.add(o), m1);
            _mm512_storeu_ps(vp.add(o), v1);
            // p ← p - (step m) / (√v · inv + ε)
            let denom = _mm512_fmadd_ps(sqrt16(v1), inv, eps16);
            let delta = _mm512_div_ps(_mm512_mul_ps(step, m1), denom);
            let p = _mm512_sub_ps(_mm512_loadu_ps(pp.add(o)), delta);
            _mm512_storeu_ps(pp.add(o), p);
        }
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    /// Inputs among the 2³² bit patterns where [`sqrt16`] and the IEEE root differ (both NaN
    /// counts as equal), and the first of them.
    #[target_feature(enable = "avx512f")]
    fn mismatches() -> (u64, Option<u32>) {
        let (mut wrong, mut first) = (0u64, None);
        let lanes = _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
        for hi in 0..(1u32 << 28) {
            let bits = _mm512_or_si512(_mm512_set1_epi32((hi << 4) as i32), lanes);
            let v = _mm512_castsi512_ps(bits);
            let (got, want) = (sqrt16(v), _mm512_sqrt_ps(v));
            let same = _mm512_cmpeq_epi32_mask(_mm512_castps_si512(got), _mm512_castps_si512(want))
                | (_mm512_cmp_ps_mask::<_CMP_UNORD_Q>(got, got)
                    & _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(want, want));
            if same != 0xffff {
                wrong += u64::from((!same).count_ones());
                first.get_or_insert((hi << 4) | (!same).trailing_zeros());
            }
        }
        (wrong, first)
    }

    #[test]
    fn matches_the_ieee_square_root_on_every_input() {
        let avx512 = is_x86_feature_detected!("avx512f");
        crate::say_path(
            "matches_the_ieee_square_root_on_every_input",
            avx512,
            "AVX-512F",
        );
        if !avx512 {
            return;
        }
        // SAFETY: the CPU has AVX-512F.
        let (wrong, first) = unsafe { mismatches() };
        let first = first.unwrap_or(0);
        assert_eq!(
            wrong,
            0,
            "{wrong} inputs differ, the first {first:#010x} ({:e})",
            f32::from_bits(first)
        );
    }

    #[test]
    fn adam16_matches_the_portable_kernel_bit_for_bit() {
        let avx512 = is_x86_feature_detected!("avx512f");
        crate::say_path(
            "adam16_matches_the_portable_kernel_bit_for_bit",
            avx512,
            "AVX-512F",
        );
        if !avx512 {
            return;
        }
        // 1000 parameters (a 8-value tail), gradients over many magnitudes and both signs,
        // twenty steps so the moments carry history.
        let n = 1000;
        let mut next = super::super::adam_test_values();
        let mut p: Vec<f32> = (0..n).map(|_| next()).collect();
        let (mut m, mut v) = (vec![0.0f32; n], vec![0.0f32; n]);
        let (mut p2, mut m2, mut v2) = (p.clone(), m.clone(), v.clone());
        for t in 1..=20 {
            let g: Vec<f32> = (0..n).map(|_| next()).collect();
            let step = 1e-3 / (1.0 - 0.9f64.powi(t));
            let inv = 1.0 / (1.0 - 0.999f64.powi(t)).sqrt();
            let s = AdamStep {
                beta1: 0.9,
                beta2: 0.999,
                step_size: step as f32,
                inv_bias2_sqrt: inv as f32,
                eps: 1e-8,
            };
            // SAFETY: the CPU has AVX-512F and the slices have one length.
            unsafe { adam16(&mut p, &g, &mut m, &mut v, s) };
            super::super::adam_portable(&mut p2, &g, &mut m2, &mut v2, s);
        }
        for i in 0..n {
            assert_eq!(p[i].to_bits(), p2[i].to_bits(), "parameter {i}");
            assert_eq!(m[i].to_bits(), m2[i].to_bits(), "m {i}");
            assert_eq!(v[i].to_bits(), v2[i].to_bits(), "v {i}");
        }
    }
}
