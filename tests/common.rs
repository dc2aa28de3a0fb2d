//! Helpers shared by the workspace-level integration tests.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// The folder of real sequences (see `monocle_sim::data`): `None` when it is missing, which
/// skips the test, except under CI.
pub fn data_dir() -> Option<PathBuf> {
    monocle_sim::data::test_data("")
}

/// Runs the `monocle` binary.
pub fn monocle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_monocle"))
        .args(args)
        .output()
        .expect("the monocle binary runs")
}

/// Runs the binary in `dir`, so that a default output folder (`out/run`) lands there and not
/// in the source tree.
pub fn monocle_in(dir: &std::path::Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_monocle"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the monocle binary runs")
}

/// Starts `monocle run SEQUENCE --quiet --out OUT` in the background, its output piped.
pub fn spawn_run(sequence: &std::path::Path, out: &std::path::Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_monocle"))
        .arg("run")
        .arg(sequence)
        .args(["--quiet", "--out"])
        .arg(out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the monocle binary starts")
}

/// Stdout and stderr as text.
pub fn text(out: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// The first line of `stdout` that starts with `key`.
pub fn line<'a>(stdout: &'a str, key: &str) -> &'a str {
    stdout
        .lines()
        .find(|l| l.starts_with(key))
        .unwrap_or_else(|| panic!("no '{key}' line in:\n{stdout}"))
}

/// Four rendered frames of sideways motion, `width` x `height`.
pub fn sideways_frames(width: u32, height: u32) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let (width, height) = (width.to_string(), height.to_string());
    let out = monocle(&[
        "render",
        "--motion",
        "sideways",
        "--frames",
        "4",
        "--width",
        &width,
        "--height",
        &height,
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
    dir
}

/// Whether ffmpeg is here; without it the tests that need it are skipped, except under CI (which
/// installs it), where they must run.
pub fn have_ffmpeg() -> bool {
    let found = std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have ffmpeg (.ci/run installs it)"
        );
        eprintln!("ffmpeg is not installed: its tests skipped");
    }
    found
}
