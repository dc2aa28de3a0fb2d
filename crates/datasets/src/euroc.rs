//! The EuRoC / ASL layout: `mav0/cam0/{data/<ns>.png, data.csv, sensor.yaml}`, with the ground
//! truth in `mav0/state_groundtruth_estimate0/data.csv` (the body's pose at 200 Hz, in ns).
//!
//! `sensor.yaml` gives `resolution`, `intrinsics` (fu, fv, cu, cv), `camera_model: pinhole`, a
//! `distortion_model` (`radial-tangential` or `equidistant`) with its
//! `distortion_coefficients`, and `T_BS`, the camera (sensor) in the body frame. The ground
//! truth's body poses become camera poses through it: `T_W_C = T_W_B · T_BS`.

use std::path::{Path, PathBuf};

use monocle_camera::Camera;
use monocle_geometry::pose::rotation_from_matrix;
use monocle_geometry::{Camera as CameraFrame, WorldFromCamera};
use nalgebra::{Matrix4, Vector3};
use yaml_rust2::Yaml;

use super::ground_truth::{attach, gap_threshold, interpolate};
use super::sequence::{read_frame_list, ImageList};
use super::{ImageSequence, Layout};
use crate::calibration::euroc_sensor;
use crate::calibration::yaml::{load_yaml, numbers};
use crate::image_io::read_dimensions;
use crate::text::read_text;
use crate::trajectory::{parse_euroc, ROTATION_TOLERANCE};
use crate::{IoError, Timestamp};

/// Largest distance in time (seconds) from a frame to a ground-truth sample for the two to be
/// interpolated between (EuRoC's ground truth is at 200 Hz: 5 ms apart).
const MAX_GROUND_TRUTH_GAP: f64 = 0.02;

/// The camera folder (`cam0/`) of a EuRoC layout given as its root, `mav0/` or `cam0/`.
pub(super) fn camera_folder(path: &Path) -> Option<PathBuf> {
    [
        path.join("mav0/cam0"),
        path.join("cam0"),
        path.to_path_buf(),
    ]
    .into_iter()
    .find(|c| c.join("data.csv").is_file() && c.join("sensor.yaml").is_file())
}

/// The camera and `T_BS` of a `sensor.yaml`.
fn read_sensor_yaml(path: &Path) -> Result<(Camera, WorldFromCamera), IoError> {
    let doc = load_yaml(path, &read_text(path)?)?;
    let bad = |m: String| IoError::layout(path, m);
    let calibration = euroc_sensor(path, &doc)?;
    let (w, h) = calibration.resolution.unwrap_or((0, 0));
    let camera = calibration.camera(w, h, None)?;
    let t = list_in(&doc["T_BS"]["data"])
        .ok_or_else(|| bad("`T_BS.data` is missing or not 16 numbers".into()))?;
    let m = Matrix4::from_row_slice(&t);
    let r = rotation_from_matrix(&m.fixed_view::<3, 3>(0, 0).into_owned(), ROTATION_TOLERANCE)
        .map_err(|e| bad(format!("T_BS: {e}")))?;
    let body_from_camera =
        WorldFromCamera::from_parts(r, Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]));
    Ok((camera, body_from_camera))
}

/// Sixteen numbers.
fn list_in(y: &Yaml) -> Option<Vec<f64>> {
    numbers(y).filter(|v| v.len() == 16)
}

/// The frames of `data.csv` (`#timestamp [ns],filename`): their files and exact stamps.
fn read_data_csv(cam: &Path) -> Result<(Vec<PathBuf>, Vec<Timestamp>), IoError> {
    read_frame_list(
        &cam.join("data.csv"),
        &cam.join("data"),
        |line| line.split_once(',').map(|(t, f)| (t.trim(), f.trim())),
        "timestamp,filename",
    )
}

/// Opens a EuRoC camera folder (see [`camera_folder`]). Timestamps are kept exactly, in ns.
///
/// EuRoC's cameras run before and after its ground truth (on MH_01 the first second of frames
/// has none): the frames outside the ground truth's span are left out, with a warning, so that
/// every frame monocle poses is evaluated. A gap inside the span leaves the sequence without
/// ground truth (with a warning) rather than without frames.
pub fn open_euroc(cam: &Path) -> Result<ImageSequence, IoError> {
    let (camera, body_from_camera) = read_sensor_yaml(&cam.join("sensor.yaml"))?;
    let (mut files, mut stamps) = read_data_csv(cam)?;
    let (w, h) = read_dimensions(&files[0])?;
    if (w, h) != (camera.width(), camera.height()) {
        return Err(IoError::FrameSize {
            path: files[0].clone(),
            width: camera.width(),
            height: camera.height(),
            found_width: w,
            found_height: h,
        });
    }
    let mut warnings = Vec::new();
    // `mav0/` holds the ground truth beside `cam0/`.
    let mav0 = cam
        .canonicalize()
        .ok()
        .and_then(|c| c.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| cam.join(".."));
    let gt_path = mav0.join("state_groundtruth_estimate0/data.csv");
    let ground_truth = if gt_path.is_file() {
        let mut samples = parse_euroc(&gt_path, &read_text(&gt_path)?)?;
        samples.sort_by(|a, b| a.timestamp.cmp(&b.timestamp));
        // Seconds since the first frame, exactly; the ground truth's stamps are seconds.
        let origin = stamps[0]
            .scaled(-9, stamps[0].value() * 1e-9)
            .ok_or_else(|| {
                IoError::layout(
                    cam.join("data.csv"),
                    format!("timestamp {} is out of range", stamps[0]),
                )
            })?;
        let seconds: Vec<f64> = stamps.iter().map(|t| t.since(&stamps[0]) * 1e-9).collect();
        let max_gap = gap_threshold(&samples, MAX_GROUND_TRUTH_GAP);
        let at = interpolate(&samples, &origin, &seconds, max_gap)
            .into_iter()
            .map(|p| {
                p.map(|world_from_body| {
                    world_from_body * body_from_camera.cast::<CameraFrame, CameraFrame>()
                })
            })
            .collect();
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
        Layout::Euroc,
        ImageList { files, warnings },
        camera,
        Some((cam.join("data.csv"), stamps)),
        ground_truth,
    )?
    .with_camera_source("sensor.yaml"))
}
