//! Output folders a command owns.
//!
//! A run owns its output folder: before the first frame it removes every file an earlier run
//! wrote there (so nothing stale sits beside the new outputs, even if this run is cut short),
//! and it refuses a folder holding files monocle did not write rather than mixing with them or
//! deleting them. Subfolders and hidden files (`.DS_Store`) are left alone. Every file is then
//! written atomically (`monocle_io::atomic`).

use std::path::Path;

use monocle_io::atomic::{write_atomic, TEMP_PREFIX};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// The files `monocle run` and `monocle demo` write into `--out`.
pub const RUN_FILES: [&str; 13] = [
    "trajectory.tum",
    "trajectory_vision.tum",
    "trajectory_odometry.tum",
    "scale.png",
    "trajectory.kitti",
    "map.ply",
    "frames.csv",
    "stats.json",
    "eval.json",
    "trajectory.png",
    "error.png",
    "counts.png",
    "report.html",
];

/// The video `--viz` assembles beside its frames.
pub const VIZ_VIDEO: &str = "run.mp4";

/// The probe that checks a folder can be written.
const PROBE: &str = ".monocle-write-test";

/// Whether monocle writes files of this name into an output folder: a run's outputs, the
/// screencast frames (`frame_NNNNNN.png`) and video of `--viz`, and the temporary names of
/// atomic writes.
pub fn is_monocle_output(name: &str) -> bool {
    let viz_frame = name
        .strip_prefix("frame_")
        .and_then(|n| n.strip_suffix(".png"))
        .is_some_and(|n| n.len() >= 6 && n.bytes().all(|b| b.is_ascii_digit()));
    RUN_FILES.contains(&name)
        || name == VIZ_VIDEO
        || viz_frame
        || name == PROBE
        || name.starts_with(TEMP_PREFIX)
}

/// Takes `dir` as the output folder of `flag` (`--out`, `--viz`): creates it, checks it can be
/// written, refuses it when it holds files monocle did not write, and removes the files an
/// earlier run left there. All before the first frame: a long run is not lost at its end.
pub fn claim(dir: &Path, flag: &str) -> Res<()> {
    let named = |what: String| format!("{flag} {}: {what}", dir.display());
    if dir.exists() && !dir.is_dir() {
        return Err(named("exists and is not a folder".into()).into());
    }
    std::fs::create_dir_all(dir).map_err(|e| named(format!("cannot create the folder: {e}")))?;
    let mut ours = Vec::new();
    let mut foreign = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| named(format!("cannot list it: {e}")))?;
    for entry in entries {
        let entry = entry.map_err(|e| named(format!("cannot list it: {e}")))?;
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let name = entry.file_name().to_string_lossy().into_owned();
        if is_monocle_output(&name) {
            ours.push(entry.path());
        } else if !name.starts_with('.') {
            foreign.push(name);
        }
    }
    if !foreign.is_empty() {
        foreign.sort();
        let shown: Vec<_> = foreign.iter().take(3).map(String::as_str).collect();
        let more = if foreign.len() > 3 {
            format!(" and {} more", foreign.len() - 3)
        } else {
            String::new()
        };
        return Err(named(format!(
            "holds files monocle did not write ({}{more}); give a new or empty folder, or one an earlier run wrote",
            shown.join(", ")
        ))
        .into());
    }
    let probe = dir.join(PROBE);
    write_atomic(&probe, b"").map_err(|e| named(format!("cannot write there: {e}")))?;
    ours.push(probe);
    for path in ours {
        std::fs::remove_file(&path).map_err(|e| {
            format!(
                "{}: cannot remove an earlier run's file: {e}",
                path.display()
            )
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_names_are_recognised() {
        for name in [
            "stats.json",
            "frame_000012.png",
            "frame_1234567.png",
            "run.mp4",
            ".tmp.map.ply",
        ] {
            assert!(is_monocle_output(name), "{name}");
        }
        for name in [
            "notes.txt",
            "frame_12.png",
            "frame_00001a.png",
            "stats.json.bak",
            "images",
        ] {
            assert!(!is_monocle_output(name), "{name}");
        }
    }

    #[test]
    fn a_claim_removes_earlier_outputs_and_refuses_foreign_files() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o");
        claim(&out, "--out").unwrap();
        for name in [
            "eval.json",
            "error.png",
            "frame_000003.png",
            ".tmp.stats.json",
        ] {
            std::fs::write(out.join(name), "old").unwrap();
        }
        std::fs::write(out.join(".DS_Store"), "").unwrap();
        std::fs::create_dir(out.join("viz")).unwrap();
        claim(&out, "--out").unwrap();
        let mut left: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, [".DS_Store", "viz"]);
        std::fs::write(out.join("thesis.tex"), "mine").unwrap();
        let e = claim(&out, "--out").unwrap_err().to_string();
        assert!(
            e.contains("thesis.tex") && e.contains("did not write"),
            "{e}"
        );
        assert!(out.join("thesis.tex").exists());
        let file = dir.path().join("f");
        std::fs::write(&file, "").unwrap();
        assert!(claim(&file, "--out")
            .unwrap_err()
            .to_string()
            .contains("not a folder"));
    }
}
