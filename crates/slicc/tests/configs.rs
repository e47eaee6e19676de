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
        (
            "configs/baselines/nash-dqn.toml",
            LearnerKind::NashDqn,
            RewardPrototype::RpAlpha,
        ),
        (
            "configs/baselines/bi-dqn.toml",
            LearnerKind::BiDqn,
            RewardPrototype::RpAlpha,
        ),
        (
            "configs/baselines/vdn.toml",
            LearnerKind::Vdn,
            RewardPrototype::Global,
        ),
        (
            "configs/baselines/qmix.toml",
            LearnerKind::Qmix,
            RewardPrototype::Global,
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

#[test]
fn malformed_configs_and_overrides_each_give_their_error() {
    // (TOML text, what the error must mention)
    let files: &[(&str, &[&str])] = &[
        ("[env\n", &["bad.toml", "line 1"]),
        ("learner = slicc\n", &["bad.toml", "learner"]),
        ("learner = \"nosuch\"\n", &["bad.toml", "nosuch", "slicc"]),
        ("seed = -1\n", &["bad.toml", "seed"]),
        ("episodes = 1.5\n", &["bad.toml", "episodes"]),
        ("[learn]\nhidden = \"wide\"\n", &["bad.toml", "hidden"]),
        ("[learn]\nloss = \"l1\"\n", &["bad.toml", "l1", "mse"]),
        ("[env.noise]\nz = 0.1\n", &["bad.toml", "unknown field `z`"]),
        ("[nope]\n", &["bad.toml", "nope"]),
        ("episodes = 0\n", &["bad.toml", "`episodes` = 0", ">= 1"]),
        ("[env]\nsigma = nan\n", &["bad.toml", "`env.sigma` = NaN"]),
        ("[env]\ndt = inf\n", &["bad.toml", "`env.dt` = inf"]),
        (
            "[env.noise]\nv = -0.1\n",
            &["bad.toml", "`env.noise.v`", "[0, 100]"],
        ),
        (
            "[learn]\ngamma = 1.01\n",
            &["bad.toml", "`learn.gamma`", "[0, 1]"],
        ),
        (
            "[learn]\nbatch_size = 0\n",
            &["bad.toml", "`learn.batch_size`"],
        ),
        (
            "[learn]\nadam_beta2 = 1.0\n",
            &["bad.toml", "`learn.adam_beta2`", "[0, 1)"],
        ),
        (
            "[explore]\nepsilon_min = 2\n",
            &["bad.toml", "`explore.epsilon_min`"],
        ),
        ("[eval]\nepisodes = 0\n", &["bad.toml", "`eval.episodes`"]),
        (
            "[output]\nkeep_checkpoints = 0\n",
            &["bad.toml", "`output.keep_checkpoints`"],
        ),
        (
            "[env.actions]\nlinear_levels = 0\nangular_levels = 0\n",
            &["bad.toml", "at least 1"],
        ),
        ("[env]\nreward = \"global\"\n", &["bad.toml", "rp_alpha"]),
    ];
    let dir = std::env::temp_dir().join(format!("slicc-badcfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    for (text, needles) in files {
        std::fs::write(&path, text).unwrap();
        let err = RunConfig::load(&path, &[]).unwrap_err().to_string();
        for n in *needles {
            assert!(
                err.contains(n),
                "config {text:?}: `{n}` missing from: {err}"
            );
        }
    }
    let sets: &[(&str, &[&str])] = &[
        ("learn.hidden", &["key=value"]),
        ("=3", &["key is empty"]),
        ("learn.nope=3", &["unknown key `learn.nope`", "hidden"]),
        ("env.noise.x.y=1", &["`env.noise.x` is a value"]),
        ("learn=1", &["is a table"]),
        ("learn.hidden=-5", &["--set learn.hidden=-5"]),
        ("learn.loss=7", &["--set learn.loss=7"]),
        ("env.dt=-1", &["`env.dt` = -1"]),
    ];
    std::fs::write(&path, "").unwrap();
    for (expr, needles) in sets {
        let err = RunConfig::load(&path, &[expr.to_string()])
            .unwrap_err()
            .to_string();
        for n in *needles {
            assert!(err.contains(n), "--set {expr}: `{n}` missing from: {err}");
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_physics_simulator_is_chosen_and_configured_by_overrides() {
    use slicc::env::{RobotProfile, Simulator};
    let c = RunConfig::default()
        .with_override("env.simulator=physics")
        .unwrap()
        .with_override("env.physics.robot=kobuki")
        .unwrap()
        .with_override("env.physics.robot.mass=3")
        .unwrap();
    assert_eq!(c.env.simulator, Simulator::Physics);
    assert_eq!(
        c.env.physics.robot.max_linear,
        RobotProfile::kobuki().max_linear
    );
    assert_eq!(c.env.physics.robot.mass, 3.0);
    c.validate().unwrap();
    // The task is a table: `env=physics` would replace it all, and is refused with the fix.
    let err = RunConfig::default()
        .with_override("env=physics")
        .unwrap_err()
        .to_string();
    assert!(err.contains("env.<field>"), "{err}");
    let err = RunConfig::default()
        .with_override("env.physics.robot=roomba")
        .unwrap_err()
        .to_string();
    assert!(err.contains("unknown robot `roomba`"), "{err}");
    let err = RunConfig::default()
        .with_override("env.simulator=gazebo")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("kinematic") && err.contains("physics"),
        "{err}"
    );
    // The physics block is checked only when used: a kinematic dt need not be whole 1 ms steps.
    let odd = RunConfig::default().with_override("env.dt=0.0333").unwrap();
    odd.validate().unwrap();
    let err = odd
        .with_override("env.simulator=physics")
        .unwrap()
        .validate()
        .unwrap_err()
        .to_string();
    assert!(err.contains("env.physics.step"), "{err}");
    // Without the slicc-physics crate's simulators, building the environment says what to do.
    let err = match slicc::env::Simulators::KINEMATIC.build(&c.env, 0) {
        Ok(_) => panic!("the kinematic model alone cannot build a physics task"),
        Err(e) => e.to_string(),
    };
    assert!(err.contains("slicc-physics"), "{err}");
    // configs/physics/ is the paper's SLiCC RP_alpha config on the physics simulator.
    let text = std::fs::read_to_string(root().join("configs/physics/slicc-rp-alpha.toml")).unwrap();
    let physics = RunConfig::from_toml(&text, "configs/physics/slicc-rp-alpha.toml").unwrap();
    physics.validate().unwrap();
    let mut expected = RunConfig::default();
    expected.env.simulator = Simulator::Physics;
    assert_eq!(physics, expected);
    // The robot files in configs/robots/ are the built-in profiles.
    for name in RobotProfile::NAMES {
        let path = root().join(format!("configs/robots/{name}.toml"));
        let text = std::fs::read_to_string(&path).unwrap();
        let physics: slicc::env::PhysicsConfig = toml::from_str(&text).unwrap();
        assert_eq!(
            physics.robot,
            RobotProfile::named(name).unwrap(),
            "{}",
            path.display()
        );
    }
}

#[test]
fn a_run_written_before_the_policy_average_keeps_the_online_weights_as_its_policy() {
    // `train` writes every field into a run's config.toml; one without `policy_average` was
    // written before the field existed, when the policy was the online network.
    let text = std::fs::read_to_string(root().join("configs/paper/slicc-rp-alpha.toml")).unwrap();
    let old: String = text
        .lines()
        .filter(|l| !l.starts_with("policy_average"))
        .map(|l| format!("{l}\n"))
        .collect();
    let dir = std::env::temp_dir().join(format!("slicc-old-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (old_path, new_path) = (dir.join("old.toml"), dir.join("new.toml"));
    std::fs::write(&old_path, old).unwrap();
    std::fs::write(&new_path, &text).unwrap();
    assert_eq!(
        RunConfig::load_run(&old_path).unwrap().learn.policy_average,
        0.0
    );
    assert_eq!(
        RunConfig::load_run(&new_path).unwrap().learn.policy_average,
        1e-4
    );
    // A config a user writes takes today's default for what it leaves out.
    assert_eq!(
        RunConfig::load(&old_path, &[])
            .unwrap()
            .learn
            .policy_average,
        1e-4
    );
    std::fs::remove_dir_all(dir).unwrap();
}
