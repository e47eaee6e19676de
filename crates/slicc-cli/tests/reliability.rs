//! Reliability, as a user meets it: a run killed with SIGKILL at any moment and resumed ends
//! byte-identical to an uninterrupted run; Ctrl-C checkpoints and exits; damaged checkpoints
//! are refused with a reason and an older one is used; a diverging run stops cleanly.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slicc"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the slicc binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slicc-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn config() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/paper/slicc-rp-alpha.toml")
        .display()
        .to_string()
}

/// Small, fast settings for every run of these tests, as `--set` pairs.
const SMALL_SETS: [&str; 6] = [
    "learn.hidden=128",
    "env.episode.max_steps=60",
    "env.episode.success_min_steps=40",
    "output.checkpoint_every=2",
    "eval.every=4",
    "eval.episodes=3",
];

/// A run that checkpoints every 2 episodes and takes a few seconds.
fn train_args(out: &Path, episodes: usize) -> Vec<String> {
    let mut a: Vec<String> = [
        "train",
        "--config",
        &config(),
        "--out",
        &out.display().to_string(),
        "--episodes",
        &episodes.to_string(),
        "--seed",
        "8",
        "-q",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for s in SMALL_SETS {
        a.push("--set".into());
        a.push(s.into());
    }
    a
}

/// `slicc train` with [`train_args`], to the end.
fn train_fresh(out: &Path, episodes: usize) -> Output {
    run(&train_args(out, episodes)
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>())
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn assert_same_run(a: &Path, b: &Path) {
    for f in ["metrics.csv", "eval.csv", "weights.safetensors"] {
        assert!(
            read(&a.join(f)) == read(&b.join(f)),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// `(length, total_steps)` of each episode of a finished run's metrics.csv.
fn episode_lengths(dir: &Path) -> Vec<(u64, u64)> {
    let text = String::from_utf8(read(&dir.join("metrics.csv"))).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[1].parse().unwrap(), f[2].parse().unwrap())
        })
        .collect()
}

#[test]
fn killed_at_any_moment_then_resume_equals_an_uninterrupted_run() {
    // Deaths are placed by progress, not by the clock, so the test means the same on any
    // machine: `SLICC_KILL_AT_STEP` aborts in the middle of a given environment step (the
    // transition not yet stored or learned from), `SLICC_CRASH_DURING_WRITE` half-way through a
    // given file write. Each process but the last dies; each resume starts from whatever the
    // death before left on disk.
    let episodes = 40;
    let reference = scratch("kill-ref");
    let out = train_fresh(&reference, episodes);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lengths = episode_lengths(&reference);
    assert_eq!(lengths.len(), episodes);
    // The middle step of episode `e` (1-based), the step in the episode it is, and the global
    // step number.
    let middle = |e: usize| {
        let (len, end) = lengths[e - 1];
        assert!(len >= 3, "episode {e} is too short to die in its middle");
        (len / 2, end - len + len / 2)
    };
    enum Death {
        /// In the middle of this episode (1-based).
        MidEpisode(usize),
        /// Half-way through this write (`NAME:N`, counted within the process).
        MidWrite(&'static str),
    }
    let deaths = [
        Death::MidEpisode(3),
        Death::MidWrite("ckpt-:2"),
        Death::MidEpisode(9),
        Death::MidWrite("weights:1"),
        Death::MidEpisode(10),
        Death::MidWrite("metrics:1"),
        Death::MidEpisode(23),
        Death::MidWrite("ckpt-:3"),
        Death::MidEpisode(40),
    ];
    let victim = scratch("kill-victim");
    for (i, death) in deaths.iter().enumerate() {
        let args: Vec<String> = if i == 0 {
            train_args(&victim, episodes)
        } else {
            ["train", "--resume", &victim.display().to_string(), "-q"]
                .map(String::from)
                .to_vec()
        };
        let (var, value, expected) = match *death {
            Death::MidEpisode(e) => {
                let (t, step) = middle(e);
                let line = format!("killed at environment step {step}, step {t} of episode {e}");
                ("SLICC_KILL_AT_STEP", step.to_string(), line)
            }
            Death::MidWrite(spec) => (
                "SLICC_CRASH_DURING_WRITE",
                spec.to_string(),
                "aborted half-way through writing".to_string(),
            ),
        };
        let out = bin().args(&args).env(var, &value).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(&expected),
            "death {i} ({var}={value}) must kill the process with {expected:?}; it printed:\n{err}"
        );
    }
    let out = run(&["train", "--resume", &victim.display().to_string(), "-q"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same_run(&reference, &victim);
    std::fs::remove_dir_all(reference).unwrap();
    std::fs::remove_dir_all(victim).unwrap();
}

/// An uninterrupted 12-episode run, and the same run aborted by `SLICC_CRASH_DURING_WRITE =
/// crash` (checked to have died); `(reference, victim)`.
fn crashed_run(name: &str, crash: &str) -> (PathBuf, PathBuf) {
    let reference = scratch(&format!("{name}-ref"));
    let out = train_fresh(&reference, 12);
    assert!(out.status.success());
    let victim = scratch(name);
    let out = bin()
        .args(train_args(&victim, 12))
        .env("SLICC_CRASH_DURING_WRITE", crash)
        .output()
        .unwrap();
    assert!(
        !out.status.success(),
        "the injected crash must kill the process"
    );
    (reference, victim)
}

/// Resumes `victim` and checks it ends as `reference`; removes both.
fn resume_equals(reference: PathBuf, victim: PathBuf) {
    let out = run(&["train", "--resume", &victim.display().to_string(), "-q"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_same_run(&reference, &victim);
    std::fs::remove_dir_all(reference).unwrap();
    std::fs::remove_dir_all(victim).unwrap();
}

#[test]
fn a_crash_in_the_middle_of_a_checkpoint_write_then_resume_equals_an_uninterrupted_run() {
    // Abort half-way through writing the third checkpoint (after episode 6).
    let (reference, victim) = crashed_run("midwrite", "ckpt-:3");
    let ckpts = victim.join("checkpoints");
    assert!(
        ckpts.join(".ckpt-000006.safetensors.tmp").exists(),
        "a half-written temporary file is left"
    );
    assert!(
        !ckpts.join("ckpt-000006.safetensors").exists(),
        "the checkpoint never appeared"
    );
    resume_equals(reference, victim);
}

#[test]
fn a_crash_while_writing_the_last_weights_then_resume_equals_an_uninterrupted_run() {
    // The weights are written before each checkpoint. Were it the other way round, the last
    // checkpoint would be on disk here, the run would look finished, and `weights.safetensors`
    // would keep the checkpoint before. One weights write per checkpoint (every 2 of the 12
    // episodes): the 6th is the last.
    let (reference, victim) = crashed_run("lastweights", "weights:6");
    assert!(
        !crate_complete(&victim, 12),
        "the last checkpoint must not exist before its weights"
    );
    resume_equals(reference, victim);
}

fn crate_complete(dir: &Path, episodes: usize) -> bool {
    dir.join("checkpoints")
        .join(format!("ckpt-{episodes:06}.safetensors"))
        .exists()
}

/// Waits (by polling the run directory, with no deadline) until `path` exists or `child` has
/// exited; whether it exists.
fn wait_for(path: &Path, child: &mut std::process::Child) -> bool {
    loop {
        if path.exists() {
            return true;
        }
        if child.try_wait().unwrap().is_some() {
            return path.exists();
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// A command stopped by a signal and continued.
struct Interruption<'a> {
    /// The command.
    args: &'a [&'a str],
    /// The run directory whose first checkpoint (after episode 2 of `episodes`) triggers the
    /// signal: observed progress, never a fixed time, so it lands mid-run on any machine.
    run: &'a Path,
    episodes: usize,
    /// `INT`, `TERM` or `HUP`.
    signal: &'a str,
    /// What the stopped command must say (besides "interrupted after episode").
    said: &'a str,
    /// The command that continues it.
    resume: &'a [&'a str],
}

/// Runs `i.args`, signals it at its first checkpoint, checks that it exits 130 saying so and
/// leaves the run unfinished (and whatever `stopped` checks), runs `i.resume`, and checks that
/// the run ends as `reference` did.
fn interrupt_then_continue(i: Interruption, stopped: &dyn Fn(), reference: &Path) {
    let mut child = bin()
        .args(i.args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let first = i.run.join("checkpoints/ckpt-000002.safetensors");
    assert!(
        wait_for(&first, &mut child),
        "SIG{}: no first checkpoint",
        i.signal
    );
    let pid = child.id().to_string();
    let sent = Command::new("kill")
        .args([format!("-{}", i.signal), pid])
        .status();
    assert!(sent.unwrap().success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "SIG{}: {err}", i.signal);
    assert!(
        err.contains("interrupted after episode") && err.contains(i.said),
        "SIG{}: {err}",
        i.signal
    );
    assert!(
        !crate_complete(i.run, i.episodes),
        "SIG{} must land before the end",
        i.signal
    );
    stopped();
    let out = run(i.resume);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_same_run(reference, i.run);
}

#[test]
fn ctrl_c_sigterm_and_sighup_write_a_checkpoint_and_exit_cleanly() {
    let episodes = 200;
    let reference = scratch("int-ref");
    let out = train_fresh(&reference, episodes);
    assert!(out.status.success());
    for signal in ["INT", "TERM", "HUP"] {
        let victim = scratch(&format!("int-victim-{signal}"));
        let args = train_args(&victim, episodes);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let dir = victim.display().to_string();
        let interruption = Interruption {
            args: &args,
            run: &victim,
            episodes,
            signal,
            said: "--resume",
            resume: &["train", "--resume", &dir, "-q"],
        };
        interrupt_then_continue(interruption, &|| {}, &reference);
        std::fs::remove_dir_all(victim).unwrap();
    }
    std::fs::remove_dir_all(reference).unwrap();
}

#[test]
fn damaged_checkpoints_are_refused_and_an_older_one_is_used() {
    let reference = scratch("bad-ref");
    let out = train_fresh(&reference, 8);
    assert!(out.status.success());
    for damage in ["truncate", "flip", "garbage"] {
        let dir = scratch(&format!("bad-{damage}"));
        let out = train_fresh(&dir, 6);
        assert!(out.status.success());
        let newest = dir.join("checkpoints/ckpt-000006.safetensors");
        let mut bytes = read(&newest);
        match damage {
            "truncate" => bytes.truncate(bytes.len() * 2 / 3),
            "flip" => {
                let i = bytes.len() - 1000;
                bytes[i] ^= 0x04;
            }
            _ => bytes = b"definitely not a checkpoint".to_vec(),
        }
        std::fs::write(&newest, &bytes).unwrap();
        // A crash during a checkpoint write leaves only a temporary file beside the real ones.
        let tmp = dir.join("checkpoints/.ckpt-000008.safetensors.tmp");
        std::fs::write(tmp, &bytes[..bytes.len().min(100)]).unwrap();
        let out = run(&[
            "train",
            "--resume",
            &dir.display().to_string(),
            "--episodes",
            "8",
            "-q",
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert!(
            err.contains("skipping checkpoint") && err.contains("ckpt-000006"),
            "{damage}: {err}"
        );
        let reason = if damage == "flip" {
            "checksum mismatch"
        } else {
            "not a readable checkpoint"
        };
        assert!(err.contains(reason), "{damage}: {err}");
        assert!(
            err.contains("ckpt-000004") && err.contains("(episode 4)"),
            "{damage}: {err}"
        );
        assert_same_run(&reference, &dir);
        assert!(
            dir.join("checkpoints/ckpt-000006.safetensors.damaged")
                .exists()
                || dir.join("checkpoints/ckpt-000006.safetensors").exists(),
            "the damaged checkpoint is set aside, not silently deleted"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
    std::fs::remove_dir_all(reference).unwrap();
}

#[test]
fn resume_refuses_to_erase_a_run_whose_checkpoints_are_all_damaged() {
    let dir = scratch("all-bad");
    let out = train_fresh(&dir, 4);
    assert!(out.status.success());
    for entry in std::fs::read_dir(dir.join("checkpoints")).unwrap() {
        std::fs::write(entry.unwrap().path(), b"damaged").unwrap();
    }
    let metrics = read(&dir.join("metrics.csv"));
    let config = read(&dir.join("config.toml"));
    let out = run(&[
        "train",
        "--resume",
        &dir.display().to_string(),
        "--episodes",
        "6",
        "-q",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("no checkpoint could be used") && err.contains("--force"),
        "{err}"
    );
    // Each checkpoint's path once, then why it was refused.
    let ckpt = dir.join("checkpoints").join("ckpt-000004.safetensors");
    let shown = ckpt.display().to_string();
    assert_eq!(err.matches(&shown).count(), 1, "{err}");
    assert!(
        err.contains(&format!("{shown}: not a readable checkpoint")),
        "{err}"
    );
    assert_eq!(
        read(&dir.join("metrics.csv")),
        metrics,
        "the metrics must be untouched"
    );
    assert_eq!(
        read(&dir.join("config.toml")),
        config,
        "a refused resume leaves the episode budget as it was"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_resume_can_extend_a_run_but_never_shrink_it() {
    let dir = scratch("shrink");
    let out = train_fresh(&dir, 4);
    assert!(out.status.success());
    let config = read(&dir.join("config.toml"));
    let d = dir.display().to_string();
    let out = run(&["train", "--resume", &d, "--episodes", "2", "-q"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("has 4 episodes") && err.contains("--episodes 2"),
        "{err}"
    );
    assert_eq!(
        read(&dir.join("config.toml")),
        config,
        "config.toml unchanged"
    );
    let out = run(&["train", "--resume", &d, "--episodes", "6", "-q"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(read(&dir.join("config.toml"))).unwrap();
    assert!(text.contains("episodes = 6"), "{text}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_diverging_run_stops_with_the_network_and_episode_and_keeps_its_checkpoint() {
    let dir = scratch("nan");
    let mut args = train_args(&dir, 30);
    args.extend(["--set".into(), "learn.learning_rate=1e30".into()]);
    let out = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "an absurd learning rate must diverge"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("diverged") && err.contains("episode"), "{err}");
    assert!(
        err.contains("network P") || err.contains("network I"),
        "{err}"
    );
    // Every checkpoint left behind loads, and holds only finite numbers.
    let ckpts: Vec<PathBuf> = std::fs::read_dir(dir.join("checkpoints"))
        .map(|it| it.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    for c in &ckpts {
        slicc::checkpoint::StateReader::from_bytes(&read(c), "ckpt")
            .expect("a left-behind checkpoint verifies");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_resumed_runs_summary_covers_its_earlier_episodes() {
    let dir = scratch("summary");
    let out = train_fresh(&dir, 4);
    assert!(out.status.success());
    let first = String::from_utf8_lossy(&out.stdout).to_string();
    let d = dir.display().to_string();
    let tb_files = || std::fs::read_dir(dir.join("tb")).unwrap().count();
    let before = tb_files();
    // Resuming the finished run: the same summary, no rate, no new TensorBoard file.
    let out = run(&["train", "--resume", &d, "-q"]);
    let again = String::from_utf8_lossy(&out.stdout).to_string();
    let summary = |s: &str| {
        let line = s
            .lines()
            .find(|l| l.starts_with("done:"))
            .unwrap()
            .to_owned();
        line[..line.find("success ratio").unwrap() + 19].to_owned()
    };
    assert_eq!(summary(&first), summary(&again), "{first}\n{again}");
    assert!(
        again.contains("already finished: nothing left to train"),
        "{again}"
    );
    assert_eq!(tb_files(), before);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_second_process_on_a_run_directory_is_refused_and_nothing_is_lost() {
    let episodes = 200;
    let reference = scratch("lock-ref");
    let out = train_fresh(&reference, episodes);
    assert!(out.status.success());
    let dir = scratch("lock");
    let mut first = bin()
        .args(train_args(&dir, episodes))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // While the first process is writing (its first checkpoint is there, the run is not
    // done), a resume and a fresh train on the same directory are both refused.
    let ckpt = dir.join("checkpoints").join("ckpt-000002.safetensors");
    assert!(wait_for(&ckpt, &mut first), "no first checkpoint");
    let d = dir.display().to_string();
    let pid = format!("pid {}", first.id());
    let mut fresh = train_args(&dir, episodes);
    fresh.push("--force".into());
    for args in [
        vec![
            "train".to_string(),
            "--resume".into(),
            d.clone(),
            "-q".into(),
        ],
        fresh,
    ] {
        let out = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success()
                && err.contains("being written by another slicc process")
                && err.contains(&pid),
            "{args:?}: {err}"
        );
    }
    let out = first.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The first process wrote every episode, exactly as a run alone would.
    assert_same_run(&reference, &dir);
    // Its lock ended with it: a resume now goes ahead.
    let out = run(&["train", "--resume", &d, "-q"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(reference).unwrap();
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_damaged_metrics_row_is_refused_at_resume() {
    let dir = scratch("garbage-row");
    let out = train_fresh(&dir, 4);
    assert!(out.status.success());
    let metrics = dir.join("metrics.csv");
    let text = String::from_utf8(read(&metrics)).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[2] = "2,garbage,,";
    std::fs::write(&metrics, lines.join("\n") + "\n").unwrap();
    let d = dir.display().to_string();
    let out = run(&["train", "--resume", &d, "--episodes", "6", "-q"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("line 3 is damaged") && err.contains("metrics.csv"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_metrics_row_holding_nan_inf_or_an_overflowing_number_is_damage_at_resume_and_in_reports() {
    let dir = scratch("non-finite-row");
    assert!(train_fresh(&dir, 4).status.success());
    let metrics = dir.join("metrics.csv");
    let good = String::from_utf8(read(&metrics)).unwrap();
    let d = dir.display().to_string();
    for bad in ["NaN", "inf", "1e400"] {
        // The reward of episode 2 (line 3) made non-finite.
        let mut lines: Vec<String> = good.lines().map(String::from).collect();
        let column = lines[0].split(',').position(|h| h == "reward").unwrap();
        let mut fields: Vec<&str> = lines[2].split(',').collect();
        fields[column] = bad;
        lines[2] = fields.join(",");
        std::fs::write(&metrics, lines.join("\n") + "\n").unwrap();
        let out = run(&[
            "report",
            &d,
            "--out",
            &dir.join("report").display().to_string(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success()
                && err.contains("line 3, column")
                && err.contains("not a finite number"),
            "{bad}: {err}"
        );
        let out = run(&["train", "--resume", &d, "--episodes", "6", "-q"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains("line 3 is damaged"),
            "{bad}: {err}"
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn networks_too_big_for_the_address_space_limit_are_refused_before_anything_is_written() {
    // Under `ulimit -v` 4 GB a three-follower team of 65 536 hidden units (about 10 GB of
    // networks) used to abort in an allocation (exit 134), leaving .lock and config.toml.
    let dir = scratch("ulimit");
    let script = format!(
        "ulimit -v 4000000 && exec {} train --set env.followers=3 --set learn.hidden=65536 --out {} -q",
        env!("CARGO_BIN_EXE_slicc"),
        dir.display()
    );
    let out = std::process::Command::new("sh")
        .args(["-c", &script])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("learn.hidden") && err.contains("the networks would need"),
        "{err}"
    );
    assert!(!dir.exists(), "{} was created", dir.display());
}

#[test]
fn a_deleted_config_toml_is_restored_from_the_checkpoint_on_resume() {
    let reference = scratch("config-ref");
    assert!(train_fresh(&reference, 6).status.success());
    let dir = scratch("config-gone");
    assert!(train_fresh(&dir, 4).status.success());
    let config = read(&dir.join("config.toml"));
    std::fs::remove_file(dir.join("config.toml")).unwrap();
    let d = dir.display().to_string();
    let out = run(&["train", "--resume", &d, "--episodes", "6", "-q"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("config.toml was missing: written again from"),
        "{err}"
    );
    // The same run as one never interrupted, and the same config but for its budget.
    assert_same_run(&reference, &dir);
    let restored = String::from_utf8(read(&dir.join("config.toml"))).unwrap();
    let before = String::from_utf8(config).unwrap();
    assert_eq!(
        restored.replace("episodes = 6", "episodes = 4"),
        before,
        "the restored config differs beyond its budget"
    );
    // With neither config.toml nor a checkpoint there is no run to resume.
    std::fs::remove_file(dir.join("config.toml")).unwrap();
    std::fs::remove_dir_all(dir.join("checkpoints")).unwrap();
    let out = run(&["train", "--resume", &d, "-q"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("no run to resume here"));
    std::fs::remove_dir_all(reference).unwrap();
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn experiments_and_sweep_runs_checkpoint_on_sigterm_and_continue_exactly() {
    // Signalled at observed progress: run 0's first checkpoint (episode 2 of 100) exists.
    let episodes = 100;
    let reference = scratch("exp-ref");
    let mut args = train_args(&reference, episodes);
    let seed = args.iter().position(|a| a == "--seed").unwrap() + 1;
    args[seed] = "0".into();
    let out = run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success());

    // `experiment paper`: 4 runs on 2 threads; SIGTERM stops the two running ones.
    let root = scratch("exp-paper");
    let dir = root.display().to_string();
    let episodes_text = episodes.to_string();
    let mut exp = vec![
        "experiment",
        "paper",
        "--seeds",
        "1",
        "--episodes",
        &episodes_text,
        "--jobs",
        "2",
        "--out",
        &dir,
        "-q",
    ];
    for s in SMALL_SETS {
        exp.extend(["--set", s]);
    }
    let run0 = root.join("slicc-rp-alpha/seed0");
    let no_report = || {
        assert!(
            !root.join("report").exists(),
            "no report from unfinished runs"
        )
    };
    let interruption = Interruption {
        args: &exp,
        run: &run0,
        episodes,
        signal: "TERM",
        said: "run the same command again",
        resume: &exp,
    };
    interrupt_then_continue(interruption, &no_report, &reference);
    // (Its report is written once every run is complete.)
    assert!(root.join("report/report.md").exists());

    // `sweep run --index 0` (a Slurm array task): the same, then the same command continues.
    let sweep_dir = scratch("exp-sweep");
    std::fs::create_dir_all(&sweep_dir).unwrap();
    let sweep = sweep_dir.join("sweep.toml");
    let sets: Vec<String> = SMALL_SETS.iter().map(|s| format!("\"{s}\"")).collect();
    std::fs::write(
        &sweep,
        format!(
            "out = \"{}\"\nconfigs = [\"{}\"]\nseeds = [0]\nepisodes = {episodes}\nset = [{}]\n",
            sweep_dir.join("out").display(),
            config(),
            sets.join(", ")
        ),
    )
    .unwrap();
    let s = sweep.display().to_string();
    let task = ["sweep", "run", &s, "--index", "0", "-q"];
    let run0 = sweep_dir.join("out/slicc-rp-alpha/seed0");
    let interruption = Interruption {
        args: &task,
        run: &run0,
        episodes,
        signal: "TERM",
        said: "--index 0",
        resume: &task,
    };
    interrupt_then_continue(interruption, &|| {}, &reference);
    for d in [reference, root, sweep_dir] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
