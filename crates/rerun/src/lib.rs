//! `monocle run --rerun FILE.rrd | --rerun-spawn | --rerun-connect [URL]`: the run as a
//! Rerun recording, on a `frame` timeline. Per frame: the camera's pose with its pinhole
//! (a frustum) and the image (JPEG), the keypoints (green) and candidates (red), the
//! trajectory so far, every stage's time as a scalar, and text events (initialisation,
//! keyframes, loss, re-initialisation); every tenth frame, the map. At the end: the final
//! trajectory (after bundle adjustment) as poses on the same timeline (`world/final`), the
//! final map, and the ground truth aligned to the estimate when there is one.
//!
//! The `monocle` CLI builds it with its `rerun` feature (`cargo install --path examples
//! --features rerun`): the rerun crate is large, and the README's first command does not
//! compile it.

use std::path::{Path, PathBuf};

use image::GrayImage;
use monocle_camera::{Camera, CameraModel};
use monocle_pipeline::{FrameResult, FrameStatus, VisualOdometry, WorldFromCamera};
use nalgebra::Point3;

/// What went wrong with a recording: the Rerun SDK's error or the file's, said in words.
#[derive(Debug, thiserror::Error)]
#[error("--rerun: {0}")]
pub struct RerunError(String);

type Res<T> = Result<T, RerunError>;

/// Where the recording goes.
#[derive(Debug, Clone)]
pub enum RerunTarget {
    /// A file, written beside its name and put in place at the end.
    File(PathBuf),
    /// A viewer started for it (`rerun` on PATH).
    Spawn,
    /// A running viewer at this gRPC URL (`None`: Rerun's default, the local viewer).
    Connect(Option<String>),
}

/// The ground truth's camera centres in the estimate's frame: `alignment` takes the
/// estimate onto the ground truth (`s R x + t`), so its inverse takes the ground truth back.
pub fn ground_truth_in_estimate(
    ground_truth: &[WorldFromCamera],
    alignment: &monocle_eval::Similarity,
) -> Vec<Point3<f64>> {
    let inverse_rotation = alignment.rotation.inverse();
    ground_truth
        .iter()
        .map(|g| {
            let x = g.translation() - alignment.translation;
            Point3::from(inverse_rotation * x / alignment.scale)
        })
        .collect()
}

/// The map is logged every this many frames (and at the end).
const MAP_EVERY: usize = 10;

/// JPEG quality of the logged images.
const JPEG_QUALITY: u8 = 85;

/// A recording in progress.
pub struct RerunLog {
    rec: rerun::RecordingStream,
    /// The file being written and its final name (`--rerun FILE`).
    file: Option<(tempfile::TempPath, PathBuf)>,
    trail: Vec<[f32; 3]>,
    last_status: Option<FrameStatus>,
    start: usize,
}

fn rerun_error(e: impl std::fmt::Display) -> RerunError {
    RerunError(e.to_string())
}

/// A pose as Rerun's transform of the camera's space into the world's.
fn transform(pose: &WorldFromCamera) -> rerun::Transform3D {
    let t = pose.translation();
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(pose.rotation());
    rerun::Transform3D::from_translation_rotation(
        [t.x as f32, t.y as f32, t.z as f32],
        rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
    )
}

fn point(p: &Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

impl RerunLog {
    /// Starts the recording (a file is written beside its name and put in place by
    /// [`Self::finish`]; checking that it may be written is the caller's); `camera` gives the
    /// pinhole, `start` the index of the first frame.
    pub fn create(target: &RerunTarget, camera: &Camera, start: usize) -> Res<Self> {
        let builder = rerun::RecordingStreamBuilder::new("monocle");
        let (rec, file) = match target {
            RerunTarget::File(path) => {
                let dir = path
                    .parent()
                    .filter(|d| !d.as_os_str().is_empty())
                    .unwrap_or(Path::new("."));
                // The mode a plainly created file gets, not tempfile's private 0600.
                let temp = monocle_io::atomic::output_builder()
                    .prefix(".monocle-rerun-")
                    .suffix(".rrd")
                    .tempfile_in(dir)
                    .map_err(|e| rerun_error(format!("{}: {e}", dir.display())))?
                    .into_temp_path();
                let rec = builder.save(&*temp).map_err(rerun_error)?;
                (rec, Some((temp, path.clone())))
            }
            RerunTarget::Spawn => (builder.spawn().map_err(rerun_error)?, None),
            RerunTarget::Connect(url) => {
                let rec = match url {
                    Some(u) => builder.connect_grpc_opts(u.clone()),
                    None => builder.connect_grpc(),
                };
                (rec.map_err(rerun_error)?, None)
            }
        };
        let k = camera.intrinsics();
        rec.log_static("world", &rerun::ViewCoordinates::RDF())
            .map_err(rerun_error)?;
        rec.log_static(
            "world/camera/image",
            &rerun::Pinhole::from_focal_length_and_resolution(
                [k.fx as f32, k.fy as f32],
                [camera.width() as f32, camera.height() as f32],
            )
            .with_principal_point([k.cx as f32, k.cy as f32]),
        )
        .map_err(rerun_error)?;
        Ok(Self {
            rec,
            file,
            trail: Vec::new(),
            last_status: None,
            start,
        })
    }

    /// Logs one processed frame.
    pub fn frame(&mut self, r: &FrameResult, vo: &VisualOdometry, image: &GrayImage) -> Res<()> {
        let rec = &self.rec;
        let index = self.start + r.index;
        rec.set_time_sequence("frame", index as i64);
        rec.log("world/camera", &transform(&r.pose))
            .map_err(rerun_error)?;
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, JPEG_QUALITY)
            .encode_image(image)
            .map_err(rerun_error)?;
        rec.log(
            "world/camera/image",
            &rerun::EncodedImage::from_file_contents(jpeg).with_media_type("image/jpeg"),
        )
        .map_err(rerun_error)?;
        let (mut keypoints, mut candidates) = (Vec::new(), Vec::new());
        for t in vo.tracks() {
            let p = [t.pixel.x as f32, t.pixel.y as f32];
            if t.landmark.is_some() {
                keypoints.push(p);
            } else {
                candidates.push(p);
            }
        }
        rec.log(
            "world/camera/image/keypoints",
            &rerun::Points2D::new(keypoints).with_colors([rerun::Color::from_rgb(0, 200, 0)]),
        )
        .map_err(rerun_error)?;
        rec.log(
            "world/camera/image/candidates",
            &rerun::Points2D::new(candidates).with_colors([rerun::Color::from_rgb(220, 0, 0)]),
        )
        .map_err(rerun_error)?;
        self.trail.push(point(&Point3::from(*r.pose.translation())));
        rec.log(
            "world/trajectory",
            &rerun::LineStrips3D::new([self.trail.clone()])
                .with_colors([rerun::Color::from_rgb(220, 40, 40)]),
        )
        .map_err(rerun_error)?;
        if r.index.is_multiple_of(MAP_EVERY) {
            self.map(vo)?;
        }
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
        let t = &r.times;
        for (stage, value) in t.named() {
            rec.log(
                format!("timing/{stage}_ms"),
                &rerun::Scalars::single(ms(value)),
            )
            .map_err(rerun_error)?;
        }
        let event = match (self.last_status, r.status) {
            (Some(FrameStatus::Bootstrapping), FrameStatus::Initialised) => {
                Some("map initialised".to_string())
            }
            (_, FrameStatus::Initialised) => Some("re-initialised".to_string()),
            (_, FrameStatus::Lost) => Some("tracking lost: re-initialising".to_string()),
            _ if r.keyframe => Some(format!(
                "keyframe: {} keypoints, {} new landmarks",
                r.keypoints, r.new_landmarks
            )),
            _ => None,
        };
        if let Some(text) = event {
            rec.log("events", &rerun::TextLog::new(text))
                .map_err(rerun_error)?;
        }
        self.last_status = Some(r.status);
        Ok(())
    }

    fn map(&self, vo: &VisualOdometry) -> Res<()> {
        let points: Vec<[f32; 3]> = vo.landmarks().map(|l| point(&l.position)).collect();
        self.rec
            .log(
                "world/map",
                &rerun::Points3D::new(points).with_colors([rerun::Color::from_rgb(120, 120, 120)]),
            )
            .map_err(rerun_error)
    }

    /// Logs the final trajectory (one pose per frame of the run), the final map and the
    /// aligned ground truth, closes the recording and puts the file in place; returns what
    /// it wrote.
    pub fn finish(
        self,
        poses: &[WorldFromCamera],
        landmarks: &[Point3<f64>],
        ground_truth: Option<Vec<Point3<f64>>>,
    ) -> Res<String> {
        let rec = &self.rec;
        for (i, pose) in poses.iter().enumerate() {
            rec.set_time_sequence("frame", (self.start + i) as i64);
            rec.log("world/final", &transform(pose))
                .map_err(rerun_error)?;
        }
        let end = self.start + poses.len().saturating_sub(1);
        rec.set_time_sequence("frame", end as i64);
        let map: Vec<[f32; 3]> = landmarks.iter().map(point).collect();
        rec.log(
            "world/map",
            &rerun::Points3D::new(map).with_colors([rerun::Color::from_rgb(120, 120, 120)]),
        )
        .map_err(rerun_error)?;
        if let Some(gt) = &ground_truth {
            rec.log_static(
                "world/ground_truth",
                &rerun::LineStrips3D::new([gt.iter().map(point).collect::<Vec<_>>()])
                    .with_colors([rerun::Color::from_rgb(0, 0, 0)]),
            )
            .map_err(rerun_error)?;
        }
        rec.flush_blocking().map_err(rerun_error)?;
        let RerunLog { rec, file, .. } = self;
        drop(rec);
        Ok(match file {
            Some((temp, path)) => {
                temp.persist(&path)
                    .map_err(|e| rerun_error(format!("{}: {e}", path.display())))?;
                format!(
                    "{}: {} frames, the map, {}",
                    path.display(),
                    poses.len(),
                    if ground_truth.is_some() {
                        "the ground truth aligned"
                    } else {
                        "no ground truth"
                    }
                )
            }
            None => format!("{} frames streamed to the viewer", poses.len()),
        })
    }
}
