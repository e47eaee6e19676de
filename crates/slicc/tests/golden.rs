//! Pins the numbers training produces, so a change that alters them cannot pass unnoticed:
//! a refactor claimed bit-identical must keep these checksums, and a declared numeric change
//! updates them in the same commit (with a rerun of `docs/results/`).

use std::path::Path;

use slicc::train::{RunConfig, Trainer};

/// CRC-32C of the bits of every network's parameters, in the logical layout.
fn weights_crc(trainer: &Trainer) -> Vec<(&'static str, u32)> {
    trainer
        .learner()
        .networks()
        .into_iter()
        .map(|(name, net)| {
            let bytes: Vec<u8> = net
                .logical_params()
                .iter()
                .flat_map(|w| w.to_bits().to_le_bytes())
                .collect();
            (name, crc32c::crc32c(&bytes))
        })
        .collect()
}

fn trained(config: &str, overrides: &[&str]) -> Trainer {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(config);
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let config = RunConfig::load(&path, &overrides).expect("the config loads");
    let mut trainer = Trainer::new(config).expect("a valid config");
    while !trainer.is_done() {
        trainer.train_episode().expect("training runs");
    }
    trainer
}

/// The learning settings that were the defaults until the learning study of docs/learning.md
/// (Glorot weights, `F^I` from I's online network, Adam at 2.5e-4, MSE, the online weights as
/// the policy). The kernels' pins below keep them, so those checksums still say the same
/// thing: the build before the memory-layout and kernel changes gave the same ones (computed
/// from its weights file).
const EARLIER_LEARNING: [&str; 5] = [
    "learn.init=glorot",
    "learn.follower_source=online",
    "learn.learning_rate=0.00025",
    "learn.loss=mse",
    "learn.policy_average=0",
];

/// SLiCC RP_alpha with 37 hidden units (rows padded to 48, a tail in every kernel) for 30
/// episodes with [`EARLIER_LEARNING`]: the values `slicc train --config
/// configs/paper/slicc-rp-alpha.toml --episodes 30 --set learn.hidden=37` (and those settings)
/// writes to `weights.safetensors`.
#[test]
fn slicc_training_numbers_are_pinned() {
    let mut overrides = vec!["episodes=30", "learn.hidden=37"];
    overrides.extend(EARLIER_LEARNING);
    let t = trained("configs/paper/slicc-rp-alpha.toml", &overrides);
    assert_eq!(
        weights_crc(&t),
        vec![("P", 379_333_247), ("I", 3_493_022_487)]
    );
}

/// The same with today's defaults (PyTorch's initialisation, `F^I` from I's target network,
/// Adam at 2e-3, the Huber loss), the online weights first: those are what the defaults
/// before the policy average saved, and training with the average gives the same. Then the
/// policy average (`learn.policy_average = 1e-4`), which the weights file holds.
#[test]
fn slicc_training_numbers_with_the_defaults_are_pinned() {
    let t = trained(
        "configs/paper/slicc-rp-alpha.toml",
        &["episodes=30", "learn.hidden=37"],
    );
    assert_eq!(
        weights_crc(&t),
        vec![("P", 3_300_590_659), ("I", 94_500_585)],
        "the policy average"
    );
    // The online networks, as the checkpoint holds them.
    let state = t.save_state().to_bytes();
    let state = slicc::checkpoint::StateReader::from_bytes(&state, "checkpoint").unwrap();
    let crcs: Vec<u32> = t
        .learner()
        .networks()
        .iter()
        .map(|(name, net)| {
            let mut w = vec![0.0f32; net.logical_params().len()];
            state.f32s_into(&format!("{name}.online"), &mut w).unwrap();
            let bytes: Vec<u8> = w.iter().flat_map(|x| x.to_bits().to_le_bytes()).collect();
            crc32c::crc32c(&bytes)
        })
        .collect();
    assert_eq!(crcs, [1_989_727_597, 2_613_767_177], "the online networks");
}
