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

use crate::ground_truth::{attach, gap_threshold, interpolate};
use crate::sequence::{read_frame_list, ImageList};
use crate::{ImageSequence, Layout};
use monocle_io::calibration::euroc_sensor;
use monocle_io::calibration::yaml::{load_yaml, numbers};
use monocle_io::image_io::read_dimensions;
use monocle_io::text::read_text;
use monocle_io::trajectory::{parse_euroc, ROTATION_TOLERANCE};
use monocle_io::{IoError, Timestamp};
use std::fmt::Write as _;

use monocle_camera::{CameraModel, Distortion};
use monocle_io::atomic::write_atomic;
use monocle_io::image_io::write_png;
use nalgebra::UnitQuaternion;

use crate::write::{nanos_from, write_frames};
use crate::Dataset;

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

/// The first frame's timestamp (ns) [`write_euroc`] writes: a EuRoC-sized epoch, beyond what an
/// f64 holds exactly.
pub const EUROC_FIRST_STAMP_NS: u64 = 1_403_636_579_763_555_584;

/// Writes `dataset` in the EuRoC layout into `dir`, its first frame at
/// [`EUROC_FIRST_STAMP_NS`], with `body_from_camera` as `T_BS` (the ground truth, when the
/// dataset has one, is the body's pose, `T_W_B = T_W_C · T_BS⁻¹`). The VAMR radial and FOV
/// models have no EuRoC form: an error.
pub fn write_euroc(
    dataset: &dyn Dataset,
    dir: &Path,
    body_from_camera: &WorldFromCamera,
) -> Result<(), IoError> {
    let camera = dataset.camera();
    let (model, coefficients) = match camera.distortion() {
        Distortion::None => ("radial-tangential", vec![0.0; 4]),
        Distortion::RadialTangential { k1, k2, p1, p2, k3 } => {
            ("radial-tangential", vec![k1, k2, p1, p2, k3])
        }
        Distortion::KannalaBrandt { k1, k2, k3, k4 } => ("equidistant", vec![k1, k2, k3, k4]),
        Distortion::VamrRadial { .. } | Distortion::Fov { .. } => {
            return Err(IoError::layout(
                dir,
                "the VAMR radial and FOV models have no EuRoC form",
            ))
        }
    };
    let cam = dir.join("mav0/cam0");
    let data = cam.join("data");
    std::fs::create_dir_all(&data).map_err(|e| IoError::file(&data, e))?;
    let stamps = nanos_from(dataset, EUROC_FIRST_STAMP_NS);
    let k = camera.intrinsics();
    let m = body_from_camera.isometry().to_homogeneous();
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let t_bs: Vec<f64> = (0..4)
        .flat_map(|r| (0..4).map(move |c| (r, c)))
        .map(|(r, c)| m[(r, c)])
        .collect();
    let fps = if stamps.len() > 1 {
        1e9 / (stamps[1] - stamps[0]) as f64
    } else {
        20.0
    };
    let yaml = format!(
        "%YAML:1.0\nsensor_type: camera\ncomment: written by monocle\nT_BS:\n  cols: 4\n  rows: 4\n  data: [{}]\nrate_hz: {}\nresolution: [{}, {}]\ncamera_model: pinhole\nintrinsics: [{}, {}, {}, {}]\ndistortion_model: {model}\ndistortion_coefficients: [{}]\n",
        join(&t_bs),
        fps.round(),
        camera.width(),
        camera.height(),
        k.fx,
        k.fy,
        k.cx,
        k.cy,
        join(&coefficients)
    );
    write_atomic(&cam.join("sensor.yaml"), yaml.as_bytes())?;
    let mut csv = String::from("#timestamp [ns],filename\n");
    for stamp in &stamps {
        let _ = writeln!(csv, "{stamp},{stamp}.png");
    }
    write_atomic(&cam.join("data.csv"), csv.as_bytes())?;
    if let Some(poses) = dataset.ground_truth() {
        let gt_dir = dir.join("mav0/state_groundtruth_estimate0");
        std::fs::create_dir_all(&gt_dir).map_err(|e| IoError::file(&gt_dir, e))?;
        let mut gt = String::from(
            "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n",
        );
        let camera_from_body = body_from_camera.inverse();
        for (stamp, pose) in stamps.iter().zip(poses) {
            let body: WorldFromCamera = (*pose * camera_from_body).cast();
            let (t, q) = (
                body.translation(),
                UnitQuaternion::from_rotation_matrix(body.rotation()),
            );
            let _ = writeln!(
                gt,
                "{stamp},{},{},{},{},{},{},{}",
                t.x, t.y, t.z, q.w, q.i, q.j, q.k
            );
        }
        write_atomic(&gt_dir.join("data.csv"), gt.as_bytes())?;
    }
    write_frames(dataset, |i, image| {
        write_png(&data.join(format!("{}.png", stamps[i])), image)
    })
}

#[cfg(test)]
mod round_trip_tests {
    use crate::round_trip::{assert_round_trip, kannala_brandt, radial_tangential, Keeps};
    use crate::Layout;
    use monocle_geometry::WorldFromCamera;
    use nalgebra::{IsometryMatrix3, Rotation3, Translation3};

    #[test]
    fn a_euroc_folder_reads_back_what_was_written() {
        // A camera mounted off the body's origin: the ground truth goes through T_BS and back.
        let body_from_camera = WorldFromCamera::from_isometry(IsometryMatrix3::from_parts(
            Translation3::new(-0.02, 0.07, 0.01),
            Rotation3::from_euler_angles(0.0, 0.0, 1.5),
        ));
        for distortion in [radial_tangential(), kannala_brandt()] {
            let keeps = Keeps {
                layout: Layout::Euroc,
                ground_truth: true,
            };
            assert_round_trip(distortion, "MH_01", keeps, |d, dir| {
                super::write_euroc(d, dir, &body_from_camera)
            });
        }
    }
}
