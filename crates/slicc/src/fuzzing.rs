//! Entry points for the fuzz targets in `fuzz/` (built with the `fuzzing` feature) and their
//! regression test: each feeds arbitrary bytes to a parser a user or a damaged disk can reach.
//! Errors are expected; a panic is a bug.

use crate::checkpoint::StateReader;
use crate::env::{MultiAgentEnv, TransportEnv};
use crate::learn::LearnConfig;
use crate::nn::{Init, Mlp, MlpShape};
use crate::train::{RunConfig, Trainer};

/// `data` as a config file, then each of its lines as a `--set` override of the defaults.
pub fn config_bytes(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(c) = RunConfig::from_toml(text, "fuzz.toml") {
        let _ = c.validate();
        let _ = c.to_toml();
    }
    let defaults = RunConfig::default();
    for line in text.lines().take(8) {
        if let Ok(c) = defaults.with_override(line) {
            let _ = c.validate();
        }
    }
}

/// A small run whose state a fuzzed checkpoint can try to restore.
fn small_config() -> RunConfig {
    let mut c = RunConfig {
        learn: LearnConfig {
            hidden: 4,
            batch_size: 2,
            replay_capacity: 8,
            ..LearnConfig::default()
        },
        ..RunConfig::default()
    };
    c.env.episode.max_steps = 5;
    c.env.episode.success_min_steps = 5;
    c
}

/// `data` as a checkpoint (verified, then restored into a small trainer) and as a weights
/// file loaded into small networks.
pub fn checkpoint_bytes(data: &[u8]) {
    if let Ok(r) = StateReader::from_bytes(data, "fuzz")
        && let Ok(mut t) = Trainer::new(small_config())
        && t.load_state(&r).is_ok()
    {
        // A restored trainer must be able to keep training.
        let _ = t.train_episode();
    }
    let env = TransportEnv::new(small_config().env, 0).expect("valid small config");
    let a = env.agents();
    let mut rng = crate::rng::stream(0, crate::rng::Stream::NetworkInit);
    let mut p = Mlp::new(
        MlpShape {
            input: a[0].observation_size,
            hidden: 4,
            output: 81,
        },
        Init::Glorot,
        &mut rng,
    );
    let _ = crate::nn::safetensors_io::from_bytes(data, "fuzz", &mut [("P", &mut p)]);
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    /// Every input kept in `fuzz/regressions/` (crashers the fuzzers found, and seeds) runs
    /// through the entry points: each must return, never panic.
    #[test]
    fn fuzz_regressions_do_not_panic() {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/regressions");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let data = std::fs::read(&path).unwrap();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if name.starts_with("config") {
                super::config_bytes(&data);
            } else if name.starts_with("checkpoint") {
                super::checkpoint_bytes(&data);
            } else {
                continue;
            }
            n += 1;
        }
        assert!(n > 0, "no regression inputs in {}", dir.display());
    }
}
