//! Calibration files of other tools, read into one [`Calibration`]: monocle's own `K.txt` and
//! `camera.toml`, OpenCV's YAML and XML (`calibrateCamera`, `fisheye::calibrate`), Kalibr's
//! `camchain.yaml`, ROS's `camera_info` YAML (`ost.yaml` of `camera_calibration`) and EuRoC's
//! `sensor.yaml`. [`read_calibration`] tells them apart by extension and content.
//!
//! Every format maps onto the models of `monocle-camera`: plumb bob (radial-tangential, 4, 5
//! or 8 coefficients with the rational terms zero), equidistant (Kannala–Brandt, 4) and, from
//! Kalibr, the FOV model.

mod xml;
mod yaml;

use std::fmt;
use std::path::{Path, PathBuf};

use monocle_camera::{Camera, Distortion, Intrinsics};

pub(crate) use crate::calib::intrinsics_from_matrix;
use crate::calib::{parse_camera_toml_file, parse_k_txt, read_text};
use crate::IoError;

pub(crate) use yaml::{euroc_sensor, load_yaml, numbers};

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
        "xml" => xml::parse_opencv_xml(path, text),
        "txt" if name == "k.txt" || text.trim_start().starts_with(|c: char| c.is_ascii_digit()) => {
            Ok(calibration(
                CalibrationFormat::KTxt,
                Some(parse_k_txt(path, text)?),
                Distortion::None,
                None,
            ))
        }
        "yaml" | "yml" => yaml::parse_yaml_calibration(path, text),
        _ => Err(IoError::layout(
            path,
            "not a calibration file monocle reads: expected K.txt, camera.toml, OpenCV .yaml/.xml, a Kalibr camchain.yaml or a ROS camera_info .yaml",
        )),
    }
}

/// The distortion a tool names `model` with `coefficients`, in the tools' common spellings.
/// All-zero coefficients are no distortion, and so are none.
pub(crate) fn named_distortion(model: &str, coefficients: &[f64]) -> Result<Distortion, String> {
    let model = model.trim().to_ascii_lowercase();
    if coefficients.iter().all(|v| *v == 0.0) {
        return Ok(Distortion::None);
    }
    let radtan = |k: &[f64]| -> Result<Distortion, String> {
        // OpenCV's order: k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [τx τy]]]]; only the plumb-bob
        // terms are modelled, the rest must be zero.
        let get = |i: usize| k.get(i).copied().unwrap_or(0.0);
        if let Some(i) = (5..k.len()).find(|&i| k[i] != 0.0) {
            return Err(format!(
                "coefficient {} of {} is not zero: only the plumb-bob terms k1 k2 p1 p2 k3 are supported (no rational, thin-prism or tilt terms)",
                i + 1,
                k.len()
            ));
        }
        Ok(Distortion::RadialTangential {
            k1: get(0),
            k2: get(1),
            p1: get(2),
            p2: get(3),
            k3: get(4),
        })
    };
    match (model.as_str(), coefficients.len()) {
        (
            "plumb_bob" | "plumb-bob" | "radtan" | "radial-tangential" | "radial_tangential"
            | "rational_polynomial" | "brown" | "opencv",
            4 | 5 | 8 | 12 | 14,
        ) => radtan(coefficients),
        ("equidistant" | "equi" | "fisheye" | "kannala-brandt" | "kannala_brandt", 4) => {
            Ok(Distortion::KannalaBrandt {
                k1: coefficients[0],
                k2: coefficients[1],
                k3: coefficients[2],
                k4: coefficients[3],
            })
        }
        ("fov", 1) => Ok(Distortion::Fov {
            omega: coefficients[0],
        }),
        (m, n) => Err(format!(
            "distortion model `{m}` with {n} coefficients is not supported (plumb_bob / radtan: 4, 5, 8, 12 or 14; equidistant / fisheye: 4; fov: 1)"
        )),
    }
}

/// An image size from two numbers, checked.
pub(crate) fn resolution(path: &Path, w: f64, h: f64) -> Result<(u32, u32), IoError> {
    if !(w >= 1.0
        && h >= 1.0
        && w <= 65535.0
        && h <= 65535.0
        && w.fract() == 0.0
        && h.fract() == 0.0)
    {
        return Err(IoError::layout(
            path,
            format!("resolution {w}x{h} is not an image size"),
        ));
    }
    Ok((w as u32, h as u32))
}

#[cfg(test)]
mod tests;
