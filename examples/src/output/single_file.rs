//! Commands that write one file (`eval --json`, `simulate-odometry --out`): never over an
//! input, never over a file monocle did not write unless `--force`, and checked before the
//! work so that a long command does not fail at its end.

use std::path::Path;

use super::Res;

/// How a command recognises a file it wrote earlier, by its first bytes.
#[derive(Debug, Clone, Copy)]
pub enum SingleFile {
    /// `monocle eval --json`: a JSON object whose `written_by` names monocle.
    EvalJson,
    /// `monocle simulate-odometry`: a CSV whose first line says it is simulated.
    SimulatedOdometry,
    /// `monocle run --record`: an MCAP file whose header names monocle as its library.
    Recording,
    /// `monocle run --save-map`: a monocle map (`monocle_map::saved`).
    Map,
    /// `monocle run --rerun`: a Rerun recording (RRF2) of the application `monocle`.
    #[cfg_attr(not(feature = "rerun"), allow(dead_code))]
    RerunRecording,
}

/// The first line of a simulated odometry file starts with this.
pub const SIMULATED_ODOMETRY_HEADER: &str = "# SIMULATED wheel odometry";

/// The `written_by` of `monocle eval --json`.
pub const EVAL_WRITTEN_BY: &str = "monocle eval";

impl SingleFile {
    fn is_ours(self, bytes: &[u8]) -> bool {
        match self {
            Self::EvalJson => serde_json::from_slice::<serde_json::Value>(bytes)
                .ok()
                .and_then(|v| v.get("written_by")?.as_str().map(str::to_owned))
                .is_some_and(|w| w == EVAL_WRITTEN_BY),
            Self::SimulatedOdometry => bytes.starts_with(SIMULATED_ODOMETRY_HEADER.as_bytes()),
            Self::Map => bytes.starts_with(&monocle_map::saved::MAGIC),
            Self::RerunRecording => {
                let head = &bytes[..bytes.len().min(256)];
                bytes.starts_with(b"RRF2") && head.windows(7).any(|w| w == b"monocle")
            }
            Self::Recording => {
                let head = &bytes[..bytes.len().min(64)];
                bytes.starts_with(b"\x89MCAP0\r\n") && head.windows(8).any(|w| w == b"monocle ")
            }
        }
    }
}

/// Checks that `path` (the value of `flag`) may be written: not one of `inputs` (files, or
/// folders whose files it must not replace, `--force` or not), not a file monocle did not
/// write (unless `force`), and in a folder that can be written.
pub fn check_single_file(
    path: &Path,
    flag: &str,
    kind: SingleFile,
    inputs: &[&Path],
    force: bool,
) -> Res<()> {
    let named = |what: String| format!("{flag} {}: {what}", path.display());
    let existing = std::fs::metadata(path).ok();
    if existing.as_ref().is_some_and(|m| m.is_dir()) {
        return Err(named("is a folder; give a file name".into()).into());
    }
    let ours = existing.is_some() && std::fs::read(path).is_ok_and(|b| kind.is_ours(&b));
    if existing.is_some() {
        for input in inputs {
            if same_file::is_same_file(path, input).unwrap_or(false) {
                return Err(named(format!(
                    "is an input of this command ({}); refusing to overwrite it",
                    input.display()
                ))
                .into());
            }
            let inside = input.is_dir()
                && path
                    .canonicalize()
                    .ok()
                    .zip(input.canonicalize().ok())
                    .is_some_and(|(p, d)| p.starts_with(d));
            if inside && !ours {
                return Err(named(format!(
                    "is a file of the dataset {} that monocle did not write; refusing to overwrite it",
                    input.display()
                ))
                .into());
            }
        }
        if !ours && !force {
            return Err(named(
                "exists and was not written by monocle; give another path, or --force to replace it"
                    .into(),
            )
            .into());
        }
        if !existing.as_ref().is_some_and(|m| m.is_file()) {
            return Err(named("is not a regular file".into()).into());
        }
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    tempfile::Builder::new()
        .prefix(".monocle-probe")
        .tempfile_in(parent)
        .map_err(|e| named(format!("cannot write into {}: {e}", parent.display())))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_foreign_files_and_unwritable_folders_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("est.tum");
        std::fs::write(&input, "0 0 0 0 0 0 0 1\n").unwrap();
        let e = check_single_file(&input, "--json", SingleFile::EvalJson, &[&input], true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is an input"), "{e}");
        let mine = dir.path().join("notes.json");
        std::fs::write(&mine, "{\"mine\": 1}").unwrap();
        let e = check_single_file(&mine, "--json", SingleFile::EvalJson, &[&input], false)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("not written by monocle") && e.contains("--force"),
            "{e}"
        );
        check_single_file(&mine, "--json", SingleFile::EvalJson, &[&input], true).unwrap();
        let ours = dir.path().join("eval.json");
        std::fs::write(&ours, "{\"written_by\": \"monocle eval\"}").unwrap();
        check_single_file(&ours, "--json", SingleFile::EvalJson, &[&input], false).unwrap();
        check_single_file(
            &dir.path().join("new.json"),
            "--json",
            SingleFile::EvalJson,
            &[],
            false,
        )
        .unwrap();
        // A dataset's own file, --force or not; a simulated file of ours in it is fine.
        let gt = dir.path().join("poses.txt");
        std::fs::write(&gt, "1 0 0 0 0 1 0 0 0 0 1 0\n").unwrap();
        let e = check_single_file(
            &gt,
            "--out",
            SingleFile::SimulatedOdometry,
            &[dir.path()],
            true,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("file of the dataset"), "{e}");
        let odo = dir.path().join("odometry.csv");
        std::fs::write(&odo, format!("{SIMULATED_ODOMETRY_HEADER}, ...\n")).unwrap();
        check_single_file(
            &odo,
            "--out",
            SingleFile::SimulatedOdometry,
            &[dir.path()],
            false,
        )
        .unwrap();
        #[cfg(target_os = "linux")]
        {
            let e = check_single_file(
                Path::new("/proc/version"),
                "--json",
                SingleFile::EvalJson,
                &[],
                true,
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains("cannot write into /proc"), "{e}");
        }
    }
}
