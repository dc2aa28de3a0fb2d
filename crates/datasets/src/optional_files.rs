//! Files a layout reads when they are there (times, poses, a distortion beside a K.txt).

use std::path::{Path, PathBuf};

use monocle_geometry::WorldFromCamera;

use monocle_io::trajectory::read_kitti;
use monocle_io::IoError;

/// Reads an optional file with `read`, keeping its path for later messages.
pub(crate) fn optional<T>(
    path: PathBuf,
    read: impl Fn(&Path) -> Result<T, IoError>,
) -> Result<Option<(PathBuf, T)>, IoError> {
    if path.is_file() {
        let v = read(&path)?;
        Ok(Some((path, v)))
    } else {
        Ok(None)
    }
}

/// Ground truth from a KITTI-format poses file, if it exists.
pub(crate) fn optional_poses(
    path: PathBuf,
) -> Result<Option<(PathBuf, Vec<WorldFromCamera>)>, IoError> {
    optional(path, read_kitti)
}
