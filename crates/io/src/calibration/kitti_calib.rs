//! KITTI odometry's `calib.txt`: the left camera's projection matrix on its `P0:` line.

use std::path::Path;

use monocle_camera::Intrinsics;

use crate::text::{parse_numbers, read_text};
use crate::IoError;

/// Reads the intrinsics of the left camera from a KITTI `calib.txt` (its `P0:` line).
pub fn read_kitti_calib(path: &Path) -> Result<Intrinsics, IoError> {
    parse_kitti_calib(path, &read_text(path)?)
}

/// Parses the text of a KITTI `calib.txt` (see [`read_kitti_calib`]).
pub fn parse_kitti_calib(path: &Path, text: &str) -> Result<Intrinsics, IoError> {
    for (i, line) in text.lines().enumerate() {
        let Some(rest) = line.trim_start().strip_prefix("P0:") else {
            continue;
        };
        let p = parse_numbers(path, i + 1, rest)?;
        if p.len() != 12 {
            return Err(IoError::parse(
                path,
                i + 1,
                format!("P0 needs 12 numbers, found {}", p.len()),
            ));
        }
        if p[1] != 0.0 || p[4] != 0.0 || p[8] != 0.0 || p[9] != 0.0 || p[10] != 1.0 {
            return Err(IoError::parse(
                path,
                i + 1,
                "P0 is not of the form K [I | t]",
            ));
        }
        return Intrinsics::new(p[0], p[5], p[2], p[6])
            .map_err(|e| IoError::parse(path, i + 1, e.to_string()));
    }
    Err(IoError::layout(path, "no 'P0:' line"))
}
