//! `slicc config`: print the documented defaults, or a resolved config.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use slicc::train::RunConfig;

use crate::CliResult;

/// The annotated defaults, kept equal to `RunConfig::default()` by a test.
pub const DEFAULTS: &str = include_str!("../../../configs/defaults.toml");

/// Print configuration: every field with its default and meaning, or a config file resolved
/// with overrides (what `slicc train` would run).
#[derive(Debug, Args)]
pub struct ConfigArgs {
    /// Print every field with its default value and a comment saying what it means.
    #[arg(long, conflicts_with = "config")]
    defaults: bool,
    /// A config file to resolve and print (defaults fill missing fields).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Override a field, e.g. `--set learn.learning_rate=1e-3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

pub fn run(a: ConfigArgs) -> CliResult {
    if a.defaults || (a.config.is_none() && a.set.is_empty()) {
        print!("{DEFAULTS}");
        return Ok(ExitCode::SUCCESS);
    }
    let config = RunConfig::resolve(a.config.as_deref(), &a.set)?;
    print!("{}", config.to_toml());
    Ok(ExitCode::SUCCESS)
}
