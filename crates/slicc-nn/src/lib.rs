//! # slicc-nn
//!
//! The networks of slicc, kept apart from the models that use them as candle and burn keep
//! their kernels apart: dense Q-networks (paper Fig. 4), written out by hand, since at this
//! size (one hidden layer of 1024 units, minibatch 64) framework overhead would dominate. Training runs on the loops of
//! `kernels` (one file per operation), each compiled for AVX-512, AVX2+FMA and baseline x86-64,
//! the path chosen at start ([`kernel_path`], `SLICC_KERNELS`), the hottest also in AVX-512 and
//! AVX2 intrinsics. `matmul` wraps the `gemm` crate
//! for the dense reference backward pass that tests check the kernels against, and for
//! `slicc bench`'s measured GEMM rate. This crate knows nothing of robots or games; every
//! `unsafe` block outside the tests is here, each with the `SAFETY` comment that justifies it.
//! The `slicc` crate re-exports it as `slicc::nn`.

pub mod adam;
pub mod buffer;
pub mod kernels;
pub mod loss;
pub mod matmul;
pub mod mixer;
pub mod mlp;
pub mod safetensors_io;
pub(crate) mod tanh;

/// Which instruction set the kernels run on (`SLICC_KERNELS`): see [`kernel_path::select`].
pub use kernels::path as kernel_path;

pub use adam::{Adam, AdamConfig, clip_grad_norm};
pub use loss::{LossKind, loss_and_grad};
pub use mixer::{Mixer, MixerShape};
pub use mlp::{GradRows, Init, Mlp, MlpShape};

/// A uniform draw from `[lo, hi)` (the weights' initial values): `lo + (hi - lo) u`, `u` the
/// generator's `f64` in `[0, 1)`, as `slicc::rng::uniform` draws it.
pub(crate) fn uniform(rng: &mut (impl rand::Rng + ?Sized), lo: f64, hi: f64) -> f64 {
    use rand::RngExt;
    lo + (hi - lo) * rng.random::<f64>()
}

/// The generator the tests draw from: slicc's network-initialisation stream of `seed` (the
/// seed's xoshiro256++ advanced by four long jumps, as `slicc::rng::stream` gives it), so the
/// tests meet the inputs they met inside the core crate.
#[cfg(test)]
pub(crate) fn test_stream(seed: u64) -> rand_xoshiro::Xoshiro256PlusPlus {
    use rand_xoshiro::rand_core::SeedableRng;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..4 {
        rng.long_jump();
    }
    rng
}

/// Tells the test output which instruction-set path a test ran, on the process's stderr
/// directly (libtest hides what tests print through `eprintln!` unless they fail), so a run
/// on a machine without AVX-512 says loudly that it checked only the portable and AVX2 paths.
#[cfg(test)]
pub(crate) fn say_path(test: &str, ran: bool, path: &str) {
    use std::io::Write;
    let line = if ran {
        format!("slicc test {test}: ran the {path} path\n")
    } else {
        format!("slicc test {test}: SKIPPED the {path} path (this CPU lacks it)\n")
    };
    let _ = std::io::stderr().write_all(line.as_bytes());
}
