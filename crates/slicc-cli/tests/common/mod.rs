//! Helpers shared by the end-to-end tests: run the `slicc` binary and read what it wrote.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `slicc` with `args`.
pub fn slicc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slicc"))
        .args(args)
        .output()
        .expect("the slicc binary runs")
}

/// Runs `slicc`, asserts success, returns stdout.
pub fn ok(args: &[&str]) -> String {
    let out = slicc(args);
    assert!(
        out.status.success(),
        "slicc {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs `slicc`, asserts failure without a panic, returns stderr.
pub fn fails(args: &[&str]) -> String {
    let out = slicc(args);
    assert!(!out.status.success(), "slicc {args:?} should fail");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        !err.contains("panicked"),
        "a panic is never an error message: {err}"
    );
    err
}

/// A fresh, empty scratch directory for this test process.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slicc-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A file's bytes, or a panic naming it.
pub fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}
