//! The paper's comparison (section V-C, Figs. 5-6) as data: its algorithms' configs, built in
//! so that any front end (the CLI's `slicc experiment paper`, a script) runs the same grid from
//! any directory.

use std::path::Path;

use super::Sweep;
use crate::train::{ConfigFileError, RunConfig};

/// The algorithms compared, by name, with the config each trains: SLiCC with RP_alpha and
/// RP_beta, centralized Q-learning (the paper's baseline) and independent DQN (not in the
/// paper). The files are `configs/paper/*.toml` and `configs/independent.toml`.
pub const ALGORITHMS: [(&str, &str); 4] = [
    (
        "slicc-rp-alpha",
        include_str!("../../../../configs/paper/slicc-rp-alpha.toml"),
    ),
    (
        "slicc-rp-beta",
        include_str!("../../../../configs/paper/slicc-rp-beta.toml"),
    ),
    (
        "centralized",
        include_str!("../../../../configs/paper/centralized.toml"),
    ),
    (
        "independent",
        include_str!("../../../../configs/independent.toml"),
    ),
];

/// The baselines beyond the paper's, run with the same grid when asked for
/// (`slicc experiment paper --learners ...`): GT-RL / Nash-DQN, Bi-DQN, VDN and QMIX
/// (`configs/baselines/*.toml`).
pub const BASELINES: [(&str, &str); 4] = [
    (
        "nash-dqn",
        include_str!("../../../../configs/baselines/nash-dqn.toml"),
    ),
    (
        "bi-dqn",
        include_str!("../../../../configs/baselines/bi-dqn.toml"),
    ),
    (
        "vdn",
        include_str!("../../../../configs/baselines/vdn.toml"),
    ),
    (
        "qmix",
        include_str!("../../../../configs/baselines/qmix.toml"),
    ),
];

/// Every algorithm that can be named: [`ALGORITHMS`], then [`BASELINES`].
pub fn all_algorithms() -> impl Iterator<Item = &'static (&'static str, &'static str)> {
    ALGORITHMS.iter().chain(BASELINES.iter())
}

/// The algorithm `name` stands for, in its one spelling: the names of [`all_algorithms`],
/// with two aliases a user may reach for, the underscore spelling of a learner (`nash_dqn`,
/// as configs wrote it before) and the bare learner `slicc` (the paper's SLiCC, RP_alpha).
pub fn algorithm(name: &str) -> Option<&'static str> {
    let name = name.trim();
    let name = if name == "slicc" {
        "slicc-rp-alpha".to_owned()
    } else {
        name.replace('_', "-")
    };
    all_algorithms().map(|(n, _)| *n).find(|n| *n == name)
}

/// The configs of the algorithms named in `names` (in the order of [`all_algorithms`], each
/// under its one spelling, see [`algorithm`]), each with the `KEY=VALUE` overrides of `sets`
/// applied. An unknown name is an error that lists the known ones.
pub fn configs(
    names: &[&str],
    sets: &[String],
) -> Result<Vec<(String, RunConfig)>, ConfigFileError> {
    let mut canonical = Vec::with_capacity(names.len());
    for name in names {
        let Some(a) = algorithm(name) else {
            let known: Vec<&str> = all_algorithms().map(|(n, _)| *n).collect();
            return Err(ConfigFileError::Sweep {
                source_name: "learners".into(),
                message: format!(
                    "`{name}` is not an algorithm: known are {}",
                    known.join(", ")
                ),
            });
        };
        if canonical.contains(&a) {
            return Err(ConfigFileError::Sweep {
                source_name: "learners".into(),
                message: format!("`{name}` names `{a}` a second time: name each algorithm once"),
            });
        }
        canonical.push(a);
    }
    let names = canonical;
    refuse_axis(
        sets,
        &["learner", "env.reward"],
        "the algorithms (--learners)",
    )?;
    let mut out = Vec::new();
    for (name, text) in all_algorithms().filter(|(n, _)| names.contains(n)) {
        let c = RunConfig::from_toml_with(text, &format!("built-in {name}.toml"), sets)?;
        out.push(((*name).to_owned(), c));
    }
    Ok(out)
}

/// Refuses an override of `keys`, which an experiment sets itself as one of its axes (`what`):
/// a run would otherwise be trained as one arm and reported as another.
pub fn refuse_axis(sets: &[String], keys: &[&str], what: &str) -> Result<(), ConfigFileError> {
    for s in sets {
        let key = s.split_once('=').map_or(s.as_str(), |(k, _)| k).trim();
        if keys.contains(&key) {
            return Err(ConfigFileError::Override {
                expr: crate::error::shown(s),
                message: format!(
                    "the experiment sets `{key}` itself, as {what}: choose it there, not with --set"
                ),
            });
        }
    }
    Ok(())
}

/// The paper's grid: every algorithm of [`ALGORITHMS`] for seeds `0..seeds`, `episodes`
/// each, into `<out>/<algorithm>/seed<k>`.
pub fn sweep(
    out: &Path,
    seeds: u64,
    episodes: usize,
    sets: &[String],
) -> Result<Sweep, ConfigFileError> {
    let names: Vec<&str> = ALGORITHMS.iter().map(|(n, _)| *n).collect();
    sweep_of(out, &names, seeds, episodes, sets)
}

/// [`sweep`] of the algorithms named in `names` (of [`all_algorithms`]).
pub fn sweep_of(
    out: &Path,
    names: &[&str],
    seeds: u64,
    episodes: usize,
    sets: &[String],
) -> Result<Sweep, ConfigFileError> {
    let seeds: Vec<u64> = (0..seeds).collect();
    Sweep::grid(out, configs(names, sets)?, &seeds, Some(episodes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_algorithm_has_one_spelling_and_the_aliases_reach_it() {
        assert_eq!(algorithm("nash_dqn"), Some("nash-dqn"));
        assert_eq!(algorithm(" bi_dqn "), Some("bi-dqn"));
        assert_eq!(algorithm("slicc"), Some("slicc-rp-alpha"));
        assert_eq!(algorithm("slicc_rp_beta"), Some("slicc-rp-beta"));
        assert_eq!(algorithm("nosuch"), None);
        let c = configs(&["nash_dqn", "slicc"], &[]).unwrap();
        let names: Vec<&str> = c.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["slicc-rp-alpha", "nash-dqn"]);
        // The config says the learner in the same spelling.
        assert_eq!(c[1].1.learner.name(), "nash-dqn");
        let twice = configs(&["slicc", "slicc-rp-alpha"], &[]).unwrap_err();
        assert!(twice.to_string().contains("a second time"), "{twice}");
    }

    #[test]
    fn the_built_in_configs_are_the_files_and_the_grid_covers_every_algorithm_and_seed() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        for (name, text) in ALGORITHMS {
            let file = if name == "independent" {
                root.join("configs/independent.toml")
            } else {
                root.join(format!("configs/paper/{name}.toml"))
            };
            assert_eq!(std::fs::read_to_string(file).unwrap(), text, "{name}");
        }
        for (name, text) in BASELINES {
            let file = root.join(format!("configs/baselines/{name}.toml"));
            assert_eq!(std::fs::read_to_string(file).unwrap(), text, "{name}");
        }
        let s = sweep(Path::new("out"), 2, 7, &["learn.hidden=64".into()]).unwrap();
        assert_eq!(s.runs.len(), 8);
        assert!(
            s.runs
                .iter()
                .all(|r| r.config.episodes == 7 && r.config.learn.hidden == 64)
        );
        let bad = configs(&["centralized"], &["learn.hidden=-1".into()]);
        assert!(bad.unwrap_err().to_string().contains("learn.hidden"));
    }
}
