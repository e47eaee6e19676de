//! Dense Q-networks (paper Fig. 4), written out by hand: at this size (one hidden layer of 1024
//! units, minibatch 64) framework overhead would dominate. Training runs on the loops of
//! `kernels` (one file per operation), each compiled for AVX-512, AVX2+FMA and baseline x86-64,
//! the path chosen at start ([`kernel_path`], `SLICC_KERNELS`), the hottest also in AVX-512 and
//! AVX2 intrinsics. `matmul` wraps the `gemm` crate
//! for the dense reference backward pass that tests check the kernels against, and for
//! `slicc bench`'s measured GEMM rate. This module knows nothing of robots or games.

pub mod adam;
pub(crate) mod buffer;
pub(crate) mod kernels;
pub mod loss;
pub(crate) mod matmul;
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
