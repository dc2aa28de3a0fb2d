//! Writing files so that no reader ever sees half of one.
//!
//! Each file is written under a temporary name in its own folder (a `tempfile`), flushed to
//! disk, and renamed into place: a rename within a folder is atomic, so the file at `path` is either the previous
//! one or the new one, whole. A full disk or a crash leaves at most the temporary file, whose
//! name starts with [`TEMP_PREFIX`].

use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::IoError;

/// How the temporary names start: `.tmp.` + the file name (keeping its extension).
pub const TEMP_PREFIX: &str = ".tmp.";

/// The temporary name `path` is written under before it is renamed into place.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{TEMP_PREFIX}{name}"))
}

/// A temporary-file builder whose files get the mode `std::fs::File::create` gives (0666 less
/// the umask), not tempfile's private 0600: an output is for whoever may read its folder.
pub fn output_builder<'a, 'b>() -> tempfile::Builder<'a, 'b> {
    let mut builder = tempfile::Builder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    builder
}

/// Writes `bytes` to `path` atomically; the error names `path`. The temporary file (named
/// [`TEMP_PREFIX`] + the file name + a random suffix, so that two writers never share one) is
/// removed on any failure.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut file = output_builder()
        .prefix(&format!("{TEMP_PREFIX}{name}."))
        .tempfile_in(dir)
        .map_err(|e| IoError::file(path, e))?;
    file.write_all(bytes)
        .and_then(|()| file.as_file().sync_all())
        .map_err(|e| IoError::file(path, e))?;
    file.persist(path)
        .map_err(|e| IoError::file(path, e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file written atomically can be read by whom a plainly written one can.
    #[cfg(unix)]
    #[test]
    fn a_written_file_has_the_mode_of_a_plainly_created_one() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let (atomic, plain) = (dir.path().join("a.txt"), dir.path().join("p.txt"));
        write_atomic(&atomic, b"x").unwrap();
        std::fs::write(&plain, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
    }

    #[test]
    fn a_written_file_replaces_the_old_one_whole_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.txt");
        write_atomic(&path, b"old").unwrap();
        write_atomic(&path, b"new contents").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new contents");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("t.txt")]);
    }

    #[test]
    fn a_failed_write_names_the_file_and_keeps_the_old_one() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.txt");
        write_atomic(&path, b"old").unwrap();
        // A folder (not empty) in the file's place: the rename fails, and nothing is left.
        let blocked = dir.path().join("blocked");
        std::fs::create_dir_all(blocked.join("inside")).unwrap();
        let e = write_atomic(&blocked, b"new").unwrap_err().to_string();
        assert!(e.contains("blocked"), "{e}");
        assert!(blocked.join("inside").is_dir());
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["blocked", "t.txt"]);
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        let missing = dir.path().join("no/such/folder/x.txt");
        assert!(write_atomic(&missing, b"x")
            .unwrap_err()
            .to_string()
            .contains("x.txt"));
    }
}
