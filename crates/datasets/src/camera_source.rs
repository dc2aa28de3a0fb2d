//! Where a dataset's camera comes from: a calibration the user names (`--camera`), monocle's
//! `K.txt` (+ `camera.toml`), or another tool's calibration file beside the frames.

use std::path::Path;

use monocle_camera::{Camera, Distortion};

use crate::optional_files::optional;
use monocle_io::calibration::{find_calibration, read_calibration, Calibration};
use monocle_io::calibration::{read_camera_toml, read_k_txt};
use monocle_io::IoError;

/// A camera and a line saying where it came from (for `monocle info`).
#[derive(Debug, Clone)]
pub(crate) struct SourcedCamera {
    pub camera: Camera,
    pub source: String,
}

/// The camera of `width` x `height` frames: `given` (the user's calibration) when there is one,
/// else `dir/K.txt` with the distortion of `dir/camera.toml`, else the first calibration file of
/// [`monocle_io::calibration::CALIBRATION_NAMES`] in `dir`. `None` when `dir` has none of them.
pub(crate) fn camera_in(
    dir: &Path,
    width: u32,
    height: u32,
    given: Option<&Calibration>,
) -> Result<Option<SourcedCamera>, IoError> {
    if let Some(c) = given {
        return Ok(Some(from_calibration(c, width, height)?));
    }
    let k_path = dir.join("K.txt");
    if k_path.is_file() {
        let intrinsics = read_k_txt(&k_path)?;
        let toml = optional(dir.join("camera.toml"), read_camera_toml)?;
        let (distortion, source) = match toml {
            Some((_, d)) => (d, "K.txt + camera.toml"),
            None => (Distortion::None, "K.txt"),
        };
        // A camera that cannot be (a principal point off the image, an impossible field of
        // view) is the calibration's fault: the error names its files.
        let camera = Camera::new(width, height, intrinsics, distortion).map_err(|e| {
            let files = match source {
                "K.txt" => k_path.display().to_string(),
                _ => format!("{} + camera.toml", k_path.display()),
            };
            IoError::Mismatch(format!("{files}: {e}"))
        })?;
        return Ok(Some(SourcedCamera {
            camera,
            source: source.into(),
        }));
    }
    match find_calibration(dir) {
        Some(path) => Ok(Some(from_calibration(
            &read_calibration(&path)?,
            width,
            height,
        )?)),
        None => Ok(None),
    }
}

/// The camera of a calibration file, for frames of `width` x `height`.
pub(crate) fn from_calibration(
    c: &Calibration,
    width: u32,
    height: u32,
) -> Result<SourcedCamera, IoError> {
    Ok(SourcedCamera {
        camera: c.camera(width, height, None)?,
        source: format!("{} ({})", c.path.display(), c.format),
    })
}
