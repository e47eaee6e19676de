//! The `slicc` binary end to end, as a user runs it: train, resume, eval, inspect, config, and
//! the errors a user meets.

mod common;

use common::{fails, ok, read, root, scratch, slicc};
use std::path::{Path, PathBuf};

fn paper(file: &str) -> String {
    root()
        .join("configs/paper")
        .join(file)
        .display()
        .to_string()
}

/// Small, fast settings for tests.
const SMALL: [&str; 8] = [
    "--set",
    "learn.hidden=64",
    "--set",
    "env.episode.max_steps=40",
    "--set",
    "env.episode.success_min_steps=30",
    "--set",
    "output.checkpoint_every=3",
];

fn train(dir: &Path, config: &str, episodes: &str, seed: &str) {
    let d = dir.display().to_string();
    let mut args = vec![
        "train",
        "--config",
        config,
        "--episodes",
        episodes,
        "--seed",
        seed,
        "--out",
        &d,
        "-q",
    ];
    args.extend(SMALL);
    ok(&args);
}

#[test]
fn same_config_and_seed_give_byte_identical_outputs() {
    for config in ["slicc-rp-alpha.toml", "centralized.toml"] {
        let (a, b, c) = (scratch("det-a"), scratch("det-b"), scratch("det-c"));
        train(&a, &paper(config), "6", "3");
        train(&b, &paper(config), "6", "3");
        train(&c, &paper(config), "6", "4");
        for f in ["metrics.csv", "weights.safetensors", "config.toml"] {
            assert_eq!(read(&a.join(f)), read(&b.join(f)), "{config}: {f} differs");
        }
        assert_ne!(read(&a.join("metrics.csv")), read(&c.join("metrics.csv")));
        for d in [a, b, c] {
            std::fs::remove_dir_all(d).unwrap();
        }
    }
}

#[test]
fn a_resumed_run_equals_an_uninterrupted_one() {
    let (full, split) = (scratch("full"), scratch("split"));
    train(&full, &paper("slicc-rp-alpha.toml"), "7", "5");
    train(&split, &paper("slicc-rp-alpha.toml"), "3", "5");
    // The resumed run continues from its episode-3 checkpoint to the new total of 7.
    let s = split.display().to_string();
    ok(&["train", "--resume", &s, "--episodes", "7", "-q"]);
    for f in ["metrics.csv", "weights.safetensors"] {
        assert_eq!(read(&full.join(f)), read(&split.join(f)), "{f} differs");
    }
    // Only the config's episode budget differs.
    let a = String::from_utf8(read(&full.join("config.toml"))).unwrap();
    let b = String::from_utf8(read(&split.join("config.toml"))).unwrap();
    assert_eq!(a, b);
    std::fs::remove_dir_all(full).unwrap();
    std::fs::remove_dir_all(split).unwrap();
}

#[test]
fn slicc_learns_the_paper_task_within_a_short_budget() {
    // SLiCC on the paper's task (full episodes, RP_alpha), a smaller hidden layer for CI speed.
    let dir = scratch("learn");
    let d = dir.display().to_string();
    ok(&[
        "train",
        "--config",
        &paper("slicc-rp-alpha.toml"),
        "--episodes",
        "150",
        "--out",
        &d,
        "--set",
        "learn.hidden=256",
        "--set",
        "output.checkpoint_every=0",
        "-q",
    ]);
    let text = String::from_utf8(read(&dir.join("metrics.csv"))).unwrap();
    let rewards: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(6).unwrap().parse().unwrap())
        .collect();
    assert_eq!(rewards.len(), 150);
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let (first, last) = (mean(&rewards[..30]), mean(&rewards[120..]));
    // Measured here: about -84 over the first 30 episodes and -60 over the last 30.
    assert!(
        last > first + 10.0,
        "mean reward should improve by more than 10: first 30 {first:.2}, last 30 {last:.2}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn tensorboard_events_read_back_and_match_the_metrics() {
    let dir = scratch("tb");
    train(&dir, &paper("slicc-rp-alpha.toml"), "4", "1");
    let tb: Vec<PathBuf> = std::fs::read_dir(dir.join("tb"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(tb.len(), 1);
    let scalars = slicc::train::tensorboard::read_scalars(&tb[0]).unwrap();
    let returns: Vec<(i64, f32)> = scalars
        .iter()
        .filter(|s| s.tag == "charts/episodic_return")
        .map(|s| (s.step, s.value))
        .collect();
    let text = String::from_utf8(read(&dir.join("metrics.csv"))).unwrap();
    let want: Vec<(i64, f32)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().unwrap(), f[6].parse::<f64>().unwrap() as f32)
        })
        .collect();
    assert_eq!(returns, want);
    assert!(scalars.iter().any(|s| s.tag == "losses/td_loss_p"));
    assert!(scalars.iter().any(|s| s.tag == "charts/SPS"));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn eval_and_inspect_give_well_formed_output() {
    let dir = scratch("eval");
    train(&dir, &paper("slicc-rp-alpha.toml"), "3", "2");
    let d = dir.display().to_string();
    let traj = dir.join("traj.csv");
    let t = traj.display().to_string();
    let json: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "--run",
        &d,
        "--episodes",
        "5",
        "--json",
        "--trajectory",
        &t,
    ]))
    .unwrap();
    let ratio = json["success_ratio"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&ratio));
    assert_eq!(json["episodes"], 5);
    let lines: Vec<String> = String::from_utf8(read(&traj))
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert!(lines[0].starts_with("t,time,x_p"));
    let columns = lines[0].split(',').count();
    assert!(lines.len() > 1 && lines.iter().all(|l| l.split(',').count() == columns));
    // The same evaluation twice gives the same numbers.
    let again: serde_json::Value =
        serde_json::from_str(&ok(&["eval", "--run", &d, "--episodes", "5", "--json"])).unwrap();
    assert_eq!(json, again);
    let text = ok(&["eval", "--run", &d, "--episodes", "5"]);
    assert!(text.contains("success ratio") && text.contains("failures by condition"));

    let obs = "0,0.25,0,0.1,0,-0.25,0,0.1";
    let v: serde_json::Value =
        serde_json::from_str(&ok(&["inspect", "--run", &d, "--obs", obs, "--json"])).unwrap();
    assert_eq!(v["learner"], "slicc");
    assert_eq!(v["q_p"].as_array().unwrap().len(), 9);
    assert_eq!(v["q_p"][0].as_array().unwrap().len(), 9);
    let b = v["best_response"].as_u64().unwrap() as usize;
    let leader = v["leader_action"].as_u64().unwrap() as usize;
    // Eq. 6 by hand from the printed table: P's action is closest to the expected value.
    let q = |r: usize, c: usize| v["q_p"][r][c].as_f64().unwrap();
    let (er, ec) = (
        v["expected_pair"][0].as_u64().unwrap() as usize,
        v["expected_pair"][1].as_u64().unwrap() as usize,
    );
    for u in 0..9 {
        assert!((q(leader, b) - q(er, ec)).abs() <= (q(u, b) - q(er, ec)).abs() + 1e-6);
    }
    // The recorded episode renders as a still and as an animation.
    for (name, magic) in [
        ("ep.svg", &b"<svg"[..]),
        ("ep.png", &b"\x89PNG"[..]),
        ("ep.gif", &b"GIF8"[..]),
    ] {
        let out = dir.join(name).display().to_string();
        slicc(&["render", "--trajectory", &t, "--out", &out, "--every", "25"]);
        let bytes = read(&dir.join(name));
        assert!(bytes.starts_with(magic), "{name} is not a valid file");
    }
    // Written whole or not at all: no partial file is left beside the output, and a render
    // that fails leaves the previous picture as it was.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".partial-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let before = read(&dir.join("ep.gif"));
    let gif = dir.join("ep.gif").display().to_string();
    let err = fails(&["render", "--trajectory", &t, "--out", &gif, "--every", "0"]);
    assert!(err.contains("--every") && err.contains("0"), "{err}");
    assert_eq!(read(&dir.join("ep.gif")), before);
    let err = fails(&["render", "--trajectory", &d, "--out", "x.bmp"]);
    assert!(err.contains("error"), "{err}");
    let err = fails(&["render", "--trajectory", &t, "--out", "x.bmp"]);
    assert!(err.contains(".svg or .png"), "{err}");
    let table = ok(&["inspect", "--run", &d, "--obs", obs]);
    assert!(table.contains("eq. 5") && table.contains("eq. 6") && table.contains("w+2"));
    let err = fails(&["inspect", "--run", &d, "--obs", "1,2,3"]);
    assert!(err.contains("8 comma-separated numbers"), "{err}");
    let err = fails(&["inspect", "--run", &d, "--obs", "0,0,x,0,0,0,0,0"]);
    assert!(err.contains("theta_P"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// A team of P and two followers, end to end: train, evaluate with a trajectory, inspect
/// (the followers' best responses and P's slice, eq. 6 by hand), render three robots.
#[test]
fn a_team_with_two_followers_trains_evaluates_inspects_and_renders() {
    let dir = scratch("team");
    let d = dir.display().to_string();
    let mut args = vec![
        "train",
        "--episodes",
        "3",
        "--seed",
        "1",
        "--out",
        &d,
        "-q",
        "--set",
        "env.followers=2",
    ];
    args.extend(SMALL);
    ok(&args);
    let traj = dir.join("traj.csv").display().to_string();
    ok(&[
        "eval",
        "--run",
        &d,
        "--episodes",
        "2",
        "--trajectory",
        &traj,
    ]);
    let header = String::from_utf8(read(&dir.join("traj.csv"))).unwrap();
    assert!(
        header.starts_with("t,time,x_p,y_p,theta_p,v_p,x_i1,"),
        "{header}"
    );
    let obs = "0,0.25,0,0.1,0,-0.25,0,0.1,-0.43,0,0,0.1";
    let v: serde_json::Value =
        serde_json::from_str(&ok(&["inspect", "--run", &d, "--obs", obs, "--json"])).unwrap();
    assert_eq!(v["agents"], serde_json::json!(["P", "I1", "I2"]));
    assert_eq!(v["q_p"].as_array().unwrap().len(), 729);
    let responses: Vec<usize> = v["best_responses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_u64().unwrap() as usize)
        .collect();
    for (j, &b) in responses.iter().enumerate() {
        let q: Vec<f64> = v["q_i"][j]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(q.iter().all(|&x| x <= q[b]), "follower {j}'s best response");
    }
    // P's slice is its payoffs against both responses; its action is the slice's best.
    let q_p = |i: usize| v["q_p"][i].as_f64().unwrap();
    let column = 9 * responses[0] + responses[1];
    let leader = v["leader_action"].as_u64().unwrap() as usize;
    for u in 0..9 {
        assert_eq!(v["p_slice"][u].as_f64().unwrap(), q_p(81 * u + column));
        assert!(q_p(81 * leader + column) >= q_p(81 * u + column));
    }
    assert_eq!(v["joint_action"][0].as_u64().unwrap() as usize, leader);
    let table = ok(&["inspect", "--run", &d, "--obs", obs]);
    assert!(table.contains("Q^I2") && table.contains("eq. 6") && table.contains("played"));
    let err = fails(&[
        "inspect",
        "--run",
        &d,
        "--obs",
        "0,0.25,0,0.1,0,-0.25,0,0.1",
    ]);
    assert!(err.contains("12 comma-separated numbers"), "{err}");
    let out = dir.join("team.png").display().to_string();
    slicc(&["render", "--trajectory", &traj, "--out", &out]);
    assert!(read(&dir.join("team.png")).starts_with(b"\x89PNG"));
    // A learner written for the pair says so.
    let err = fails(&[
        "train",
        "--out",
        &d,
        "--set",
        "learner=nash-dqn",
        "--set",
        "env.followers=2",
        "--force",
    ]);
    assert!(
        err.contains("env.followers")
            && err.contains("slicc, centralized, independent, vdn or qmix"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn config_errors_name_the_file_and_the_key() {
    let dir = scratch("cfg");
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let out = dir.join("out").display().to_string();
    let cases = [
        (
            "unknown.toml",
            "[learn]\nlearnin_rate = 0.1\n",
            vec!["unknown.toml", "learnin_rate"],
        ),
        (
            "type.toml",
            "episodes = \"lots\"\n",
            vec!["type.toml", "episodes"],
        ),
        (
            "range.toml",
            "[env]\ndt = -0.1\n",
            vec!["range.toml", "env.dt", "> 0"],
        ),
        ("syntax.toml", "[env\n", vec!["syntax.toml"]),
        (
            "mismatch.toml",
            "learner = \"centralized\"\n",
            vec!["mismatch.toml", "env.reward", "global"],
        ),
    ];
    for (name, text, needles) in cases {
        let p = write(name, text);
        let err = fails(&["train", "--config", &p, "--out", &out]);
        for n in needles {
            assert!(err.contains(n), "{name}: `{n}` missing from: {err}");
        }
    }
    let err = fails(&["train", "--set", "learn.hiden=3", "--out", &out]);
    assert!(
        err.contains("learn.hiden") && err.contains("hidden"),
        "{err}"
    );
    let err = fails(&["train", "--set", "env.sigma=0", "--out", &out]);
    assert!(err.contains("env.sigma"), "{err}");
    let err = fails(&["train", "--config", "/no/such/file.toml", "--out", &out]);
    assert!(err.contains("/no/such/file.toml"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn unreadable_weights_and_occupied_directories_are_clear_errors() {
    let dir = scratch("bad");
    train(&dir, &paper("slicc-rp-alpha.toml"), "3", "0");
    let d = dir.display().to_string();
    let err = fails(&["train", "--out", &d]);
    assert!(err.contains("--resume") && err.contains("--force"), "{err}");
    let w = dir.join("weights.safetensors");
    let bytes = read(&w);
    std::fs::write(&w, &bytes[..bytes.len() / 3]).unwrap();
    let err = fails(&["eval", "--run", &d]);
    assert!(err.contains("weights.safetensors"), "{err}");
    std::fs::write(&w, b"not a checkpoint").unwrap();
    let err = fails(&["inspect", "--run", &d, "--obs", "0,0,0,0,0,0,0,0"]);
    assert!(err.contains("weights.safetensors"), "{err}");
    let err = fails(&["eval", "--run", "/no/such/run"]);
    assert!(err.contains("/no/such/run"), "{err}");
    // --force starts over.
    let p = paper("slicc-rp-alpha.toml");
    let mut args = vec!["train", "--config", &p];
    args.extend(["--episodes", "2", "--out", &d, "--force", "-q"]);
    args.extend(SMALL);
    ok(&args);
    let rows = String::from_utf8(read(&dir.join("metrics.csv")))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 3);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn config_defaults_print_every_field() {
    let text = ok(&["config", "--defaults"]);
    assert!(text.contains("follower_source") && text.contains("success_min_steps"));
    let resolved = ok(&[
        "config",
        "--config",
        &paper("centralized.toml"),
        "--set",
        "seed=9",
    ]);
    assert!(resolved.contains("seed = 9") && resolved.contains("learner = \"centralized\""));
    let help = ok(&["train", "--help"]);
    assert!(help.contains("--resume") && help.contains("--set"));
}

#[test]
fn printing_into_a_closed_pipe_exits_quietly_and_still_writes_files() {
    // `slicc ... | head -1`: the reader is gone before the first write (its end of the pipe
    // is closed before slicc starts), so every print meets a broken pipe.
    let dir = scratch("pipe");
    std::fs::create_dir_all(&dir).unwrap();
    let trajectory = dir.join("episode.csv");
    let t = trajectory.display().to_string();
    for args in [
        vec!["config", "--defaults"],
        vec![
            "eval",
            "--policy",
            "scripted",
            "--episodes",
            "2",
            "--trajectory",
            &t,
        ],
    ] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_slicc"))
            .args(&args)
            .stdout(writer)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success() && !err.contains("panicked"),
            "slicc {args:?} into a closed pipe: {:?}\n{err}",
            out.status
        );
    }
    let text = String::from_utf8(read(&trajectory)).unwrap();
    assert!(
        text.lines().count() > 2,
        "the trajectory is written: {text}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn render_refuses_non_finite_values_naming_line_and_column() {
    let dir = scratch("render-inf");
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("episode.csv");
    let g = good.display().to_string();
    ok(&[
        "eval",
        "--policy",
        "scripted",
        "--episodes",
        "1",
        "--trajectory",
        &g,
    ]);
    let text = String::from_utf8(read(&good)).unwrap();
    let out = dir.join("x.svg").display().to_string();
    // `x_p` is column 3; line 4 is the third step.
    for bad in ["inf", "NaN", "-inf"] {
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut f: Vec<&str> = lines[3].split(',').collect();
        f[2] = bad;
        lines[3] = f.join(",");
        let p = dir.join(format!("bad-{bad}.csv"));
        std::fs::write(&p, lines.join("\n")).unwrap();
        let err = fails(&[
            "render",
            "--trajectory",
            &p.display().to_string(),
            "--out",
            &out,
        ]);
        assert!(
            err.contains("line 4, column 3 (`x_p`)") && err.contains("not a finite number"),
            "{bad}: {err}"
        );
    }
    let err = fails(&[
        "render",
        "--trajectory",
        &g,
        "--out",
        &out,
        "--target-heading",
        "nan",
    ]);
    assert!(err.contains("--target-heading"), "{err}");
    let missing = dir.join("no-such-dir").join("x.png").display().to_string();
    let err = fails(&["render", "--trajectory", &g, "--out", &missing]);
    assert!(
        err.contains("does not exist") && err.contains("no-such-dir"),
        "{err}"
    );
    ok(&["render", "--trajectory", &g, "--out", &out]);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn training_off_a_terminal_logs_plain_progress_lines() {
    // stderr is a pipe here, as in a Slurm log: no progress bar, but a start line and one line
    // every 100 episodes.
    let dir = scratch("plain-log");
    let d = dir.display().to_string();
    let config = paper("slicc-rp-alpha.toml");
    let mut args = vec![
        "train",
        "--config",
        &config,
        "--episodes",
        "200",
        "--out",
        &d,
    ];
    args.extend(SMALL);
    let out = slicc(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains(&format!("training slicc in {d} (200 episodes)")),
        "{err}"
    );
    assert!(
        err.contains("episode 100/200 |") && err.contains("episode 200/200 |"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn out_of_range_flags_are_refused_with_what_is_allowed() {
    let dir = scratch("flags");
    let d = dir.display().to_string();
    for (args, want) in [
        (
            vec!["train", "--episodes", "-5"],
            "give a whole number, 1 or more",
        ),
        (
            vec!["train", "--episodes", "0"],
            "give a whole number, 1 or more",
        ),
        (
            vec!["train", "--resume", &d, "--out", "elsewhere"],
            "a resumed run stays in its directory",
        ),
        (vec!["report", &d, "--window", "0"], "--window 0"),
        (vec!["report", &d, "--resamples", "0"], "--resamples 0"),
        (vec!["bench", "--steps", "0"], "--steps"),
    ] {
        let err = fails(&args);
        assert!(err.contains(want), "{args:?}: {err}");
    }
}

#[test]
fn the_matrix_benchmark_runs_by_steps_skips_what_is_done_and_reports_epymarls_returns() {
    let dir = scratch("benchmark");
    let d = dir.display().to_string();
    let args = [
        "experiment",
        "benchmark",
        "--out",
        &d,
        "--tasks",
        "matrix-climbing",
        "--learners",
        "slicc,vdn",
        "--seeds",
        "2",
        "--steps",
        "200",
        "--eval-every",
        "100",
        "--eval-episodes",
        "2",
        "-q",
    ];
    let out = ok(&args);
    assert!(out.contains("| matrix-climbing__slicc | 2 |"), "{out}");
    assert!(out.contains("| matrix-climbing__vdn | 2 |"), "{out}");
    let eval =
        String::from_utf8(read(&dir.join("runs/matrix-climbing__vdn/seed1/eval.csv"))).unwrap();
    let steps: Vec<&str> = eval
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap())
        .collect();
    assert_eq!(steps, ["0", "100", "200"]);
    // Again: every run is found complete, and the same report comes out.
    let weights = dir.join("runs/matrix-climbing__slicc/seed0/weights.safetensors");
    let before = read(&weights);
    assert_eq!(ok(&args), out);
    assert_eq!(read(&weights), before);
    // The grid is a sweep the `slicc sweep` commands read.
    let listed = ok(&[
        "sweep",
        "list",
        &dir.join("grid.toml").display().to_string(),
    ]);
    assert_eq!(listed.lines().count(), 1 + 4, "{listed}");
    let e = fails(&["experiment", "benchmark", "--tasks", "mpe-spread-3"]);
    assert!(e.contains("python -m slicc.benchmark"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn completions_and_man_pages_cover_every_command() {
    let dir = scratch("shell");
    let out_dir = dir.join("man");
    let out_arg = out_dir.to_str().unwrap();
    for shell in ["bash", "zsh", "fish"] {
        let script = ok(&["completions", shell]);
        for command in ["train", "eval", "experiment", "transfer", "completions"] {
            assert!(script.contains(command), "{shell} lacks {command}");
        }
        // The flags of a subcommand are completed too.
        assert!(script.contains("episodes"), "{shell}");
    }
    assert!(fails(&["completions", "tcsh"]).contains("possible values"));
    let out = ok(&["man", "--out", out_arg]);
    assert!(out.contains("man pages"), "{out}");
    let train = String::from_utf8(read(&out_dir.join("slicc-train.1"))).unwrap();
    assert!(train.starts_with(".ie") || train.contains(".TH"), "{train}");
    assert!(
        train.contains("episodes") && train.contains("resume"),
        "{train}"
    );
    for page in ["slicc.1", "slicc-experiment-paper.1", "slicc-sweep-run.1"] {
        assert!(out_dir.join(page).is_file(), "{page}");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_task_without_success_is_trained_without_a_success_figure() {
    let dir = scratch("no-success");
    let out = dir.join("m");
    let out = ok(&[
        "train",
        "--set",
        "task.name=matrix",
        "--set",
        "task.args.game=climbing",
        "--episodes",
        "4",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    // The matrix games report no success: a success ratio of 0 would be a false figure.
    assert!(
        out.contains("done: slicc, 4 episodes") && !out.contains("success ratio"),
        "{out}"
    );
    assert!(out.contains("team return"), "{out}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_config_where_no_episode_can_succeed_is_trained_with_a_warning() {
    let dir = scratch("impossible");
    let out = slicc(&[
        "train",
        "--episodes",
        "1",
        "--set",
        "env.episode.success_min_steps=500",
        "--out",
        dir.join("r").to_str().unwrap(),
        "-q",
    ]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "warning: env.episode.success_min_steps = 500 is above env.episode.max_steps = 200"
        ),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// `SLICC_KERNELS` chooses the kernels' instruction set, and every path this CPU has trains
/// to the same bits: the metrics and the weights of a short run are byte-identical. (Hidden
/// width 100 leaves every kernel a tail past its whole vector blocks.) A path the CPU lacks is
/// refused with what it has, and reported as skipped.
#[test]
fn every_kernel_path_trains_to_the_same_bits() {
    let config = paper("slicc-rp-alpha.toml");
    let run = |path: &str, dir: &Path| {
        let d = dir.display().to_string();
        let mut args = vec![
            "train",
            "--config",
            &config,
            "--episodes",
            "5",
            "--seed",
            "2",
            "--out",
            &d,
            "-q",
        ];
        args.extend(SMALL);
        args.extend(["--set", "learn.hidden=100"]);
        std::process::Command::new(env!("CARGO_BIN_EXE_slicc"))
            .args(&args)
            .env("SLICC_KERNELS", path)
            .output()
            .expect("the slicc binary runs")
    };
    let mut ran = Vec::new();
    for path in ["avx512", "avx2", "portable"] {
        let dir = scratch(&format!("kernels-{path}"));
        let out = run(path, &dir);
        let err = String::from_utf8_lossy(&out.stderr);
        if !out.status.success() {
            assert!(err.contains("this CPU lacks"), "{path}: {err}");
            assert!(
                err.contains("portable"),
                "the refusal says what the CPU has: {err}"
            );
            eprintln!(
                "slicc test every_kernel_path_trains_to_the_same_bits: SKIPPED the {path} path (this CPU lacks it)"
            );
            continue;
        }
        eprintln!("slicc test every_kernel_path_trains_to_the_same_bits: ran the {path} path");
        let timing = String::from_utf8(read(&dir.join("timing.csv"))).unwrap();
        assert!(timing.starts_with("episode,wall_seconds,steps_per_second,kernels\n"));
        assert!(
            timing
                .lines()
                .skip(1)
                .all(|l| l.ends_with(&format!(",{path}"))),
            "{timing}"
        );
        ran.push((
            path,
            read(&dir.join("metrics.csv")),
            read(&dir.join("weights.safetensors")),
        ));
        std::fs::remove_dir_all(dir).unwrap();
    }
    assert!(
        ran.iter().any(|r| r.0 == "portable"),
        "the portable path always runs"
    );
    for (path, metrics, weights) in &ran[1..] {
        assert!(
            metrics == &ran[0].1,
            "{path}: metrics.csv differs from {}'s",
            ran[0].0
        );
        assert!(
            weights == &ran[0].2,
            "{path}: weights differ from {}'s",
            ran[0].0
        );
    }
    // A value naming no path is refused before anything runs.
    let dir = scratch("kernels-bad");
    let out = run("sse9", &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("SLICC_KERNELS=\"sse9\" names no kernel path: use avx512, avx2 or portable"),
        "{err}"
    );
    assert!(!dir.exists(), "nothing is created");
}
