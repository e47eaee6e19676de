//! `slicc export`: a trained run's networks as ONNX models.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use slicc::train::run::load_trained;

use crate::CliResult;

/// Write a trained run's policy networks as ONNX models, one file per network (SLiCC:
/// P.onnx and I.onnx; centralized: C.onnx), for onnxruntime or a robot's own runtime.
///
/// Each model is obs -> [Mul(input_scale)] -> Gemm -> Tanh -> Gemm -> Q-values, batch
/// dimension dynamic, the weights greedy evaluation uses. Input and output names say what
/// they are (obs_p [batch, 8] -> q_p [batch, 81], obs_i [batch, 4] -> q_i [batch, 9]); the
/// model's metadata holds the observation order, the output layout (P: 9 * a_P + a_I) and
/// the action names. docs/python.md has the tensor layouts.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The run directory.
    #[arg(long, value_name = "DIR")]
    run: PathBuf,
    /// Directory to write the models into (created if missing).
    #[arg(long, value_name = "DIR")]
    onnx: PathBuf,
}

pub fn run(a: ExportArgs) -> CliResult {
    let (config, learner) = load_trained(&a.run)?;
    for path in slicc::onnx::export(&config, learner.as_ref(), &a.onnx)? {
        println!("{}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
