//! Adam's update over a parameter vector: the definition ([`adam_portable`], vectorised by the
//! compiler) and the dispatch to its AVX-512 form (`fma_sqrt`).

use super::KernelPath;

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

/// Adam over a parameter vector (PyTorch's formulation, see [`crate::adam`]), with the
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
    if super::path::selected() == KernelPath::Avx512 {
        // SAFETY: the CPU has AVX-512F (the path is one it has); `adam16` checks the slices'
        // lengths.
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
    if super::path::selected() == KernelPath::Avx512 {
        // SAFETY: the CPU has AVX-512F (the path is one it has); `adam16_no_grad` checks the
        // slices' lengths.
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

kernel! {
    /// [`adam`] as written, vectorised by the compiler (AVX2 or baseline x86-64).
    pub fn adam_portable / adam_portable_on(
        params: &mut [f32],
        grads: &[f32],
        m: &mut [f32],
        v: &mut [f32],
        s: AdamStep,
    ) = adam_body;
}

#[inline(always)]
fn adam_body<const ISA: u8>(
    params: &mut [f32],
    grads: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    s: AdamStep,
) {
    for (((p, &g), m), v) in params
        .iter_mut()
        .zip(grads)
        .zip(m.iter_mut())
        .zip(v.iter_mut())
    {
        adam_one(p, Some(g), m, v, s);
    }
}

kernel! {
    /// [`adam_no_grad`] as written, vectorised by the compiler.
    pub fn adam_no_grad_portable / adam_no_grad_portable_on(
        params: &mut [f32],
        m: &mut [f32],
        v: &mut [f32],
        s: AdamStep,
    ) = adam_no_grad_body;
}

#[inline(always)]
fn adam_no_grad_body<const ISA: u8>(params: &mut [f32], m: &mut [f32], v: &mut [f32], s: AdamStep) {
    for ((p, m), v) in params.iter_mut().zip(m.iter_mut()).zip(v.iter_mut()) {
        adam_one(p, None, m, v, s);
    }
}

kernel! {
    /// A memory-bandwidth probe with Adam's access pattern (four streams read, three written), so
    /// benchmarks can state Adam's floor from a rate measured on the same machine.
    pub fn stream_probe / stream_probe_on(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]) =
        stream_probe_body;
}

#[inline(always)]
fn stream_probe_body<const ISA: u8>(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]) {
    for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *m += g;
        *v += g;
        *p += *m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_path_gives_adams_bits() {
        let n = 1003;
        let mut next = super::super::adam_test_values();
        let p0: Vec<f32> = (0..n).map(|_| next()).collect();
        let grads: Vec<Vec<f32>> = (0..5).map(|_| (0..n).map(|_| next()).collect()).collect();
        let s = AdamStep {
            beta1: 0.9,
            beta2: 0.999,
            step_size: 1e-3,
            inv_bias2_sqrt: 1.2,
            eps: 1e-8,
        };
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let run = |path: Option<KernelPath>| {
            let (mut p, mut m, mut v) = (p0.clone(), vec![0.0; n], vec![0.0; n]);
            for g in &grads {
                match path {
                    Some(path) => {
                        adam_portable_on(path, &mut p, g, &mut m, &mut v, s);
                        adam_no_grad_portable_on(path, &mut p, &mut m, &mut v, s);
                    }
                    None => {
                        adam(&mut p, g, &mut m, &mut v, s);
                        adam_no_grad(&mut p, &mut m, &mut v, s);
                    }
                }
            }
            [bits(&p), bits(&m), bits(&v)]
        };
        let want = run(Some(KernelPath::Portable));
        assert_eq!(
            run(None),
            want,
            "the selected path ({})",
            super::super::path::selected()
        );
        for path in super::super::path::for_test("every_path_gives_adams_bits") {
            assert_eq!(run(Some(path)), want, "{path}");
        }
    }
}
