//! The TUM RGB-D layout: `rgb.txt` (`timestamp filename` per frame), `rgb/<t>.png` and
//! `groundtruth.txt` (TUM trajectory of the camera, at its own rate). Only the colour camera is
//! read (as gray).
//!
//! The folder holds no intrinsics: a `K.txt` (and `camera.toml`) beside `rgb.txt` gives them;
//! otherwise the folder's name says which Kinect it was (`…freiburg1…`, `freiburg2`,
//! `freiburg3`), and the benchmark's published colour-camera calibrations are used.

use std::path::{Path, PathBuf};

use monocle_camera::{presets, Camera, CameraModel};

use super::camera_source::{camera_in, SourcedCamera};
use super::ground_truth::{attach, gap_threshold, interpolate};
use super::sequence::{read_frame_list, ImageList};
use super::{ImageSequence, Layout};
use crate::calibration::Calibration;
use crate::image_io::read_dimensions;
use crate::text::read_text;
use crate::trajectory::parse_tum;
use crate::{IoError, Timestamp};

/// Largest spacing (seconds) of ground-truth samples to interpolate between (it is ~100 Hz).
const MAX_GROUND_TRUTH_GAP: f64 = 0.05;

/// Whether `root` looks like a TUM RGB-D sequence.
pub(super) fn looks_like_tum_rgbd(root: &Path) -> bool {
    root.join("rgb.txt").is_file() && root.join("rgb").is_dir()
}

/// Which Freiburg sensor (1, 2, 3) a folder is named after (`rgbd_dataset_freiburg1_xyz`).
fn freiburg_sensor(folder_name: &str) -> Option<u8> {
    (1..=3).find(|n| folder_name.contains(&format!("freiburg{n}")))
}

/// The frames listed in `rgb.txt` (`timestamp filename`, relative to the sequence folder).
fn read_rgb_txt(root: &Path) -> Result<(Vec<PathBuf>, Vec<Timestamp>), IoError> {
    read_frame_list(
        &root.join("rgb.txt"),
        root,
        |line| {
            let mut fields = line.split_whitespace();
            match (fields.next(), fields.next(), fields.next()) {
                (Some(t), Some(f), None) => Some((t, f)),
                _ => None,
            }
        },
        "timestamp filename",
    )
}

/// Opens a TUM RGB-D sequence folder; `given` (the user's `--camera`) overrides the camera.
pub fn open_tum_rgbd(root: &Path, given: Option<&Calibration>) -> Result<ImageSequence, IoError> {
    let (mut files, mut stamps) = read_rgb_txt(root)?;
    let (w, h) = read_dimensions(&files[0])?;
    let sourced = match camera_in(root, w, h, given)? {
        Some(s) => s,
        None => {
            let name = root
                .canonicalize()
                .ok()
                .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
                .unwrap_or_default();
            let published = freiburg_sensor(&name).and_then(presets::tum_freiburg);
            let published = published.ok_or_else(|| {
                IoError::layout(
                    root,
                    "no intrinsics: put a K.txt (and camera.toml) or another calibration file beside rgb.txt, pass --camera FILE, or keep the sequence's folder name (…freiburg1/2/3…)",
                )
            })?;
            SourcedCamera {
                camera: Camera::new(w, h, published.intrinsics(), published.distortion())?,
                source: format!("the published calibration of {name}"),
            }
        }
    };
    let mut warnings = Vec::new();
    let gt_path = root.join("groundtruth.txt");
    let ground_truth = if gt_path.is_file() {
        let mut samples = parse_tum(&gt_path, &read_text(&gt_path)?)?;
        samples.sort_by(|a, b| a.timestamp.cmp(&b.timestamp));
        let seconds: Vec<f64> = stamps.iter().map(|t| t.since(&stamps[0])).collect();
        let max_gap = gap_threshold(&samples, MAX_GROUND_TRUTH_GAP);
        let at = interpolate(&samples, &stamps[0], &seconds, max_gap);
        attach(
            &gt_path,
            at,
            &mut files,
            &mut stamps,
            max_gap,
            &mut warnings,
        )
    } else {
        None
    };
    Ok(ImageSequence::new(
        Layout::TumRgbd,
        ImageList { files, warnings },
        sourced.camera,
        Some((root.join("rgb.txt"), stamps)),
        ground_truth,
    )?
    .with_camera_source(sourced.source))
}
