//! The elementwise and row-wise loops of the network, each compiled for AVX-512, AVX2+FMA and
//! baseline x86-64 (by [`kernel!`]), the version chosen once at start: the best this CPU has,
//! or the one `SLICC_KERNELS` names ([`path`]). They are written so LLVM vectorises them: fixed
//! blocks of [`LANES`] values with explicit accumulators. The hottest (the first layer, the
//! backward pass, the output layer's dot products, reductions; Adam in `fma_sqrt`) also have
//! versions in AVX-512 or AVX2 intrinsics, the same operations in the same order, tested for
//! the same bits.
//!
//! Multiply-adds are written as `mul_add`, a fused multiply-add with one rounding: one
//! instruction on AVX2+FMA and AVX-512. Rust never contracts a separate `a * b + c` into one,
//! and every reduction has a fixed order, so every path computes bit-identical results (each
//! kernel's tests run every path the CPU has; `every_kernel_path_trains_to_the_same_bits`
//! trains a run on each). On a CPU without FMA the baseline version calls the C library's
//! `fmaf` per element (correctly rounded in glibc and musl, so the same bits on Linux; not in
//! every Windows C runtime), which does not vectorise: expect such machines to train several
//! times slower.
//!
//! One file per operation, each with its portable definition (a body generic over the
//! instruction set, `ISA`), its [`kernel!`] declaration and, where it has them, its intrinsics
//! beside it:
//!
//! | file | what |
//! |---|---|
//! | `path.rs` | which instruction set runs: detection, `SLICC_KERNELS`, [`KernelPath`] |
//! | `reduce.rs` | a dot product's accumulators and their fixed pairwise reduction tree |
//! | `vector.rs` | elementwise loops: `lerp_towards`, `sum_of_squares` |
//! | `output_layer.rs` | the output layer's dot products: one row, a minibatch, chosen outputs |
//! | `first_layer.rs` | the first layer and tanh over a minibatch |
//! | `backward.rs` | the one-hot backward pass |
//! | `adam.rs` | Adam's update; `fma_sqrt.rs`, its AVX-512 form with the square root on the FMA units |

// The kernels' shared macro comes first: a `macro_rules!` is visible below its definition.

/// Instruction-set codes, the const parameter `ISA` of each kernel's body: one monomorphised
/// body per path, which picks its block sizes, intrinsics and [`reduce`](reduce::reduce) tree
/// by it.
pub(crate) const PORTABLE: u8 = 0;
pub(crate) const AVX2: u8 = 1;
pub(crate) const AVX512: u8 = 2;

/// Defines `pub fn $name(args)`, which runs `$body::<ISA>(args)` compiled for the selected
/// path ([`path::selected`]), and, for tests, `$on(path, args)` on a chosen one. The body is
/// `#[inline(always)]`, so it is compiled into each version with that version's instruction
/// set (`mul_add` becomes one FMA instruction in the AVX2 and AVX-512 versions).
macro_rules! kernel {
    (
        $(#[$attr:meta])*
        pub fn $name:ident / $on:ident ( $($arg:ident : $ty:ty),* $(,)? ) $(-> $ret:ty)? = $body:ident;
    ) => {
        $(#[$attr])*
        #[allow(clippy::too_many_arguments)]
        pub fn $name($($arg: $ty),*) $(-> $ret)? {
            on_path!($crate::kernels::path::selected(), $body ( $($arg: $ty),* ) $(-> $ret)?)
        }

        #[doc = concat!("[`", stringify!($name), "`] on `path`, which this CPU must have.")]
        #[cfg(test)]
        #[allow(clippy::too_many_arguments, dead_code)]
        pub fn $on(path: $crate::kernels::KernelPath, $($arg: $ty),*) $(-> $ret)? {
            assert!(path.is_available(), "this CPU cannot run the {path} path");
            on_path!(path, $body ( $($arg: $ty),* ) $(-> $ret)?)
        }
    };
}

/// The three compiled versions of a kernel body and the match that calls one (see [`kernel!`]).
macro_rules! on_path {
    ($path:expr, $body:ident ( $($arg:ident : $ty:ty),* ) $(-> $ret:ty)?) => {{
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
        #[allow(clippy::too_many_arguments)]
        fn avx512($($arg: $ty),*) $(-> $ret)? {
            $body::<{ $crate::kernels::AVX512 }>($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        #[allow(clippy::too_many_arguments)]
        fn avx2($($arg: $ty),*) $(-> $ret)? {
            $body::<{ $crate::kernels::AVX2 }>($($arg),*)
        }
        match $path {
            // SAFETY: the path is one this CPU has (`selected` returns only those, and `$on`
            // checks), so it runs the instructions its version was compiled for.
            #[cfg(target_arch = "x86_64")]
            $crate::kernels::KernelPath::Avx512 => unsafe { avx512($($arg),*) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above, for AVX2 and FMA.
            $crate::kernels::KernelPath::Avx2 => unsafe { avx2($($arg),*) },
            _ => $body::<{ $crate::kernels::PORTABLE }>($($arg),*),
        }
    }};
}

/// The values Adam's kernel tests feed it: an xorshift stream over many magnitudes
/// (1e-8 to 1e4) and both signs, the same in every test that compares Adam's paths.
#[cfg(test)]
fn adam_test_values() -> impl FnMut() -> f32 {
    let mut state = 0x2545_f491_u32;
    move || {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        (state as f32 / u32::MAX as f32 - 0.5) * 10f32.powi((state % 13) as i32 - 8)
    }
}

mod adam;
mod backward;
mod first_layer;
mod fma_sqrt;
mod output_layer;
pub mod path;
mod reduce;
mod vector;

pub use adam::{AdamStep, adam, adam_no_grad, adam_no_grad_portable, adam_portable, stream_probe};
pub use backward::backward_one_hot;
pub use first_layer::dense_tanh_rows;
pub use output_layer::{dense_row, dense_row_at, dense_row_pair_at, dense_rows, dot};
pub use path::KernelPath;
#[cfg(test)]
pub use vector::add_assign;
pub use vector::{lerp_towards, sum_of_squares};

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
