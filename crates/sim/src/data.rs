//! Where the real test sequences are: the one rule for every test, benchmark and example of
//! the workspace. They live outside the repository, in `MONOCLE_DATA`, or by default in
//! `../shared/data` beside the repository root.

use std::path::PathBuf;

/// The folder of real sequences: `MONOCLE_DATA`, or `../shared/data` relative to the
/// repository root. It may not exist.
pub fn data_root() -> PathBuf {
    std::env::var_os("MONOCLE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
}

/// `relative` inside [`data_root`] for a test: `None` (the test skips, with a notice) when it
/// does not exist, except under CI (`CI` set), where the data must be there and a missing
/// path fails the test.
pub fn test_data(relative: &str) -> Option<PathBuf> {
    let path = data_root().join(relative);
    if path.exists() {
        return Some(path);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "test data {} is missing under CI (set MONOCLE_DATA)",
        path.display()
    );
    eprintln!(
        "skipped: no test data at {} (set MONOCLE_DATA)",
        path.display()
    );
    None
}
