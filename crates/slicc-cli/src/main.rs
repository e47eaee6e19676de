//! The `slicc` command-line program. All computation lives in the `slicc` library; this crate
//! parses arguments, draws progress and prints.

mod bench;
mod benchmark_cmd;
mod communication_cmd;
mod config_cmd;
mod eval_cmd;
mod experiment_cmd;
mod export_cmd;
mod followers_cmd;
mod inspect_cmd;
mod malfunction_cmd;
mod matrix_cmd;
mod plots;
mod render_cmd;
mod report_cmd;
mod shell_cmd;
mod signals;
mod train_cmd;
mod transfer_cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Stackelberg Learning in Cooperative Control (SLiCC).
///
/// Two robots carry an object together. The prosocial robot P sees both robots, the
/// introspective robot I only itself; every step is a Stackelberg game between their learned
/// Q-networks (Koh et al., "Cooperative Control of Mobile Robots with Stackelberg Learning").
///
/// Start with: slicc train --config configs/paper/slicc-rp-alpha.toml --out runs/slicc-rp-alpha
#[derive(Debug, Parser)]
#[command(
    name = "slicc",
    version,
    about,
    long_about,
    after_long_help = "Environment:\n  SLICC_KERNELS  the network kernels' instruction set: avx512, avx2 or portable \
                       (default: the best this CPU has). Every path gives the same numbers, bit \
                       for bit; `slicc bench` prints the one it ran."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Train(train_cmd::TrainArgs),
    Eval(eval_cmd::EvalArgs),
    Inspect(inspect_cmd::InspectArgs),
    Export(export_cmd::ExportArgs),
    Experiment(experiment_cmd::ExperimentArgs),
    Sweep(experiment_cmd::SweepArgs),
    Report(report_cmd::ReportArgs),
    Transfer(transfer_cmd::TransferArgs),
    Render(render_cmd::RenderArgs),
    Config(config_cmd::ConfigArgs),
    Bench(bench::BenchArgs),
    Completions(shell_cmd::CompletionsArgs),
    Man(shell_cmd::ManArgs),
}

/// Whether `message` is the standard library's panic on printing to stdout when it is a closed
/// pipe. (Only stdout: a closed stderr must not turn a failure, or an interrupted training,
/// into a quiet success; training's own progress lines ignore a closed stderr.)
fn is_broken_pipe(message: &str) -> bool {
    message.starts_with("failed printing to stdout") && message.contains("Broken pipe")
}

/// `slicc ... | head -1` closes the pipe early: stop quietly, as Unix tools do, instead of
/// panicking with a backtrace. Every command writes its files (`--out`, trajectories, reports)
/// before printing them, so nothing is lost.
fn exit_quietly_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if is_broken_pipe(message) {
            std::process::exit(0);
        }
        default(info)
    }));
}

fn main() -> ExitCode {
    exit_quietly_on_broken_pipe();
    let cli = Cli::parse();
    // Before any kernel runs: a bad SLICC_KERNELS is refused, not passed over.
    if let Err(e) = slicc::nn::kernel_path::select_from_env() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let result = match cli.command {
        Command::Train(a) => train_cmd::run(a),
        Command::Eval(a) => eval_cmd::run(a),
        Command::Inspect(a) => inspect_cmd::run(a),
        Command::Export(a) => export_cmd::run(a),
        Command::Experiment(a) => experiment_cmd::run_experiment(a),
        Command::Sweep(a) => experiment_cmd::run_sweep(a),
        Command::Report(a) => report_cmd::run(a),
        Command::Transfer(a) => transfer_cmd::run(a),
        Command::Render(a) => render_cmd::run(a),
        Command::Config(a) => config_cmd::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Completions(a) => shell_cmd::completions(a),
        Command::Man(a) => shell_cmd::man(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// A command's failure, already phrased for the user.
type CliResult = Result<ExitCode, Box<dyn std::error::Error>>;
