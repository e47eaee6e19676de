//! The `slicc` command-line program. All logic lives in the `slicc` library; this crate parses
//! arguments, prints and draws progress.

use clap::Parser;

/// Stackelberg Learning in Cooperative Control (SLiCC): two robots carry an object together;
/// the prosocial robot P sees both, the introspective robot I sees only itself, and each step
/// is a Stackelberg game between their learned Q-networks.
#[derive(Debug, Parser)]
#[command(name = "slicc", version, about, long_about = None)]
struct Cli {}

fn main() {
    let _cli = Cli::parse();
}
