//! The `slicc` command-line program. All computation lives in the `slicc` library; this crate
//! parses arguments, draws progress and prints.

mod bench;
mod communication_cmd;
mod config_cmd;
mod eval_cmd;
mod experiment_cmd;
mod inspect_cmd;
mod malfunction_cmd;
mod plots;
mod render_cmd;
mod report_cmd;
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
/// Start with: slicc train --config configs/paper/slicc-rp-alpha.toml --out runs/alpha
#[derive(Debug, Parser)]
#[command(name = "slicc", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Train(train_cmd::TrainArgs),
    Eval(eval_cmd::EvalArgs),
    Inspect(inspect_cmd::InspectArgs),
    Experiment(experiment_cmd::ExperimentArgs),
    Sweep(experiment_cmd::SweepArgs),
    Report(report_cmd::ReportArgs),
    Transfer(transfer_cmd::TransferArgs),
    Render(render_cmd::RenderArgs),
    Config(config_cmd::ConfigArgs),
    Bench(bench::BenchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // `env.simulator = "physics"` configs (training, evaluation, transfer) build on it.
    slicc_physics::install();
    let result = match cli.command {
        Command::Train(a) => train_cmd::run(a),
        Command::Eval(a) => eval_cmd::run(a),
        Command::Inspect(a) => inspect_cmd::run(a),
        Command::Experiment(a) => experiment_cmd::run_experiment(a),
        Command::Sweep(a) => experiment_cmd::run_sweep(a),
        Command::Report(a) => report_cmd::run(a),
        Command::Transfer(a) => transfer_cmd::run(a),
        Command::Render(a) => render_cmd::run(a),
        Command::Config(a) => config_cmd::run(a),
        Command::Bench(a) => bench::run(a),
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
