//! Datasets: a [`Dataset`] yields grayscale frames lazily, with its camera and, when it has
//! one, the ground-truth trajectory (camera-to-world, world = first camera).
//!
//! [`open_dataset`] detects the layout of a folder:
//! - **image folder**: `images/` + `K.txt` (+ optional `poses.txt`, `times.txt`, `camera.toml`)
//!   — the layout of `MONOCLE_DATA` and of sequences rendered by `monocle render`; the VAMR
//!   parking folder (comma-separated `K.txt`) is the same layout;
//! - **KITTI odometry**: a sequence folder `sequences/NN/` with `image_0/`, `calib.txt`,
//!   `times.txt`, and ground truth in `poses/NN.txt` two levels up (or `poses.txt` beside);
//! - **Malaga extract**: `malaga-urban-dataset-extract-NN_rectified_800x600_Images/*_left.jpg`
//!   (the folder itself or its parent), with the published rectified intrinsics.

mod euroc;
mod folder;
mod ground_truth;
mod kitti;
mod malaga;
mod prefetch;
mod sequence;
mod tum_rgbd;

use std::fmt;
use std::path::Path;

use image::GrayImage;
use monocle_geometry::WorldFromCamera;

pub use euroc::open_euroc;
pub use folder::open_image_folder;
pub use kitti::open_kitti;
pub use malaga::{open_malaga, MALAGA_INTRINSICS};
pub use prefetch::{frames, prefetch, Frames, Prefetch};
pub use sequence::{natural_cmp, parse_times, read_times, ImageSequence, FRAME_EXTENSIONS};
pub use tum_rgbd::{freiburg_calibration, open_tum_rgbd};

use monocle_camera::Camera;

use crate::{IoError, Timestamp};

/// One frame of a sequence.
#[derive(Debug, Clone)]
pub struct Frame {
    /// 0-based position in the sequence.
    pub index: usize,
    /// As the dataset wrote it; the frame index when the dataset has no timestamps.
    pub timestamp: Timestamp,
    /// 8-bit grayscale.
    pub image: GrayImage,
}

/// The on-disk layout a dataset was read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `images/` + `K.txt`.
    ImageFolder,
    /// `images/` + comma-separated `K.txt`, as in the VAMR course's parking folder.
    VamrParking,
    /// The official KITTI odometry layout.
    Kitti,
    /// The Malaga urban dataset extract.
    Malaga,
    /// EuRoC / ASL: `mav0/cam0/{data/, data.csv, sensor.yaml}`.
    Euroc,
    /// TUM RGB-D: `rgb.txt`, `rgb/`, `groundtruth.txt`.
    TumRgbd,
    /// Rendered in memory by the sim crate.
    Synthetic,
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Layout::ImageFolder => "image folder (images/ + K.txt)",
            Layout::VamrParking => "VAMR parking (images/ + comma-separated K.txt)",
            Layout::Kitti => "KITTI odometry (image_0/ + calib.txt)",
            Layout::Malaga => "Malaga extract (*_left.jpg, rectified)",
            Layout::Euroc => "EuRoC / ASL (mav0/cam0/data.csv + sensor.yaml)",
            Layout::TumRgbd => "TUM RGB-D (rgb.txt + rgb/, colour camera as gray)",
            Layout::Synthetic => "synthetic (rendered in memory)",
        })
    }
}

/// A sequence of frames from one camera.
pub trait Dataset: Send + Sync {
    /// The layout it was read from.
    fn layout(&self) -> Layout;
    /// Number of frames.
    fn len(&self) -> usize;
    /// Whether there are no frames (a loaded dataset always has some).
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The camera (its size is the size of every frame).
    fn camera(&self) -> &Camera;
    /// One timestamp per frame, exactly as the dataset wrote it (the frame index when the
    /// dataset has none).
    fn timestamps(&self) -> &[Timestamp];
    /// Whether the timestamps came from the dataset rather than from frame indices.
    fn has_timestamps(&self) -> bool;
    /// What a user should hear about how the dataset was read: frame names in mixed widths
    /// (ordered as numbers), mixed formats, files left out. Empty for a clean dataset.
    fn warnings(&self) -> Vec<String> {
        Vec::new()
    }
    /// Ground truth, one camera-to-world pose per frame, if the dataset has it.
    fn ground_truth(&self) -> Option<&[WorldFromCamera]>;
    /// Decodes frame `index`.
    fn frame(&self, index: usize) -> Result<Frame, IoError>;
    /// A human-readable name of frame `index` (its file), for messages.
    fn frame_name(&self, index: usize) -> String;
}

/// Opens the dataset in `path`, detecting its layout.
pub fn open_dataset(path: &Path) -> Result<Box<dyn Dataset>, IoError> {
    if !path.exists() {
        return Err(IoError::layout(path, "no such file or folder"));
    }
    if !path.is_dir() {
        return Err(IoError::layout(path, "not a folder"));
    }
    if let Some(cam) = euroc::camera_folder(path) {
        return Ok(Box::new(euroc::open_euroc(&cam)?));
    }
    if tum_rgbd::looks_like_tum_rgbd(path) {
        return Ok(Box::new(tum_rgbd::open_tum_rgbd(path)?));
    }
    if path.join("image_0").is_dir() && path.join("calib.txt").is_file() {
        return Ok(Box::new(open_kitti(path)?));
    }
    if malaga::looks_like_malaga(path) {
        return Ok(Box::new(open_malaga(path)?));
    }
    if path.join("images").is_dir() {
        return Ok(Box::new(open_image_folder(path)?));
    }
    if path.join("sequences").is_dir() {
        return Err(IoError::layout(
            path,
            "this is a KITTI root: pass one sequence folder, e.g. sequences/06",
        ));
    }
    Err(IoError::layout(
        path,
        "not a dataset: expected images/ + K.txt, a KITTI sequence (image_0/ + calib.txt), a EuRoC folder (mav0/cam0/data.csv + sensor.yaml), a TUM RGB-D folder (rgb.txt + rgb/) or a Malaga extract (*_left.jpg)",
    ))
}

#[cfg(test)]
mod tests;
