//! A safe, bounds-checked wrapper over the `gemm` crate's strided matrix product. Always single
//! threaded: at this size a second thread does not speed up one product, and one thread per run
//! keeps results bit-identical whatever the machine's core count.

/// A strided read-only matrix: element `(r, c)` is `data[r * row_stride + c * col_stride]`.
#[derive(Clone, Copy)]
pub struct Strided<'a> {
    /// The values.
    pub data: &'a [f32],
    /// Distance between consecutive rows.
    pub row_stride: usize,
    /// Distance between consecutive columns.
    pub col_stride: usize,
}

impl<'a> Strided<'a> {
    /// A row-major matrix with `cols` columns.
    pub fn rows(data: &'a [f32], cols: usize) -> Self {
        Self {
            data,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// The transpose of a row-major matrix with `cols` columns.
    #[cfg(test)]
    pub fn transposed(data: &'a [f32], cols: usize) -> Self {
        Self {
            data,
            row_stride: 1,
            col_stride: cols,
        }
    }

    fn check(&self, rows: usize, cols: usize, what: &str) {
        if rows > 0 && cols > 0 {
            let last = (rows - 1) * self.row_stride + (cols - 1) * self.col_stride;
            assert!(
                last < self.data.len(),
                "{what}: {rows}x{cols} view exceeds {} values",
                self.data.len()
            );
        }
    }
}

/// `dst (m x n, row-major) = [dst +] lhs (m x k) · rhs (k x n)`.
pub fn matmul(
    dst: &mut [f32],
    accumulate: bool,
    lhs: Strided,
    rhs: Strided,
    m: usize,
    n: usize,
    k: usize,
) {
    if m == 0 || n == 0 {
        return;
    }
    assert!(dst.len() >= m * n, "matmul: dst too small");
    lhs.check(m, k, "matmul lhs");
    rhs.check(k, n, "matmul rhs");
    if k == 0 {
        if !accumulate {
            dst[..m * n].fill(0.0);
        }
        return;
    }
    // SAFETY: every index the product touches lies inside the slices (checked above); `dst`
    // does not alias `lhs` or `rhs` (it is borrowed mutably while they are borrowed shared).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            lhs.data.as_ptr(),
            lhs.col_stride as isize,
            lhs.row_stride as isize,
            rhs.data.as_ptr(),
            rhs.col_stride as isize,
            rhs.row_stride as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matmul_matches_a_naive_product_for_all_layouts() {
        let (m, n, k) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        let bt: Vec<f32> = (0..n * k).map(|i| b[(i % k) * n + i / k]).collect();
        let mut want = vec![0.0f32; m * n];
        for r in 0..m {
            for c in 0..n {
                want[r * n + c] = (0..k).map(|j| a[r * k + j] * b[j * n + c]).sum();
            }
        }
        let mut got = vec![0.0; m * n];
        matmul(
            &mut got,
            false,
            Strided::rows(&a, k),
            Strided::rows(&b, n),
            m,
            n,
            k,
        );
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-5);
        }
        let mut got2 = vec![1.0; m * n];
        matmul(
            &mut got2,
            true,
            Strided::rows(&a, k),
            Strided::transposed(&bt, k),
            m,
            n,
            k,
        );
        for (g, w) in got2.iter().zip(&want) {
            assert!((g - (w + 1.0)).abs() < 1e-5);
        }
    }
}
