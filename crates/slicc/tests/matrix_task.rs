//! The built-in matrix task (EPyMARL's repeated climbing and penalty games) through the
//! trainer with EPyMARL's evaluation protocol: greedy evaluations by environment steps, a
//! step budget, a killed run that resumes to the same files, and a sweep that sees the run
//! complete.

use slicc::env::TaskReward;
use slicc::learn::LearnerKind;
use slicc::train::{Run, RunConfig};

fn config(learner: LearnerKind) -> RunConfig {
    let mut c = RunConfig {
        learner,
        seed: 5,
        episodes: 1_000_000, // the step budget ends the run
        steps: 2_000,
        ..RunConfig::default()
    };
    c.task.name = "matrix".into();
    c.task.args = toml::from_str("game = \"climbing\"").unwrap();
    if learner.learns_team_reward() {
        c.task.reward = TaskReward::Team;
    }
    c.learn.hidden = 32;
    c.learn.batch_size = 16;
    c.eval.every = 0;
    c.eval.every_steps = 500;
    c.eval.episodes = 3;
    c.output.checkpoint_every = 30;
    c.output.tensorboard = false;
    c
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("slicc-matrix-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn column(text: &str, name: &str) -> Vec<String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(k).unwrap().to_owned())
        .collect()
}

#[test]
fn evaluations_come_every_500_steps_from_step_0_and_a_killed_run_resumes_to_the_same_files() {
    let whole = temp_dir("whole");
    let mut run = Run::create(&whole, config(LearnerKind::Slicc), false).unwrap();
    while !run.is_done() {
        run.train_episode().unwrap();
    }
    assert_eq!(run.trainer().total_steps(), 2_000);
    assert_eq!(run.trainer().episode(), 80); // 25-step episodes
    drop(run);
    let eval = std::fs::read_to_string(whole.join("eval.csv")).unwrap();
    assert_eq!(column(&eval, "steps"), ["0", "500", "1000", "1500", "2000"]);
    assert_eq!(column(&eval, "episode"), ["0", "20", "40", "60", "80"]);
    // Returns in EPyMARL's units: the sum of both agents' payoffs, within [-1500, 550].
    for r in column(&eval, "reward_mean") {
        let r: f64 = r.parse().unwrap();
        assert!((-1500.0..=550.0).contains(&r), "{r}");
    }
    let sweep_run = slicc::experiment::sweep::SweepRun {
        index: 0,
        name: "slicc".into(),
        config: config(LearnerKind::Slicc),
        out: whole.clone(),
    };
    let stop = std::sync::atomic::AtomicBool::new(false);
    assert_eq!(
        slicc::experiment::sweep::run_one(&sweep_run, &stop, |_| {}).unwrap(),
        slicc::experiment::sweep::Outcome::Done(slicc::experiment::sweep::Start::Complete)
    );

    // Killed after episode 50 (checkpoint at 30): the resume drops the rows past it, and
    // the evaluations it kept are not made again.
    let halves = temp_dir("halves");
    let mut run = Run::create(&halves, config(LearnerKind::Slicc), false).unwrap();
    for _ in 0..50 {
        run.train_episode().unwrap();
    }
    drop(run);
    let (mut run, _) = Run::resume(&halves, None).unwrap();
    assert_eq!(run.trainer().episode(), 30);
    while !run.is_done() {
        run.train_episode().unwrap();
    }
    drop(run);
    for file in ["eval.csv", "metrics.csv", "weights.safetensors"] {
        assert!(
            std::fs::read(whole.join(file)).unwrap() == std::fs::read(halves.join(file)).unwrap(),
            "{file} differs after a resume"
        );
    }
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&halves);
}

#[test]
fn the_matrix_task_refuses_bad_args_and_evaluating_by_both_episodes_and_steps() {
    let mut c = config(LearnerKind::Qmix);
    c.task.args = toml::from_str("game = \"prisoners\"").unwrap();
    let Err(e) = Run::create(&temp_dir("bad"), c, false) else {
        panic!("a run of an unknown game started");
    };
    let e = e.to_string();
    assert!(
        e.contains("task.args.game") && e.contains("climbing"),
        "{e}"
    );
    let mut c = config(LearnerKind::Qmix);
    c.eval.every = 10;
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("eval.every_steps"), "{e}");
}

#[test]
fn a_csv_file_deleted_or_replaced_while_the_run_trains_is_written_again_with_every_row() {
    let dir = temp_dir("deleted");
    let mut c = config(LearnerKind::Slicc);
    c.steps = 1_000; // 40 episodes, checkpoints at 30 and 40
    let mut run = Run::create(&dir, c, false).unwrap();
    for _ in 0..10 {
        run.train_episode().unwrap();
    }
    // Deleted, as `rm` would; and eval.csv replaced by another file of the same name.
    std::fs::remove_file(dir.join("metrics.csv")).unwrap();
    std::fs::write(dir.join("eval.csv.new"), "not ours\n").unwrap();
    std::fs::rename(dir.join("eval.csv.new"), dir.join("eval.csv")).unwrap();
    let mut notices = Vec::new();
    while !run.is_done() {
        run.train_episode().unwrap();
        notices.extend(run.take_notices());
    }
    drop(run);
    // The checkpoint at 30 noticed both, and said so once each.
    assert_eq!(notices.len(), 2, "{notices:?}");
    assert!(
        notices
            .iter()
            .any(|n| n.contains("metrics.csv was deleted")),
        "{notices:?}"
    );
    assert!(
        notices
            .iter()
            .any(|n| n.contains("eval.csv was replaced by another file")),
        "{notices:?}"
    );
    let metrics = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert_eq!(column(&metrics, "episode").len(), 40, "{metrics}");
    let eval = std::fs::read_to_string(dir.join("eval.csv")).unwrap();
    assert_eq!(column(&eval, "steps"), ["0", "500", "1000"]);
    // And the run resumes from its files as any other does.
    Run::resume(&dir, None).unwrap();
    std::fs::remove_dir_all(dir).unwrap();
}
