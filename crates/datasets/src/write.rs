//! What the layout writers share: frames written in parallel, times since the first frame, and
//! the camera written beside the frames.

use std::path::Path;

use image::GrayImage;
use monocle_camera::{Camera, CameraModel};
use monocle_io::atomic::write_atomic;
use monocle_io::calibration::{camera_toml_string, k_txt_string};
use monocle_io::IoError;
use rayon::prelude::*;

use crate::Dataset;

/// Writes every frame of `dataset` with `write(index, image)`, frames in parallel (encoding a
/// PNG takes longer than reading or rendering one).
pub(crate) fn write_frames(
    dataset: &dyn Dataset,
    write: impl Fn(usize, &GrayImage) -> Result<(), IoError> + Sync,
) -> Result<(), IoError> {
    (0..dataset.len())
        .into_par_iter()
        .try_for_each(|i| write(i, &dataset.frame(i)?.image))
}

/// Each frame's time in seconds since the first frame's.
pub(crate) fn seconds_since_first(dataset: &dyn Dataset) -> Vec<f64> {
    let stamps = dataset.timestamps();
    let first = stamps.first().map_or(0.0, |t| t.value());
    stamps.iter().map(|t| t.value() - first).collect()
}

/// Each frame's time in whole nanoseconds, the first at `first_ns` (EuRoC's and ROS's clocks).
pub(crate) fn nanos_from(dataset: &dyn Dataset, first_ns: u64) -> Vec<u64> {
    seconds_since_first(dataset)
        .iter()
        .map(|t| first_ns + (t * 1e9).round() as u64)
        .collect()
}

/// Writes `camera` into `dir` as `K.txt` and, when it is distorted, `camera.toml`.
pub(crate) fn write_camera_files(dir: &Path, camera: &Camera) -> Result<(), IoError> {
    write_atomic(
        &dir.join("K.txt"),
        k_txt_string(&camera.intrinsics()).as_bytes(),
    )?;
    if camera.is_distorted() {
        let toml = camera_toml_string(&camera.distortion());
        write_atomic(&dir.join("camera.toml"), toml.as_bytes())?;
    }
    Ok(())
}
