//! Sweeps, experiments and reports, as a user (or a cluster scheduler) runs them.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn slicc(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slicc"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the slicc binary runs")
}

fn ok(args: &[&str], cwd: &Path) -> String {
    let out = slicc(args, cwd);
    assert!(
        out.status.success(),
        "slicc {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slicc-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn write_sweep(dir: &Path) -> PathBuf {
    let r = root();
    let text = format!(
        "out = \"out\"\nconfigs = [\"{}\", \"{}\"]\nseeds = [3, 4, 5]\nepisodes = 4\n\
         set = [\"learn.hidden=32\", \"env.episode.max_steps=30\", \"env.episode.success_min_steps=20\", \"eval.every=2\", \"eval.episodes=2\"]\n",
        r.join("configs/paper/slicc-rp-alpha.toml").display(),
        r.join("configs/paper/centralized.toml").display()
    );
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn sweep_indices_cover_the_grid_once_and_rerunning_is_a_no_op() {
    let dir = scratch("sweep");
    let sweep = write_sweep(&dir);
    let s = sweep.display().to_string();
    let list = ok(&["sweep", "list", &s], &dir);
    let rows: Vec<Vec<String>> = list
        .lines()
        .skip(1)
        .map(|l| l.split('\t').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 6);
    let pairs: BTreeSet<(String, String)> =
        rows.iter().map(|r| (r[1].clone(), r[2].clone())).collect();
    assert_eq!(pairs.len(), 6, "every (config, seed) pair exactly once");
    let outs: BTreeSet<&String> = rows.iter().map(|r| &r[3]).collect();
    assert_eq!(outs.len(), 6, "every run has its own directory");
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], i.to_string());
    }
    // Each index as its own process, as a job array would run them.
    for (i, row) in rows.iter().enumerate() {
        let out = ok(&["sweep", "run", &s, "--index", &i.to_string(), "-q"], &dir);
        assert!(out.contains("done"), "{out}");
        let metrics = dir.join(&row[3]).join("metrics.csv");
        assert_eq!(std::fs::read_to_string(metrics).unwrap().lines().count(), 5);
    }
    // Running an index again changes nothing.
    let m = dir.join(&rows[0][3]).join("metrics.csv");
    let before = std::fs::read(&m).unwrap();
    let out = ok(&["sweep", "run", &s, "--index", "0", "-q"], &dir);
    assert!(out.contains("already complete"), "{out}");
    assert_eq!(before, std::fs::read(&m).unwrap());
    // Out of range is a clear error.
    let err = slicc(&["sweep", "run", &s, "--index", "6"], &dir);
    assert!(!err.status.success());
    assert!(String::from_utf8_lossy(&err.stderr).contains("has 6 runs, indices 0 to 5"));
    // The report over the sweep's output groups the two configs.
    let report = ok(
        &["report", "out", "--window", "2", "--resamples", "50"],
        &dir,
    );
    assert!(report.contains("| slicc-rp-alpha | 3 | 4 |"), "{report}");
    assert!(report.contains("| centralized | 3 | 4 |"), "{report}");
    let png = std::fs::read(dir.join("out/report/reward.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "a valid PNG signature");
    let svg = std::fs::read_to_string(dir.join("out/report/success.svg")).unwrap();
    assert!(svg.trim_start().starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("slicc-rp-alpha (greedy)"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn resuming_an_experiment_does_not_redo_finished_runs() {
    let dir = scratch("resume");
    let args = [
        "experiment",
        "paper",
        "--seeds",
        "1",
        "--episodes",
        "3",
        "--out",
        "exp",
        "--jobs",
        "2",
        "-q",
        "--set",
        "learn.hidden=32",
        "--set",
        "env.episode.max_steps=30",
        "--set",
        "env.episode.success_min_steps=20",
    ];
    ok(&args, &dir);
    let finished = dir.join("exp/centralized/seed0/metrics.csv");
    let stamp = std::fs::metadata(&finished).unwrap().modified().unwrap();
    // Half-done: remove one run entirely, cut another back to its first checkpoint.
    std::fs::remove_dir_all(dir.join("exp/independent")).unwrap();
    let out = slicc(&args, &dir);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("centralized/seed0: already complete"), "{err}");
    assert!(err.contains("independent/seed0: done"), "{err}");
    assert_eq!(
        std::fs::metadata(&finished).unwrap().modified().unwrap(),
        stamp
    );
    assert!(dir.join("exp/report/report.md").exists());
    std::fs::remove_dir_all(dir).unwrap();
}

/// Writes a run directory by hand: `config`, and one metrics row per reward (success as
/// given), 10 steps each, all in 2 s.
fn hand_made_run(run: &Path, config: &str, rewards: &[f64], successes: &[u8]) {
    let header = "episode,length,total_steps,updates,reward_p,reward_i,reward,success,kept_formation,reached_target,long_enough,terminated,epsilon,td_loss_p,td_loss_i,td_loss_c";
    std::fs::create_dir_all(run).unwrap();
    std::fs::write(run.join("config.toml"), config).unwrap();
    let mut m = format!("{header}\n");
    for (e, (r, s)) in rewards.iter().zip(successes).enumerate() {
        m.push_str(&format!(
            "{},10,{},0,0,0,{r},{s},1,1,1,0,1,,,\n",
            e + 1,
            10 * (e + 1),
        ));
    }
    std::fs::write(run.join("metrics.csv"), m).unwrap();
    std::fs::write(
        run.join("timing.csv"),
        format!(
            "episode,wall_seconds,steps_per_second\n{},2.0,15\n",
            rewards.len()
        ),
    )
    .unwrap();
}

#[test]
fn report_numbers_match_hand_made_metrics() {
    let dir = scratch("hand");
    // Two seeds of one algorithm, three episodes each, written by hand.
    let config = std::fs::read_to_string(root().join("configs/paper/slicc-rp-alpha.toml")).unwrap();
    for (seed, rewards, successes) in [
        (0, [-10.0, -8.0, -6.0], [0, 0, 1]),
        (1, [-12.0, -6.0, -4.0], [0, 1, 1]),
    ] {
        let run = dir.join("hand").join(format!("seed{seed}"));
        let config = config.replace("\nseed = 0 ", &format!("\nseed = {seed} "));
        hand_made_run(&run, &config, &rewards, &successes);
    }
    let report = ok(
        &["report", "hand", "--window", "2", "--resamples", "200"],
        &dir,
    );
    // Final window (last 2 episodes): seed 0 mean -7, seed 1 mean -5 -> -6.00; success 0.5, 1.0.
    assert!(report.contains("| hand | 2 | 3 | -6.00 ["), "{report}");
    assert!(report.contains("| 0.750 ["), "{report}");
    // 30 steps in 2 s.
    assert!(report.contains("| 15 |"), "{report}");
    // Smoothed success (window 2): seed 0 [0, 0, .5] reaches 0.5 at 3; seed 1 [0, .5, 1] at 2.
    assert!(
        report.contains("| 3 (2/2) |") || report.contains("| 2 (2/2) |"),
        "{report}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn report_keeps_other_configs_apart_counts_each_seed_once_and_skips_empty_runs() {
    // Folders named alike from three experiments: the paper's centralized runs (seeds 0, 1), a
    // `hidden = 64` sweep's (seed 0), a copy of seed 1, and a run killed before its first row.
    let dir = scratch("merge");
    let paper = std::fs::read_to_string(root().join("configs/paper/centralized.toml")).unwrap();
    let seeded = |seed: u64| paper.replace("\nseed = 0 ", &format!("\nseed = {seed} "));
    let small = |seed| seeded(seed).replace("\nhidden = 1024 ", "\nhidden = 64 ");
    hand_made_run(
        &dir.join("paper/centralized/seed0"),
        &seeded(0),
        &[-10.0, -10.0],
        &[0, 0],
    );
    hand_made_run(
        &dir.join("paper/centralized/seed1"),
        &seeded(1),
        &[-20.0, -20.0],
        &[0, 0],
    );
    hand_made_run(
        &dir.join("sweep/centralized/seed0"),
        &small(0),
        &[-90.0, -90.0],
        &[1, 1],
    );
    hand_made_run(
        &dir.join("zcopy/centralized/seed1"),
        &seeded(1),
        &[-20.0, -20.0],
        &[0, 0],
    );
    hand_made_run(&dir.join("killed/centralized/seed2"), &seeded(2), &[], &[]);
    let out = slicc(&["report", ".", "--window", "2", "--resamples", "50"], &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = String::from_utf8(out.stdout).unwrap();
    let warnings = String::from_utf8(out.stderr).unwrap();
    // The paper's two seeds alone: (-10 - 20) / 2; the sweep's run on its own row.
    assert!(
        report.contains("| centralized | 2 | 2 | -15.00 ["),
        "{report}"
    );
    assert!(
        report.contains("| centralized [learn.hidden=64] | 1 | 2 | -90.00 ["),
        "{report}"
    );
    assert!(!report.contains("NaN"), "{report}");
    for w in [
        "metrics.csv has no episode rows; run left out",
        "reported apart as `centralized [learn.hidden=64]`",
        "seed 1 of `centralized` is already counted from",
    ] {
        assert!(warnings.contains(w), "missing `{w}` in:\n{warnings}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_malfunction_experiment_breaks_the_robot_at_the_episode_and_reports_the_recovery() {
    let dir = scratch("malfunction");
    let mut args = vec![
        "experiment",
        "malfunction",
        "--seeds",
        "2",
        "--episodes",
        "12",
        "--after",
        "6",
        "--window",
        "3",
        "--controls",
        "--out",
        "exp",
        "-q",
    ];
    for s in [
        "learn.hidden=32",
        "env.episode.max_steps=30",
        "env.episode.success_min_steps=20",
    ] {
        args.extend(["--set", s]);
    }
    let report = ok(&args, &dir);
    for row in [
        "| slicc-rp-alpha | 2 |",
        "| centralized | 2 |",
        "| independent | 2 |",
    ] {
        assert!(report.contains(row), "{report}");
    }
    assert!(
        report.contains("SLiCC adapts faster than centralized"),
        "{report}"
    );
    let exp = dir.join("exp");
    let config = std::fs::read_to_string(exp.join("slicc-rp-alpha/seed0/config.toml")).unwrap();
    assert!(config.contains("after_episode = 6") && config.contains("\"w+1\" = \"w-1\""));
    let healthy =
        std::fs::read_to_string(exp.join("slicc-rp-alpha-healthy/seed0/config.toml")).unwrap();
    assert!(
        !healthy.contains("\"w+1\""),
        "the control is healthy: {healthy}"
    );
    // The same seed with and without the malfunction: identical until episode 6, not after
    // (ε is still near 1, so the random policy turns, and I's turns now go the other way).
    let rows = |p: &str| -> Vec<String> {
        let t = std::fs::read_to_string(exp.join(p).join("metrics.csv")).unwrap();
        t.lines().skip(1).map(|l| l.to_owned()).collect()
    };
    let (broken, control) = (
        rows("slicc-rp-alpha/seed0"),
        rows("slicc-rp-alpha-healthy/seed0"),
    );
    assert_eq!(broken[..6], control[..6]);
    assert_ne!(broken[6..], control[6..]);
    assert!(exp.join("report/malfunction.md").exists());
    let svg = std::fs::read_to_string(exp.join("report/malfunction-reward.svg")).unwrap();
    assert!(svg.contains("centralized-healthy"));

    // Another malfunction shares the healthy runs: they are found, not run again.
    let healthy_metrics = exp.join("centralized-healthy/seed1/metrics.csv");
    let stamp = std::fs::metadata(&healthy_metrics)
        .unwrap()
        .modified()
        .unwrap();
    let mut again: Vec<&str> = args
        .iter()
        .map(|a| if *a == "exp" { "exp-p" } else { a })
        .filter(|a| *a != "--controls")
        .collect();
    again.extend(["--robot", "prosocial", "--controls-in", "exp"]);
    let report = ok(&again, &dir);
    let modified = std::fs::metadata(&healthy_metrics)
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(modified, stamp, "the shared control was not retrained");
    assert!(!dir.join("exp-p/centralized-healthy").exists());
    assert!(report.contains("the prosocial robot breaks"), "{report}");
    let row = report
        .lines()
        .find(|l| l.starts_with("| centralized | 2 |"))
        .unwrap();
    assert_ne!(
        row.split('|').nth(6).unwrap().trim(),
        "-",
        "recovery to the shared control is measured: {row}"
    );

    // Bad input is named, with what to do.
    let out = slicc(
        &["experiment", "malfunction", "--after", "2", "--window", "3"],
        &dir,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("--window 3"), "{err}");
    let out = slicc(
        &[
            "experiment",
            "malfunction",
            "--remap",
            "w+3=none",
            "--out",
            "x",
        ],
        &dir,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("\"w+3\"") && err.contains("w+2"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_trained_slicc_run_evaluated_over_a_one_way_link_matches_the_joint_policy_without_loss() {
    let dir = scratch("oneway");
    let r = root();
    for (config, out) in [
        ("configs/paper/slicc-rp-alpha.toml", "slicc"),
        ("configs/paper/centralized.toml", "central"),
    ] {
        let config = r.join(config).display().to_string();
        ok(
            &[
                "train",
                "--config",
                &config,
                "--out",
                out,
                "--episodes",
                "6",
                "-q",
                "--set",
                "learn.hidden=32",
                "--set",
                "env.episode.max_steps=40",
            ],
            &dir,
        );
    }
    let table = ok(
        &[
            "experiment",
            "communication",
            "slicc",
            "--episodes",
            "5",
            "--loss",
            "0,1",
            "--out",
            "oneway.md",
        ],
        &dir,
    );
    assert!(table.contains("give exactly this"), "{table}");
    assert!(
        table.contains("| 1.00 | 5 |") && table.contains("| 0 of "),
        "{table}"
    );
    assert!(
        table.contains("| 17 | 0 |"),
        "17 bytes I->P per step, none back: {table}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("oneway.md")).unwrap(),
        table
    );
    let out = slicc(&["experiment", "communication", "central"], &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("SLiCC's"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn sweeps_listing_a_seed_or_a_config_twice_are_refused() {
    let dir = scratch("sweep-dup");
    let alpha = root().join("configs/paper/slicc-rp-alpha.toml");
    let a = alpha.display();
    for (name, configs, seeds, want) in [
        (
            "seeds",
            format!("[\"{a}\"]"),
            "[0, 1, 0]",
            "seed 0 is listed twice",
        ),
        (
            "configs",
            format!("[\"{a}\", \"{a}\"]"),
            "[0]",
            "config `slicc-rp-alpha` is listed twice",
        ),
    ] {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(
            &p,
            format!("out = \"out\"\nconfigs = {configs}\nseeds = {seeds}\nepisodes = 2\n"),
        )
        .unwrap();
        let s = p.display().to_string();
        for args in [
            vec!["sweep", "list", &s],
            vec!["sweep", "run", &s, "--index", "0"],
        ] {
            let out = slicc(&args, &dir);
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(
                !out.status.success() && err.contains(want) && err.contains(&s),
                "{args:?}: {err}"
            );
        }
    }
    assert!(!dir.join("out").exists(), "nothing was run");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_matrix_experiment_writes_its_table_and_names_a_wrong_learner() {
    let dir = scratch("matrix");
    let out = ok(
        &[
            "experiment",
            "matrix",
            "--seeds",
            "2",
            "--episodes",
            "60",
            "--learners",
            "slicc,bi-dqn",
            "--out",
            "m",
            "--quiet",
        ],
        &dir,
    );
    assert!(
        out.contains("## commitment") && out.contains("| bi-dqn |"),
        "{out}"
    );
    let csv = std::fs::read_to_string(dir.join("m/matrix.csv")).unwrap();
    // 5 games x 2 learners x 2 seeds, and the header.
    assert_eq!(csv.lines().count(), 21, "{csv}");
    assert!(dir.join("m/matrix.md").exists());
    let bad = slicc(&["experiment", "matrix", "--learners", "nosuch"], &dir);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("nash-dqn"), "{err}");
    // A learner named twice would write its rows twice.
    let twice = slicc(
        &[
            "experiment",
            "matrix",
            "--learners",
            "slicc,vdn,slicc",
            "--out",
            "m2",
        ],
        &dir,
    );
    let err = String::from_utf8_lossy(&twice.stderr);
    assert!(
        !twice.status.success() && err.contains("slicc twice"),
        "{err}"
    );
    assert!(!dir.join("m2").exists());
    // One spelling per learner: the underscore one is an alias, and the transport task's
    // algorithm names say which learner they are.
    let alias = ok(
        &[
            "experiment",
            "matrix",
            "--seeds",
            "1",
            "--episodes",
            "20",
            "--learners",
            "nash_dqn",
            "--out",
            "m3",
            "--quiet",
        ],
        &dir,
    );
    assert!(alias.contains("| nash-dqn |"), "{alias}");
    let algorithm = slicc(
        &["experiment", "matrix", "--learners", "slicc-rp-alpha"],
        &dir,
    );
    let err = String::from_utf8_lossy(&algorithm.stderr);
    assert!(
        !algorithm.status.success() && err.contains("name the learner `slicc`"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_paper_experiment_names_an_unknown_algorithm_and_lists_the_known_ones() {
    let dir = scratch("paper-learners");
    let out = slicc(
        &[
            "experiment",
            "paper",
            "--learners",
            "vdn,nosuch",
            "--out",
            "p",
        ],
        &dir,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("`nosuch`")
            && err.contains("nash-dqn")
            && err.contains("qmix"),
        "{err}"
    );
    assert!(!dir.join("p").exists(), "nothing is started");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_set_that_contradicts_an_experiments_own_axis_is_refused_before_any_run() {
    let dir = scratch("axes");
    for (args, key) in [
        (
            vec![
                "experiment",
                "followers",
                "--followers",
                "1",
                "--set",
                "env.followers=3",
                "--out",
                "f",
            ],
            "env.followers",
        ),
        (
            vec!["experiment", "paper", "--set", "learner=vdn", "--out", "p"],
            "learner",
        ),
        (
            vec![
                "experiment",
                "paper",
                "--set",
                "env.reward=rp_beta",
                "--out",
                "p",
            ],
            "env.reward",
        ),
    ] {
        let out = slicc(&args, &dir);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(&format!("sets `{key}` itself")),
            "{args:?}: {err}"
        );
    }
    assert!(!dir.join("f").exists() && !dir.join("p").exists());
    std::fs::remove_dir_all(dir).unwrap();
}
