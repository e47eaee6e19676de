//! Dense Q-networks (paper Fig. 4), written out by hand on a GEMM kernel: at this size (one
//! hidden layer of 1024 units, minibatch 64) framework overhead would dominate. This module
//! knows nothing of robots or games.

pub mod adam;
pub mod buffer;
pub mod fma_sqrt;
pub mod kernels;
pub mod loss;
pub mod matmul;
pub mod mlp;
pub mod safetensors_io;
pub mod tanh;

pub use adam::{Adam, AdamConfig, clip_grad_norm};
pub use loss::{LossKind, loss_and_grad};
pub use mlp::{GradRows, Init, Mlp, MlpShape};
