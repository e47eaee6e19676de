//! The elementwise and row-wise loops of the network, each compiled for AVX-512, AVX2+FMA and
//! baseline x86-64 (by `multiversion`, chosen once at run time). They are written so LLVM
//! vectorises them: fixed blocks of [`LANES`] values with explicit accumulators. The hottest
//! (the first layer, the backward pass, reductions; Adam in `fma_sqrt`) also have AVX-512
//! versions in intrinsics, the same operations in the same order, tested for the same bits.
//!
//! Multiply-adds are written as `mul_add`, a fused multiply-add with one rounding: one
//! instruction on AVX2+FMA and AVX-512. Rust never contracts a separate `a * b + c` into one,
//! and every reduction has a fixed order, so the AVX2 and AVX-512 versions compute bit-identical
//! results. On a CPU without FMA the baseline version calls the C library's `fmaf` per element
//! (correctly rounded in glibc and musl, so the same bits on Linux; not in every Windows C
//! runtime), which does not vectorise: expect such machines to train several times slower.
//!
//! One file per operation, each with its portable definition, its multiversioned form and,
//! where it has one, its AVX-512 intrinsics beside it:
//!
//! | file | what |
//! |---|---|
//! | `reduce.rs` | a dot product's accumulators and their fixed pairwise reduction tree |
//! | `vector.rs` | elementwise loops: `lerp_towards`, `sum_of_squares` |
//! | `output_layer.rs` | the output layer's dot products: one row, a minibatch, chosen outputs |
//! | `first_layer.rs` | the first layer and tanh over a minibatch |
//! | `backward.rs` | the one-hot backward pass |
//! | `adam.rs` | Adam's update; `fma_sqrt.rs`, its AVX-512 form with the square root on the FMA units |
//!
//! Every multiversioned kernel is compiled for the same targets, [`TARGETS`] (a test checks
//! each file's attributes against it).

// The kernels' shared macros come first: a `macro_rules!` is visible below its definition.

/// Whether the multiversioned function this is used in is its AVX-512 version (a constant in
/// each version): kernels pick their block sizes and AVX-512-only paths by it.
macro_rules! avx512 {
    () => {
        multiversion::target::target_cfg_f!(all(target_arch = "x86_64", target_feature = "avx512f"))
    };
}

/// The [`reduce`] tree for the instruction set of the multiversioned function it is used in.
macro_rules! tree {
    () => {
        if multiversion::target::target_cfg_f!(all(
            target_arch = "x86_64",
            target_feature = "avx512f"
        )) {
            $crate::nn::kernels::reduce::TREE_AVX512
        } else if multiversion::target::target_cfg_f!(all(
            target_arch = "x86_64",
            target_feature = "avx2"
        )) {
            $crate::nn::kernels::reduce::TREE_AVX2
        } else {
            $crate::nn::kernels::reduce::TREE_PORTABLE
        }
    };
}

mod adam;
mod backward;
mod first_layer;
mod fma_sqrt;
mod output_layer;
mod reduce;
mod vector;

pub use adam::{AdamStep, adam, adam_no_grad, adam_no_grad_portable, adam_portable, stream_probe};
pub use backward::backward_one_hot;
pub use first_layer::dense_tanh_rows;
pub use output_layer::{dense_row, dense_row_at, dense_row_pair_at, dense_rows, dot};
#[cfg(test)]
pub use vector::add_assign;
pub use vector::{lerp_towards, sum_of_squares};

/// The instruction sets every kernel's `#[multiversion]` attribute names, in its order, beside
/// the baseline x86-64 version `multiversion` always adds. (An attribute cannot read a
/// constant, so each kernel writes the list out; `every_kernel_is_compiled_for_the_same_targets`
/// compares them with this.)
#[cfg_attr(not(test), expect(dead_code))]
pub const TARGETS: [&str; 2] = ["x86_64+avx512f+avx512vl+avx2+fma", "x86_64+avx2+fma"];

/// Block width: one AVX-512 register of `f32`, two AVX2 registers.
pub const LANES: usize = 16;

/// How many rows of `width` values, `stride` apart, a buffer of `len` values holds (any
/// number if `width` is 0), by division, so no product can wrap: the bound the pointer
/// kernels check once before their loops.
#[cfg(target_arch = "x86_64")]
fn rows_of(len: usize, width: usize, stride: usize) -> usize {
    match (width, len.checked_sub(width)) {
        (0, _) => usize::MAX,
        (_, None) => 0,
        (_, Some(rest)) => rest / stride.max(1) + 1,
    }
}

#[cfg(test)]
mod tests {
    /// Each file's `#[multiversion]` attributes name exactly [`super::TARGETS`].
    #[test]
    fn every_kernel_is_compiled_for_the_same_targets() {
        let want = format!(
            "#[multiversion(targets({}))]",
            super::TARGETS.map(|t| format!("{t:?}")).join(", ")
        );
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/nn/kernels");
        let mut kernels = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            for line in text
                .lines()
                .filter(|l| l.trim_start().starts_with("#[multiversion"))
            {
                assert_eq!(line.trim(), want, "{}", path.display());
                kernels += 1;
            }
        }
        assert!(
            kernels >= 12,
            "found only {kernels} multiversioned kernels in {}",
            dir.display()
        );
    }
}
