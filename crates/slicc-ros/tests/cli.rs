//! The `slicc-ros` binary refusing what it cannot do, before it opens the network: each case
//! must end (within a generous bound) with an error naming what is wrong.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A scratch directory of the test's own.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("slicc-ros-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `slicc-ros args` in `dir` on the test's own DDS domain; a process still running after
/// `limit` is killed and the test fails (what the refusals below replaced was a node that
/// started, or a loop deaf to signals).
fn slicc_ros(dir: &Path, args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_slicc-ros"))
        .args(args)
        .current_dir(dir)
        .env("ROS_DOMAIN_ID", common::domain(80).to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("slicc-ros runs");
    let start = Instant::now();
    while child.try_wait().expect("a status").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "slicc-ros {args:?} still running after {limit:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

const LIMIT: Duration = Duration::from_secs(60);

#[test]
fn a_nodes_own_section_is_used_without_a_namespace_on_the_command_line() {
    let dir = scratch("section");
    let run = common::fixture();
    std::fs::write(
        dir.join("p.yaml"),
        format!(
            "/robot_i/slicc_introspective: {{ros__parameters: {{watchdog: -1}}}}\n\
             /**: {{ros__parameters: {{run: {}, role: introspective}}}}\n",
            run.display()
        ),
    )
    .unwrap();
    let out = slicc_ros(&dir, &["robot", "--params", "p.yaml"], LIMIT);
    let e = stderr(&out);
    assert!(!out.status.success(), "{e}");
    assert!(e.contains("watchdog = -1") && e.contains("p.yaml"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_far_episode_is_refused_at_once() {
    let dir = scratch("episode");
    let run = common::fixture();
    let run = run.to_str().unwrap();
    let start = Instant::now();
    let out = slicc_ros(
        &dir,
        &["sim", "--run", run, "--episode", "18446744073709551615"],
        LIMIT,
    );
    let e = stderr(&out);
    assert!(!out.status.success(), "{e}");
    assert!(
        e.contains("--episode 18446744073709551615") && e.contains("0 to 1000000"),
        "{e}"
    );
    eprintln!("refused in {:?}", start.elapsed());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_name_ros_2_refuses_is_said_with_its_rule_before_dds_starts() {
    let dir = scratch("names");
    let run = common::fixture();
    let run = run.to_str().unwrap();
    for (namespace, says) in [
        ("/1robot", "the part `1robot` starts with the digit `1`"),
        ("robot_p", "must start with `/`"),
        ("/robot-p", "holds `-`"),
    ] {
        let out = slicc_ros(
            &dir,
            &[
                "robot",
                "--run",
                run,
                "--role",
                "prosocial",
                "--namespace",
                namespace,
            ],
            LIMIT,
        );
        let e = stderr(&out);
        assert!(!out.status.success(), "{e}");
        // Before: `BadChar('?')`, a character the input did not hold.
        assert!(e.contains(says) && e.contains("ROS 2 allows"), "{e}");
        assert!(!e.contains("Bad"), "{e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_deeply_nested_params_file_is_refused_at_once() {
    let dir = scratch("deep");
    // The 200 KB of `run: [[[...]]]`: 76 s to refuse before, deaf to SIGTERM.
    let deep = format!("run: {}{}\n", "[".repeat(100_000), "]".repeat(100_000));
    std::fs::write(dir.join("deep.yaml"), deep).unwrap();
    let start = Instant::now();
    let out = slicc_ros(&dir, &["robot", "--params", "deep.yaml"], LIMIT);
    let e = stderr(&out);
    assert!(!out.status.success(), "{e}");
    assert!(
        e.contains("deep.yaml") && e.contains("more than 32 deep"),
        "{e}"
    );
    eprintln!("refused in {:?}", start.elapsed());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The stderr of `slicc-ros args` up to its line that holds `until`, then the node is
/// killed (a robot node runs until stopped); fails after `limit`.
fn stderr_until(args: &[&str], until: &str, limit: Duration) -> String {
    use std::io::{BufRead, BufReader};
    let mut child = Command::new(env!("CARGO_BIN_EXE_slicc-ros"))
        .args(args)
        .env("ROS_DOMAIN_ID", common::domain(80).to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("slicc-ros runs");
    let (tx, rx) = std::sync::mpsc::channel();
    let err = child.stderr.take().unwrap();
    let until = until.to_owned();
    std::thread::spawn(move || {
        let mut text = String::new();
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            text.push_str(&line);
            text.push('\n');
            if line.contains(&until) {
                break;
            }
        }
        let _ = tx.send(text);
    });
    let text = rx.recv_timeout(limit);
    let _ = child.kill();
    let _ = child.wait();
    text.expect("the line came in time")
}

#[test]
fn a_kobuki_is_driven_unscaled_by_default_and_between_is_warned_about() {
    let run = common::fixture();
    let run = run.to_str().unwrap();
    let args = [
        "robot",
        "--run",
        run,
        "--role",
        "prosocial",
        "--robot",
        "kobuki",
    ];
    // Before: the default was `between`, k_v 3.182, which drops the object.
    let e = stderr_until(&args, "k_v", LIMIT);
    assert!(
        e.contains("k_v 1.000, k_w 1.000") && !e.contains("warning"),
        "{e}"
    );
    let between: Vec<&str> = args
        .iter()
        .copied()
        .chain(["--scaling", "between"])
        .collect();
    let e = stderr_until(&between, "k_v", LIMIT);
    assert!(
        e.contains("warning: --scaling between on a kobuki") && e.contains("329 of 500"),
        "{e}"
    );
}
