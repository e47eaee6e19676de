//! The physics simulator through the `slicc` binary: training on it (`env.simulator =
//! "physics"`), resuming, and `slicc transfer` with its table, files and renders.

mod common;

use common::{fails, ok, read, scratch, slicc};
use std::path::Path;

const PHYSICS: [&str; 12] = [
    "--set",
    "env.simulator=physics",
    "--set",
    "learn.hidden=32",
    "--set",
    "env.episode.max_steps=30",
    "--set",
    "env.episode.success_min_steps=20",
    "--set",
    "output.checkpoint_every=2",
    "--set",
    "eval.every=0",
];

fn train_physics(dir: &Path, episodes: &str, extra: &[&str]) {
    let d = dir.display().to_string();
    let mut args = vec![
        "train",
        "--episodes",
        episodes,
        "--seed",
        "5",
        "--out",
        &d,
        "-q",
    ];
    args.extend(PHYSICS);
    args.extend(extra);
    ok(&args);
}

/// A tiny kinematic run to transfer: 2 episodes, a small network, no evaluation.
fn train_kinematic(dir: &str, seed: &str) {
    ok(&[
        "train",
        "--episodes",
        "2",
        "--seed",
        seed,
        "--out",
        dir,
        "-q",
        "--set",
        "learn.hidden=32",
        "--set",
        "eval.every=0",
    ]);
}

#[test]
fn training_on_the_physics_simulator_is_deterministic_and_resumable() {
    let (a, b, c) = (scratch("a"), scratch("b"), scratch("c"));
    train_physics(&a, "4", &[]);
    train_physics(&b, "4", &[]);
    let metrics = read(&a.join("metrics.csv"));
    assert_eq!(String::from_utf8_lossy(&metrics).lines().count(), 5);
    assert_eq!(metrics, read(&b.join("metrics.csv")));
    assert_eq!(
        read(&a.join("weights.safetensors")),
        read(&b.join("weights.safetensors"))
    );
    let config = String::from_utf8(read(&a.join("config.toml"))).unwrap();
    assert!(config.contains("simulator = \"physics\""), "{config}");
    // Two episodes, then resumed to four: the same run.
    train_physics(&c, "2", &[]);
    let d = c.display().to_string();
    ok(&["train", "--resume", &d, "--episodes", "4", "-q"]);
    assert_eq!(metrics, read(&c.join("metrics.csv")));
    // Another robot is another run.
    let k = scratch("kobuki");
    train_physics(&k, "4", &["--set", "env.physics.robot=kobuki"]);
    assert_ne!(metrics, read(&k.join("metrics.csv")));
}

#[test]
fn transfer_evaluates_every_target_and_writes_renderable_trajectories() {
    let dir = scratch("transfer");
    let d = dir.display().to_string();
    train_kinematic(&d, "1");
    let out = dir.join("t");
    let o = out.display().to_string();
    let text = ok(&[
        "transfer",
        "--run",
        &d,
        "--episodes",
        "3",
        "--out",
        &o,
        "-q",
    ]);
    for target in [
        "kinematic (trained)",
        "physics-burger",
        "physics-kobuki ",
        "physics-kobuki-scaled",
        "physics-locobot ",
        "physics-locobot-scaled",
        "physics-locobot-fitted",
    ] {
        assert!(text.contains(target), "no row `{target}` in\n{text}");
    }
    let csv = String::from_utf8(read(&out.join("transfer.csv"))).unwrap();
    assert_eq!(csv.lines().count(), 8, "{csv}");
    assert!(
        csv.contains(",3.1818181818181817,"),
        "Kobuki's k_v = 0.70 / 0.22:\n{csv}"
    );
    // The same transfer twice: the same numbers.
    let again = ok(&[
        "transfer",
        "--run",
        &d,
        "--episodes",
        "3",
        "--out",
        &o,
        "-q",
    ]);
    assert_eq!(text, again);
    // A physics trajectory carries the object's pose and renders with the robot's footprint.
    let traj = out.join("trajectory-physics-locobot.csv");
    let t = String::from_utf8(read(&traj)).unwrap();
    let last = t.lines().last().unwrap();
    assert!(
        !last.ends_with(",,"),
        "the object's pose is recorded: {last}"
    );
    let kin = String::from_utf8(read(&out.join("trajectory-kinematic.csv"))).unwrap();
    assert!(kin.lines().last().unwrap().ends_with(",,"));
    let svg = dir.join("loco.svg");
    let s = svg.display().to_string();
    let tr = traj.display().to_string();
    slicc(&[
        "render",
        "--trajectory",
        &tr,
        "--robot",
        "locobot",
        "--title",
        "LoCoBot",
        "--out",
        &s,
    ]);
    assert!(read(&svg).starts_with(b"<svg"));
    let err = fails(&[
        "render",
        "--trajectory",
        &tr,
        "--robot",
        "roomba",
        "--out",
        &s,
    ]);
    assert!(err.contains("burger, kobuki, locobot"), "{err}");
    let err = fails(&["transfer", "--run", &d, "--only", "gazebo"]);
    assert!(err.contains("physics-locobot-scaled"), "{err}");
    let only = ok(&[
        "transfer",
        "--run",
        &d,
        "--episodes",
        "2",
        "--out",
        &o,
        "--only",
        "physics-kobuki-scaled",
        "-q",
    ]);
    assert!(only.contains("physics-kobuki-scaled") && !only.contains("physics-burger"));
    // Several runs: a table each, in subdirectories, and a summary over them.
    let second = scratch("transfer-second");
    let d2 = second.display().to_string();
    train_kinematic(&d2, "2");
    let all = dir.join("all");
    let a = all.display().to_string();
    let text = ok(&[
        "transfer",
        "--run",
        &d,
        "--run",
        &d2,
        "--episodes",
        "2",
        "--out",
        &a,
        "--only",
        "kinematic,physics-burger",
        "-q",
    ]);
    let summary = String::from_utf8(read(&all.join("summary.md"))).unwrap();
    assert!(summary.contains("| physics-burger | 2 |"), "{summary}");
    assert!(text.contains("mean success ratio"));
    for sub in [dir.file_name().unwrap(), second.file_name().unwrap()] {
        assert!(all.join(sub).join("transfer.csv").exists());
    }
    let err = fails(&["transfer", "--run", &d, "--run", &d2]);
    assert!(err.contains("--out"), "{err}");
}
