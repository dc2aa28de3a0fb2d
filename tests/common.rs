//! Helpers shared by the workspace-level integration tests.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// The folder of real sequences: `MONOCLE_DATA`, or `../shared/data` beside the repository.
/// `None` (the test is skipped with a notice) when it does not exist, except under CI, where
/// the data must be there and a missing folder fails the test.
pub fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("MONOCLE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var_os("CI").is_some() {
        panic!("MONOCLE_DATA folder {} is missing under CI", dir.display());
    }
    eprintln!(
        "skipped: no data folder at {} (set MONOCLE_DATA)",
        dir.display()
    );
    None
}

/// Runs the `monocle` binary.
pub fn monocle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_monocle"))
        .args(args)
        .output()
        .expect("the monocle binary runs")
}

/// Stdout and stderr as text.
pub fn text(out: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}
