//! Adam's update over a parameter vector: the definition ([`adam_portable`], vectorised by the
//! compiler) and the dispatch to its AVX-512 form (`fma_sqrt`).

use multiversion::multiversion;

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

/// Adam over a parameter vector (PyTorch's formulation, see [`crate::nn::adam`]), with the
/// scalars `s` of this step:
/// ```text
/// m ← β1 m + (1 - β1) g      v ← β2 v + ((1 - β2) g) g
/// p ← p - (step_size · m) / (√v · inv_bias2_sqrt + ε)
/// ```
/// On a CPU with AVX-512 the square root runs on the multiply-add units
/// (`fma_sqrt`, the same bits), since the divider it shares with the division was the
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
