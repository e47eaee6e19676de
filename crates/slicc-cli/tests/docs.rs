//! The docs, kept true: every `slicc` command in the README's and docs/'s `sh` blocks runs as
//! written (scaled down: fewer episodes and seeds), in page order, in one scratch folder; and
//! docs/outputs.md's column tables are the headers the code writes.

mod common;

use common::{ok, root, scratch};
use std::path::Path;
use std::process::Command;

/// The pages whose commands are run, in order (later pages read the README's run).
const PAGES: [&str; 7] = [
    "README.md",
    "docs/custom-tasks.md",
    "docs/experiments.md",
    "docs/learning.md",
    "docs/physics.md",
    "docs/python.md",
    "docs/task.md",
];

/// Every `slicc ...` command of `page`'s `sh` blocks, continuations joined, with the README's
/// `cargo run --release -p slicc-cli --` spelled as the `slicc` it runs.
fn commands(page: &str) -> Vec<String> {
    let text = std::fs::read_to_string(root().join(page)).unwrap();
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for line in text.lines() {
        if let Some(tag) = line.trim_start().strip_prefix("```") {
            in_sh = !in_sh && tag.trim() == "sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        pending.push_str(line.trim());
        if pending.ends_with('\\') {
            pending.pop();
            pending.push(' ');
            continue;
        }
        let command = std::mem::take(&mut pending);
        let command = command
            .strip_prefix("cargo run --release -p slicc-cli -- ")
            .map_or(command.clone(), |rest| format!("slicc {rest}"));
        if command.starts_with("slicc ") {
            out.push(command);
        }
    }
    out
}

/// `command` scaled down: a few episodes and one seed, the rest as written.
fn scaled(command: &str) -> String {
    let code = command
        .split_once(" #")
        .map_or(command, |(code, _comment)| code);
    let mut words: Vec<String> = code.split_whitespace().map(str::to_owned).collect();
    let sub = words.get(1).cloned().unwrap_or_default();
    let experiment = words.get(2).cloned().unwrap_or_default();
    let mut set = |flag: &str, value: &str, append: bool| {
        if let Some(k) = words.iter().position(|w| w == flag) {
            words[k + 1] = value.to_owned();
        } else if append {
            words.push(flag.to_owned());
            words.push(value.to_owned());
        }
    };
    match (sub.as_str(), experiment.as_str()) {
        ("train", _) => set("--episodes", "3", true),
        ("eval", _) => set("--episodes", "2", true),
        ("transfer", _) => set("--episodes", "1", true),
        ("experiment", "matrix") => {
            set("--seeds", "1", true);
            set("--episodes", "20", true);
        }
        ("experiment", "communication") => set("--episodes", "2", true),
        ("experiment", "malfunction") => {
            set("--seeds", "1", false);
            set("--episodes", "4", false);
            set("--after", "2", false);
            set("--window", "1", true);
        }
        ("experiment", _) => {
            set("--seeds", "1", false);
            set("--episodes", "4", false);
            set("--after", "2", false);
        }
        _ => {}
    }
    words.join(" ")
}

#[test]
fn every_slicc_command_of_the_readme_and_docs_runs_as_written() {
    let dir = scratch("docs-commands");
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_slicc"), bin.join("slicc")).unwrap();
    // The pages' relative paths are the repository's (configs/, docs/).
    for shared in ["configs", "docs"] {
        std::os::unix::fs::symlink(root().join(shared), dir.join(shared)).unwrap();
    }
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    // The example that trains docs/custom-tasks.md's corridor, when cargo built it (it does
    // for `cargo test --workspace`, not for `-p slicc-cli`).
    let example = Path::new(env!("CARGO_BIN_EXE_slicc"))
        .parent()
        .unwrap()
        .join("examples/custom_task");
    let mut ran = 0;
    for page in PAGES {
        let cmds = commands(page);
        if page == "README.md" {
            assert!(cmds.len() >= 4, "{page}: {cmds:?}");
        }
        for command in cmds {
            if command.contains("runs/corridor") && !dir.join("runs/corridor").exists() {
                if !example.exists() {
                    eprintln!(
                        "docs test: SKIPPED `{command}` ({} not built)",
                        example.display()
                    );
                    continue;
                }
                let out = Command::new(&example)
                    .args(["runs/corridor", "40"])
                    .current_dir(&dir)
                    .output()
                    .unwrap();
                assert!(
                    out.status.success(),
                    "{}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            let run = scaled(&command);
            let out = Command::new("sh")
                .args(["-c", &run])
                .current_dir(&dir)
                .env("PATH", &path)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{page}: `{command}` (run as `{run}`) failed:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
            eprintln!("docs test: ran `{run}` ({page})");
            ran += 1;
        }
    }
    assert!(ran >= 20, "only {ran} commands found");
    std::fs::remove_dir_all(dir).unwrap();
}

/// The column names of the first table under the heading that starts with `heading`.
fn documented_columns(page: &str, heading: &str) -> Vec<String> {
    let start = page
        .find(&format!("\n{heading}"))
        .unwrap_or_else(|| panic!("docs/outputs.md has no heading `{heading}`"));
    page[start + 1..]
        .lines()
        .skip(1)
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2) // the header row and its rule
        .map(|row| {
            let cell = row.split('|').nth(1).unwrap().trim();
            cell.trim_matches('`').to_owned()
        })
        .collect()
}

fn header(path: &Path) -> Vec<String> {
    slicc::train::csv_table::CsvTable::read(path)
        .unwrap_or_else(|e| panic!("{e}"))
        .header
}

#[test]
fn the_outputs_page_lists_every_column_the_code_writes_in_order() {
    let page = std::fs::read_to_string(root().join("docs/outputs.md")).unwrap();
    let dir = scratch("outputs");
    let d = dir.to_str().unwrap();
    ok(&[
        "train",
        "--episodes",
        "3",
        "--out",
        &format!("{d}/run"),
        "-q",
    ]);
    ok(&[
        "eval",
        "--run",
        &format!("{d}/run"),
        "--episodes",
        "1",
        "--trajectory",
        &format!("{d}/trajectory.csv"),
    ]);
    ok(&[
        "transfer",
        "--run",
        &format!("{d}/run"),
        "--episodes",
        "1",
        "--only",
        "kinematic",
        "--out",
        &format!("{d}/transfer"),
    ]);
    ok(&[
        "experiment",
        "matrix",
        "--seeds",
        "1",
        "--episodes",
        "10",
        "--learners",
        "slicc",
        "--out",
        &format!("{d}/matrix"),
        "--quiet",
    ]);
    for (heading, file) in [
        ("## metrics.csv", "run/metrics.csv"),
        ("## eval.csv", "run/eval.csv"),
        ("## timing.csv", "run/timing.csv"),
        ("## The trajectory CSV", "trajectory.csv"),
        ("## transfer.csv", "transfer/transfer.csv"),
        ("## matrix.csv", "matrix/matrix.csv"),
    ] {
        assert_eq!(
            documented_columns(&page, heading),
            header(&dir.join(file)),
            "docs/outputs.md `{heading}` against the header of {file}"
        );
    }
    std::fs::remove_dir_all(dir).unwrap();
}
