//! Cache-line-aligned storage for the values the kernels stream over: parameters, gradients,
//! Adam's moments and hidden activations.
//!
//! A large `Vec<f32>` starts 16 bytes past a page boundary (the allocator's header), so every
//! 16-wide vector load of it straddles two cache lines; aligned, the batched backward pass runs
//! faster (`docs/performance.md`). Alignment moves no value, so results are unchanged.

use aligned_vec::{AVec, ConstAlign};

/// Bytes per cache line on the CPUs the kernels target.
pub const LINE_BYTES: usize = 64;

/// `f32` values per cache line (one AVX-512 register).
pub const LINE_VALUES: usize = LINE_BYTES / std::mem::size_of::<f32>();

/// A vector of `f32` whose first value starts a cache line.
pub type AlignedVec = AVec<f32, ConstAlign<LINE_BYTES>>;

/// `n` zeros, cache-line aligned.
pub fn zeros(n: usize) -> AlignedVec {
    AVec::from_iter(LINE_BYTES, std::iter::repeat_n(0.0, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_start_a_cache_line_even_when_cloned() {
        for n in [1, 17, 100_000] {
            let a = zeros(n);
            let b = a.clone();
            for v in [&a, &b] {
                assert_eq!(v.len(), n);
                assert_eq!(v.as_ptr() as usize % LINE_BYTES, 0);
                assert!(v.iter().all(|&x| x == 0.0));
            }
        }
    }
}
