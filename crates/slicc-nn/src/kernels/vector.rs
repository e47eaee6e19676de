//! Elementwise loops over parameter-sized vectors, vectorised by the compiler.

#[cfg(test)]
kernel! {
    /// `y += x` (the dense reference backward pass the tests check the kernels against).
    pub fn add_assign / add_assign_on(y: &mut [f32], x: &[f32]) = add_assign_body;
}

#[cfg(test)]
#[inline(always)]
fn add_assign_body<const ISA: u8>(y: &mut [f32], x: &[f32]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += x;
    }
}

kernel! {
    /// `y += rate * (x - y)`: a running average's step towards `x` (the policy average of
    /// `learn.policy_average`). A subtraction, a product and a sum, never fused, so every
    /// instruction set gives the same bits.
    pub fn lerp_towards / lerp_towards_on(y: &mut [f32], x: &[f32], rate: f32) = lerp_body;
}

#[inline(always)]
fn lerp_body<const ISA: u8>(y: &mut [f32], x: &[f32], rate: f32) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += rate * (x - *y);
    }
}

kernel! {
    /// `Σ g²` in f64, for the gradient norm.
    pub fn sum_of_squares / sum_of_squares_on(g: &[f32]) -> f64 = sum_of_squares_body;
}

#[inline(always)]
fn sum_of_squares_body<const ISA: u8>(g: &[f32]) -> f64 {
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
    use crate::kernels::KernelPath;

    #[test]
    fn every_path_gives_the_same_bits() {
        let x: Vec<f32> = (0..1003).map(|i| (i as f32 * 0.37).sin() * 3.0).collect();
        let y0: Vec<f32> = (0..1003).map(|i| (i as f32 * 0.11).cos()).collect();
        let bits = |v: &[f32]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
        let want_sq = sum_of_squares_on(KernelPath::Portable, &x).to_bits();
        let mut want = y0.clone();
        lerp_towards_on(KernelPath::Portable, &mut want, &x, 0.01);
        for path in crate::kernels::path::for_test("vector::every_path_gives_the_same_bits") {
            assert_eq!(sum_of_squares_on(path, &x).to_bits(), want_sq, "{path}");
            let mut y = y0.clone();
            lerp_towards_on(path, &mut y, &x, 0.01);
            assert_eq!(bits(&y), bits(&want), "{path}");
            let mut z = y0.clone();
            add_assign_on(path, &mut z, &x);
            let sum: Vec<f32> = y0.iter().zip(&x).map(|(a, b)| a + b).collect();
            assert_eq!(bits(&z), bits(&sum), "{path}");
        }
    }
}
