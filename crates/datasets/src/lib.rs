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

mod bag;
mod camera_source;
mod euroc;
mod folder;
mod frame_names;
mod ground_truth;
mod kitti;
mod live;
mod malaga;
mod masked;
mod optional_files;
mod prefetch;
#[cfg(test)]
mod round_trip;
mod sequence;
mod tum_mono;
mod tum_rgbd;
mod video;
mod write;
mod zip_frames;

use std::fmt;
use std::path::{Path, PathBuf};

use image::GrayImage;
use monocle_geometry::WorldFromCamera;

pub use bag::{open_bag, write_bag, BagSequence};
pub use euroc::{open_euroc, write_euroc, EUROC_FIRST_STAMP_NS};
pub use folder::{open_image_folder, write_image_folder};
pub use frame_names::{natural_cmp, FRAME_EXTENSIONS};
pub use kitti::open_kitti;
pub use live::{LiveFrame, LiveKind, LiveNext, LiveRecording, LiveStream};
pub use malaga::open_malaga;
pub use masked::read_mask;
pub use monocle_rosbag::{BagFormat, BagImages};
pub use prefetch::{frames, prefetch, Frames, Prefetch};
pub use sequence::ImageSequence;
pub use tum_mono::{open_tum_mono, write_tum_mono};
pub use tum_rgbd::{open_tum_rgbd, write_tum_rgbd};
pub use video::{open_video, write_ffv1_video, write_video, VideoSequence, VIDEO_EXTENSIONS};

use monocle_camera::Camera;

use monocle_io::calibration::{read_calibration, Calibration};
use monocle_io::{IoError, Timestamp};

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
    /// TUM mono VO (DSO's format): `images/` or `images.zip`, `times.txt`, `camera.txt`.
    TumMono,
    /// A video file decoded by ffmpeg (given directly, or a folder holding one).
    Video,
    /// A ROS 1 `.bag` file.
    Ros1Bag,
    /// A ROS 2 bag in MCAP storage (`metadata.yaml` + `.mcap`, or one `.mcap` file).
    Ros2Bag,
    /// Rendered in memory by the sim crate.
    Synthetic,
    /// A live source (camera, stream, pipe) read through ffmpeg.
    Live,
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
            Layout::TumMono => "TUM mono VO (images/ or images.zip + times.txt + camera.txt)",
            Layout::Video => "video file (decoded by ffmpeg)",
            Layout::Ros1Bag => "ROS 1 bag (.bag)",
            Layout::Ros2Bag => "ROS 2 bag (MCAP storage)",
            Layout::Synthetic => "synthetic (rendered in memory)",
            Layout::Live => "live source (through ffmpeg)",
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
    /// Where the camera came from: a file and its format (`K.txt + camera.toml`, `calib.txt`,
    /// `camchain.yaml (Kalibr camchain (cam0))`, …), for `monocle info`.
    fn camera_source(&self) -> String {
        String::new()
    }
    /// A ROS bag's topics with their types and counts, as read when it was opened (empty for
    /// other layouts), for `monocle info`.
    fn bag_topics(&self) -> &[monocle_rosbag::TopicSummary] {
        &[]
    }
    /// Ground truth, one camera-to-world pose per frame, if the dataset has it.
    fn ground_truth(&self) -> Option<&[WorldFromCamera]>;
    /// Where the camera sees the scene: white pixels are used, black ones never yield corners
    /// or tracks (`mask.png` beside the frames, or [`OpenOptions::mask`]). `None`: everywhere.
    fn mask(&self) -> Option<&GrayImage> {
        None
    }
    /// Decodes frame `index`.
    fn frame(&self, index: usize) -> Result<Frame, IoError>;
    /// A human-readable name of frame `index` (its file), for messages.
    fn frame_name(&self, index: usize) -> String;
}

/// How to open a dataset beyond its own files.
#[derive(Debug, Clone, Default)]
pub struct OpenOptions {
    /// A calibration file (any format of [`monocle_io::calibration`]) that replaces the dataset's
    /// own camera: `monocle run --camera FILE`. It must fit the frames' size.
    pub camera: Option<PathBuf>,
    /// A mask image replacing the dataset's `mask.png`: `monocle run --mask FILE`.
    pub mask: Option<PathBuf>,
    /// The image topic of a bag that has several: `monocle run BAG --topic /cam0/image_raw`.
    pub topic: Option<String>,
}

/// Opens the dataset in `path`, detecting its layout.
pub fn open_dataset(path: &Path) -> Result<Box<dyn Dataset>, IoError> {
    open_dataset_with(path, &OpenOptions::default())
}

/// [`open_dataset`] with [`OpenOptions`].
pub fn open_dataset_with(path: &Path, options: &OpenOptions) -> Result<Box<dyn Dataset>, IoError> {
    let given = match &options.camera {
        Some(p) => Some(read_calibration(p)?),
        None => None,
    };
    let bag = monocle_rosbag::bag_kind(path)?;
    if bag.is_none() {
        if let Some(t) = &options.topic {
            return Err(IoError::layout(
                path,
                format!("--topic {t} picks an image topic of a ROS bag, and this is not a bag"),
            ));
        }
    }
    let dataset: Box<dyn Dataset> = if let Some(bag) = bag {
        Box::new(open_bag(bag, options.topic.as_deref(), given.as_ref())?)
    } else if path.is_file() {
        Box::new(open_video(path, None, given.as_ref())?)
    } else if let Some(video) = video::video_in(path).filter(|_| !path.join("images").is_dir()) {
        Box::new(open_video(&video, Some(path), given.as_ref())?)
    } else {
        let seq = open_sequence(path, given.as_ref())?;
        Box::new(match (&given, seq.layout()) {
            // These layouts took the given calibration in place of their own already.
            (Some(_), Layout::ImageFolder | Layout::TumRgbd) | (None, _) => seq,
            (Some(c), _) => seq.with_calibration(c)?,
        })
    };
    let beside = if path.is_dir() {
        Some(path.join("mask.png"))
    } else {
        path.parent().map(|p| p.join("mask.png"))
    };
    let mask_path = options
        .mask
        .clone()
        .or_else(|| beside.filter(|p| p.is_file()));
    match mask_path {
        Some(p) => Ok(Box::new(masked::Masked::new(dataset, &p)?)),
        None => Ok(dataset),
    }
}

/// The frames of `path` for a tool that calibrates the camera rather than reading one: an
/// image folder (`images/`, or a folder of images), a video file, or a bag (`topic` as for
/// [`OpenOptions::topic`]). The dataset's camera is a placeholder (a pinhole with the focal
/// length of the image's width) wherever the source has none of its own.
pub fn open_frames(path: &Path, topic: Option<&str>) -> Result<Box<dyn Dataset>, IoError> {
    use monocle_camera::{Distortion, Intrinsics};
    let placeholder = |w: u32, h: u32| -> Result<Calibration, IoError> {
        Ok(Calibration {
            path: PathBuf::from("(placeholder camera, to be calibrated)"),
            format: monocle_io::calibration::CalibrationFormat::KTxt,
            intrinsics: Some(Intrinsics::new(
                f64::from(w),
                f64::from(w),
                f64::from(w) / 2.0,
                f64::from(h) / 2.0,
            )?),
            distortion: Distortion::None,
            resolution: None,
        })
    };
    if let Some(bag) = monocle_rosbag::bag_kind(path)? {
        // A bag's CameraInfo (or none): its size is known once it is read, so read it with
        // any camera and keep the frames.
        let any = placeholder(1, 1)?;
        return Ok(Box::new(open_bag(bag, topic, Some(&any))?));
    }
    if path.is_file() {
        return Ok(Box::new(open_video(path, None, Some(&placeholder(1, 1)?))?));
    }
    if let Some(video) = video::video_in(path).filter(|_| !path.join("images").is_dir()) {
        return Ok(Box::new(open_video(
            &video,
            Some(path),
            Some(&placeholder(1, 1)?),
        )?));
    }
    if !path.is_dir() {
        return Err(IoError::layout(path, "no such file or folder"));
    }
    let dir = if path.join("images").is_dir() {
        path.join("images")
    } else {
        path.to_path_buf()
    };
    let files = sequence::list_images(&dir, |_| true)?;
    let (w, h) = sequence::first_frame_size(&files)?;
    let camera = placeholder(w, h)?.camera(w, h, None)?;
    Ok(Box::new(ImageSequence::new(
        Layout::ImageFolder,
        files,
        camera,
        None,
        None,
    )?))
}

/// The image sequence in `path`, detecting its layout.
fn open_sequence(path: &Path, given: Option<&Calibration>) -> Result<ImageSequence, IoError> {
    if !path.exists() {
        return Err(IoError::layout(path, "no such file or folder"));
    }
    if let Some(cam) = euroc::camera_folder(path) {
        return euroc::open_euroc(&cam);
    }
    if tum_rgbd::looks_like_tum_rgbd(path) {
        return tum_rgbd::open_tum_rgbd(path, given);
    }
    if tum_mono::looks_like_tum_mono(path) {
        return open_tum_mono(path);
    }
    if path.join("image_0").is_dir() && path.join("calib.txt").is_file() {
        return open_kitti(path);
    }
    if malaga::looks_like_malaga(path) {
        return open_malaga(path);
    }
    if path.join("images").is_dir() {
        return open_image_folder(path, given);
    }
    if path.join("sequences").is_dir() {
        return Err(IoError::layout(
            path,
            "this is a KITTI root: pass one sequence folder, e.g. sequences/06",
        ));
    }
    Err(IoError::layout(
        path,
        "not a dataset: expected images/ + K.txt, a KITTI sequence (image_0/ + calib.txt), a EuRoC folder (mav0/cam0/data.csv + sensor.yaml), a TUM RGB-D folder (rgb.txt + rgb/), a TUM mono VO folder (images/ + times.txt + camera.txt), a Malaga extract (*_left.jpg), a video file or a folder holding one video",
    ))
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod timed_tests;
