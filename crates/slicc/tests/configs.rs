//! The shipped config files: the annotated defaults are exactly `RunConfig::default()` and name
//! every field; the paper configs differ from the defaults only in learner and reward.

use slicc::env::RewardPrototype;
use slicc::learn::LearnerKind;
use slicc::train::RunConfig;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn keys(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
    if let Some(t) = v.as_table() {
        for (k, v) in t {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            if v.is_table() {
                keys(v, &path, out);
            } else {
                out.push(path);
            }
        }
    }
}

#[test]
fn annotated_defaults_match_the_code_and_name_every_field() {
    let path = root().join("configs/defaults.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let parsed = RunConfig::from_toml(&text, "defaults.toml").unwrap();
    assert_eq!(parsed, RunConfig::default());
    let mut written = Vec::new();
    keys(&toml::from_str(&text).unwrap(), "", &mut written);
    let mut all = Vec::new();
    keys(
        &toml::Value::try_from(RunConfig::default()).unwrap(),
        "",
        &mut all,
    );
    written.sort();
    all.sort();
    assert_eq!(written, all, "configs/defaults.toml must list every field");
    // Every field line carries a comment or sits under a commented table header.
    for line in text
        .lines()
        .filter(|l| l.contains(" = ") && !l.starts_with('#'))
    {
        let key = line.split('=').next().unwrap().trim();
        assert!(
            line.contains('#'),
            "field `{key}` has no comment in defaults.toml"
        );
    }
}

#[test]
fn paper_configs_are_the_defaults_with_their_learner_and_reward() {
    let cases = [
        (
            "configs/paper/slicc-rp-alpha.toml",
            LearnerKind::Slicc,
            RewardPrototype::RpAlpha,
        ),
        (
            "configs/paper/slicc-rp-beta.toml",
            LearnerKind::Slicc,
            RewardPrototype::RpBeta,
        ),
        (
            "configs/paper/centralized.toml",
            LearnerKind::Centralized,
            RewardPrototype::Global,
        ),
        (
            "configs/independent.toml",
            LearnerKind::Independent,
            RewardPrototype::RpAlpha,
        ),
    ];
    for (file, learner, reward) in cases {
        let c = RunConfig::load(&root().join(file), &[]).unwrap();
        let mut want = RunConfig {
            learner,
            ..RunConfig::default()
        };
        want.env.reward = reward;
        assert_eq!(c, want, "{file}");
    }
}
