//! The TUM RGB-D layout: `rgb.txt` (`timestamp filename` per frame), `rgb/<t>.png` and
//! `groundtruth.txt` (TUM trajectory of the camera, at its own rate). Only the colour camera is
//! read (as gray).
//!
//! The folder holds no intrinsics: a `K.txt` (and `camera.toml`) beside `rgb.txt` gives them;
//! otherwise the folder's name says which Kinect it was (`…freiburg1…`, `freiburg2`,
//! `freiburg3`), and the benchmark's published colour-camera calibrations are used.

use std::path::{Path, PathBuf};

use monocle_camera::{presets, Camera, CameraModel};

use crate::camera_source::{camera_in, SourcedCamera};
use crate::ground_truth::{attach, gap_threshold, interpolate};
use crate::sequence::{read_frame_list, ImageList};
use crate::{ImageSequence, Layout};
use monocle_io::calibration::Calibration;
use monocle_io::image_io::read_dimensions;
use monocle_io::text::read_text;
use monocle_io::trajectory::parse_tum;
use monocle_io::{IoError, Timestamp};
use std::fmt::Write as _;

use monocle_io::atomic::write_atomic;
use monocle_io::image_io::write_png;
use monocle_io::trajectory::{tum_string, StampedPose};

use crate::write::{seconds_since_first, write_camera_files, write_frames};
use crate::Dataset;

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

/// The first frame's time (seconds) [`write_tum_rgbd`] writes, as in the benchmark's sequences.
const FIRST_STAMP_S: f64 = 1_305_031_102.0;

/// Writes `dataset` in the TUM RGB-D layout into `dir`: `rgb.txt`, `rgb/<time>.png`,
/// `groundtruth.txt` when it has ground truth, `K.txt` and, for a distorted camera,
/// `camera.toml`.
pub fn write_tum_rgbd(dataset: &dyn Dataset, dir: &Path) -> Result<(), IoError> {
    let rgb = dir.join("rgb");
    std::fs::create_dir_all(&rgb).map_err(|e| IoError::file(&rgb, e))?;
    // Microsecond stamps written with six decimals, as the benchmark writes them.
    let stamps: Vec<String> = seconds_since_first(dataset)
        .iter()
        .map(|t| format!("{:.6}", FIRST_STAMP_S + t))
        .collect();
    let mut list =
        String::from("# color images\n# file: written by monocle\n# timestamp filename\n");
    for s in &stamps {
        let _ = writeln!(list, "{s} rgb/{s}.png");
    }
    write_atomic(&dir.join("rgb.txt"), list.as_bytes())?;
    if let Some(poses) = dataset.ground_truth() {
        let mut stamped = Vec::with_capacity(poses.len());
        for (s, p) in stamps.iter().zip(poses) {
            let timestamp = Timestamp::parse(s)
                .ok_or_else(|| IoError::layout(dir, format!("time {s} is not a timestamp")))?;
            stamped.push(StampedPose {
                timestamp,
                pose: *p,
            });
        }
        let gt = format!(
            "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n{}",
            tum_string(&stamped)
        );
        write_atomic(&dir.join("groundtruth.txt"), gt.as_bytes())?;
    }
    write_camera_files(dir, dataset.camera())?;
    write_frames(dataset, |i, image| {
        write_png(&rgb.join(format!("{}.png", stamps[i])), image)
    })
}

#[cfg(test)]
mod round_trip_tests {
    use monocle_camera::Distortion;

    use crate::round_trip::{assert_round_trip, radial_tangential, Keeps};
    use crate::Layout;

    #[test]
    fn a_tum_rgbd_folder_reads_back_what_was_written() {
        for distortion in [Distortion::None, radial_tangential()] {
            let keeps = Keeps {
                layout: Layout::TumRgbd,
                ground_truth: true,
            };
            assert_round_trip(
                distortion,
                "rgbd_dataset_freiburg1_xyz",
                keeps,
                super::write_tum_rgbd,
            );
        }
    }
}
