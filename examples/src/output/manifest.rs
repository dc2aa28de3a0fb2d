//! The manifest of an output folder: what monocle wrote there, file by file, with checksums.
//!
//! A folder's `.monocle-manifest.json` is written last, just before the folder is put in
//! place: a file is monocle's when the manifest lists it with the same SHA-256. A file the
//! user put there, or edited since, is not, and no later run replaces it without `--force`.

use std::collections::BTreeMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::Res;

/// The manifest's name inside an output folder.
pub const MANIFEST: &str = ".monocle-manifest.json";

/// What a folder's manifest says.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// The command that wrote the folder (`monocle run`, `monocle render`, ...).
    pub command: String,
    /// monocle's version.
    pub version: String,
    /// False while the folder is being written (a staging folder); true once it is whole.
    pub complete: bool,
    /// Every file written, by its path relative to the folder (`/`-separated), with its
    /// SHA-256 in hex.
    pub files: BTreeMap<String, String>,
}

impl Manifest {
    /// An empty manifest of a folder `command` is about to write.
    pub fn staging(command: &str) -> Self {
        Self {
            command: command.to_owned(),
            version: env!("CARGO_PKG_VERSION").to_owned(),
            complete: false,
            files: BTreeMap::new(),
        }
    }

    /// The manifest of `dir`; `None` when it has none, or one that does not parse (then no
    /// file in it counts as monocle's).
    pub fn read(dir: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(dir.join(MANIFEST)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Writes it into `dir`.
    pub fn write(&self, dir: &Path) -> Res<()> {
        let json = serde_json::to_string_pretty(self)? + "\n";
        monocle_io::atomic::write_atomic(&dir.join(MANIFEST), json.as_bytes())?;
        Ok(())
    }

    /// Lists every regular file below `dir` (but the manifest and temporary files) with its
    /// checksum: the manifest of a folder just written.
    pub fn record(&mut self, dir: &Path) -> Res<()> {
        self.files.clear();
        for (relative, path) in files_below(dir)? {
            if relative != MANIFEST && !is_temporary(&relative) {
                self.files.insert(relative, sha256_of(&path)?);
            }
        }
        self.complete = true;
        Ok(())
    }

    /// The folder's top-level entries that hold what it lists.
    pub fn top_level(&self) -> std::collections::BTreeSet<&str> {
        self.files
            .keys()
            .map(|k| k.split('/').next().unwrap_or(k))
            .collect()
    }

    /// Whether the file at `relative` (below `dir`) is the one this manifest lists.
    pub fn lists_unchanged(&self, relative: &str, path: &Path) -> bool {
        self.files
            .get(relative)
            .is_some_and(|sum| sha256_of(path).is_ok_and(|s| &s == sum))
    }
}

/// Whether a name (or a path's last part) is an atomic write's temporary file.
pub fn is_temporary(relative: &str) -> bool {
    relative
        .rsplit('/')
        .next()
        .is_some_and(|n| n.starts_with(monocle_io::atomic::TEMP_PREFIX))
}

/// The SHA-256 of a file, in hex.
pub fn sha256_of(path: &Path) -> Res<String> {
    let mut file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 16];
    loop {
        let n = file
            .read(&mut buffer)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// Every entry below `dir` that is not a folder (files and links, which the caller judges),
/// as (`/`-separated relative path, path), in name order.
pub fn files_below(dir: &Path) -> Res<Vec<(String, PathBuf)>> {
    let mut found = Vec::new();
    let mut pending = vec![(String::new(), dir.to_path_buf())];
    while let Some((prefix, folder)) = pending.pop() {
        let entries =
            std::fs::read_dir(&folder).map_err(|e| format!("{}: {e}", folder.display()))?;
        for entry in entries {
            let entry = entry.map_err(|e| format!("{}: {e}", folder.display()))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let relative = if prefix.is_empty() {
                name
            } else {
                format!("{prefix}/{name}")
            };
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                pending.push((relative, entry.path()));
            } else {
                found.push((relative, entry.path()));
            }
        }
    }
    found.sort();
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recorded_folder_lists_its_files_and_notices_an_edit() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("images")).unwrap();
        std::fs::write(dir.path().join("images/0.png"), "png").unwrap();
        std::fs::write(dir.path().join("stats.json"), "{}").unwrap();
        std::fs::write(dir.path().join(".tmp.x"), "half").unwrap();
        let mut m = Manifest::staging("monocle test");
        m.record(dir.path()).unwrap();
        m.write(dir.path()).unwrap();
        let back = Manifest::read(dir.path()).unwrap();
        assert_eq!(back, m);
        assert!(back.complete);
        let names: Vec<_> = back.files.keys().cloned().collect();
        assert_eq!(names, ["images/0.png", "stats.json"]);
        assert_eq!(
            back.top_level().into_iter().collect::<Vec<_>>(),
            ["images", "stats.json"]
        );
        let stats = dir.path().join("stats.json");
        assert!(back.lists_unchanged("stats.json", &stats));
        std::fs::write(&stats, "{\"edited\": 1}").unwrap();
        assert!(!back.lists_unchanged("stats.json", &stats));
        std::fs::write(dir.path().join(MANIFEST), "not json").unwrap();
        assert!(Manifest::read(dir.path()).is_none());
    }
}
