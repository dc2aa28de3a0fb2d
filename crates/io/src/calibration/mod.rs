//! Calibration files of other tools, read into one [`Calibration`]: monocle's own `K.txt` and
//! `camera.toml`, OpenCV's YAML and XML (`calibrateCamera`, `fisheye::calibrate`), Kalibr's
//! `camchain.yaml`, ROS's `camera_info` YAML (`ost.yaml` of `camera_calibration`) and EuRoC's
//! `sensor.yaml`. [`read_calibration`] tells them apart by extension and content.
//!
//! Every format maps onto the models of `monocle-camera`: plumb bob (radial-tangential, 4, 5
//! or 8 coefficients with the rational terms zero), equidistant (Kannala–Brandt, 4) and, from
//! Kalibr, the FOV model.

pub mod camera_toml;
mod euroc_sensor;
pub mod k_txt;
mod kalibr;
pub mod kitti_calib;
pub mod named;
mod opencv_xml;
mod opencv_yaml;
pub mod tum_camera_txt;
pub mod yaml;

use std::fmt;
use std::path::{Path, PathBuf};

use monocle_camera::{Camera, Distortion, Intrinsics};

pub use camera_toml::{
    camera_toml_string, parse_camera_toml, parse_camera_toml_file, read_camera_toml, CameraTomlFile,
};
pub use euroc_sensor::euroc_sensor;
pub use k_txt::{k_txt_string, parse_k_txt, read_k_txt};
pub use kitti_calib::{parse_kitti_calib, read_kitti_calib};
pub use tum_camera_txt::{parse_camera_txt, TumMonoCamera};

use euroc_sensor::euroc_sensor as read_euroc_sensor;
use kalibr::{kalibr, kalibr_camera};
use opencv_yaml::{opencv_or_ros, CAMERA_MATRIX_KEYS};
use yaml::{first_key, load_yaml};

use crate::text::read_text;
use crate::IoError;

/// The file formats [`read_calibration`] reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CalibrationFormat {
    /// monocle's `K.txt` (intrinsics only).
    KTxt,
    /// monocle's `camera.toml`.
    CameraToml,
    /// OpenCV's `FileStorage` YAML (`%YAML:1.0`, `!!opencv-matrix`).
    OpencvYaml,
    /// OpenCV's `FileStorage` XML (`<opencv_storage>`).
    OpencvXml,
    /// ROS `sensor_msgs/CameraInfo` YAML (as `camera_calibration` writes `ost.yaml`).
    RosCameraInfo,
    /// Kalibr's `camchain.yaml`: the camera of this name (`cam0` unless told).
    Kalibr(String),
    /// EuRoC / ASL `sensor.yaml`.
    EurocSensor,
}

impl fmt::Display for CalibrationFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CalibrationFormat::KTxt => f.write_str("K.txt"),
            CalibrationFormat::CameraToml => f.write_str("camera.toml"),
            CalibrationFormat::OpencvYaml => f.write_str("OpenCV YAML"),
            CalibrationFormat::OpencvXml => f.write_str("OpenCV XML"),
            CalibrationFormat::RosCameraInfo => f.write_str("ROS camera_info YAML"),
            CalibrationFormat::Kalibr(cam) => write!(f, "Kalibr camchain ({cam})"),
            CalibrationFormat::EurocSensor => f.write_str("EuRoC sensor.yaml"),
        }
    }
}

/// A camera calibration as a file gives it: intrinsics (a `camera.toml` may give only the
/// distortion), the distortion model and, when the file states it, the image size.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The file it was read from.
    pub path: PathBuf,
    /// Which format it was.
    pub format: CalibrationFormat,
    /// fx, fy, cx, cy, when the file holds them.
    pub intrinsics: Option<Intrinsics>,
    /// The distortion model.
    pub distortion: Distortion,
    /// Width and height in pixels, when the file states them.
    pub resolution: Option<(u32, u32)>,
}

impl Calibration {
    /// The camera for frames of `width` x `height`: the file's resolution must agree, and
    /// intrinsics must be there (`fallback` gives them for a file that holds only a distortion,
    /// as a `camera.toml` beside a `K.txt`).
    pub fn camera(
        &self,
        width: u32,
        height: u32,
        fallback: Option<Intrinsics>,
    ) -> Result<Camera, IoError> {
        if let Some((w, h)) = self.resolution {
            if (w, h) != (width, height) {
                return Err(IoError::layout(
                    &self.path,
                    format!("calibrated for {w}x{h} images, but the frames are {width}x{height}"),
                ));
            }
        }
        let intrinsics = self.intrinsics.or(fallback).ok_or_else(|| {
            IoError::layout(
                &self.path,
                "holds no intrinsics (fx, fy, cx, cy): add an [intrinsics] table, or put a K.txt beside it",
            )
        })?;
        Camera::new(width, height, intrinsics, self.distortion)
            .map_err(|e| IoError::layout(&self.path, e.to_string()))
    }
}

/// The names under which a calibration file is looked for beside a dataset's frames, in this
/// order (after `K.txt`).
pub const CALIBRATION_NAMES: [&str; 10] = [
    "camera.toml",
    "camera.yaml",
    "camera.yml",
    "camera.xml",
    "calibration.yaml",
    "calibration.yml",
    "calibration.xml",
    "camchain.yaml",
    "camera_info.yaml",
    "ost.yaml",
];

/// The first of [`CALIBRATION_NAMES`] that exists in `dir`.
pub fn find_calibration(dir: &Path) -> Option<PathBuf> {
    CALIBRATION_NAMES
        .iter()
        .map(|n| dir.join(n))
        .find(|p| p.is_file())
}

/// Reads a calibration file of any supported format (see the module's documentation).
pub fn read_calibration(path: &Path) -> Result<Calibration, IoError> {
    parse_calibration(path, &read_text(path)?)
}

/// Parses the text of a calibration file; `path` tells the format by its extension (`.toml`,
/// `.xml`, `K.txt`; otherwise YAML told apart by its keys) and names it in errors.
pub fn parse_calibration(path: &Path, text: &str) -> Result<Calibration, IoError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let calibration = |format, intrinsics, distortion, resolution| Calibration {
        path: path.to_path_buf(),
        format,
        intrinsics,
        distortion,
        resolution,
    };
    match ext.as_str() {
        "toml" => {
            let t = parse_camera_toml_file(path, text)?;
            Ok(calibration(
                CalibrationFormat::CameraToml,
                t.intrinsics,
                t.distortion,
                t.resolution,
            ))
        }
        "xml" => opencv_xml::parse_opencv_xml(path, text),
        "txt" if name == "k.txt" || text.trim_start().starts_with(|c: char| c.is_ascii_digit()) => {
            Ok(calibration(
                CalibrationFormat::KTxt,
                Some(parse_k_txt(path, text)?),
                Distortion::None,
                None,
            ))
        }
        "yaml" | "yml" => parse_yaml_calibration(path, text),
        _ => Err(IoError::layout(
            path,
            "not a calibration file monocle reads: expected K.txt, camera.toml, OpenCV .yaml/.xml, a Kalibr camchain.yaml or a ROS camera_info .yaml",
        )),
    }
}

/// Parses a YAML calibration of any of the supported tools.
fn parse_yaml_calibration(path: &Path, text: &str) -> Result<Calibration, IoError> {
    let doc = load_yaml(path, text)?;
    if let Some(cam) = kalibr_camera(&doc) {
        return kalibr(path, &doc[cam.as_str()], cam);
    }
    if !doc["intrinsics"].is_badvalue() && !doc["resolution"].is_badvalue() {
        return read_euroc_sensor(path, &doc);
    }
    if first_key(&doc, &CAMERA_MATRIX_KEYS).is_some() {
        let format = if text.contains("!!opencv-matrix") || text.starts_with("%YAML") {
            CalibrationFormat::OpencvYaml
        } else {
            CalibrationFormat::RosCameraInfo
        };
        return opencv_or_ros(path, &doc, format);
    }
    Err(IoError::layout(
        path,
        "a YAML file, but not a calibration monocle reads: expected OpenCV's camera_matrix + distortion_coefficients, ROS camera_info, a Kalibr camchain (cam0: intrinsics, …) or a EuRoC sensor.yaml",
    ))
}

#[cfg(test)]
mod tests;
