//! OpenCV's `FileStorage` YAML (`calibrateCamera`, `fisheye::calibrate`) and ROS's
//! `camera_info` YAML (`ost.yaml` of `camera_calibration`): one reader, since both hold a 3x3
//! camera matrix and distortion coefficients under the same family of keys.

use std::path::Path;

use yaml_rust2::Yaml;

use super::named::{intrinsics_from_matrix, named_distortion, resolution};
use super::yaml::{first_key, matrix, number};
use super::{Calibration, CalibrationFormat};
use crate::IoError;

/// The keys under which OpenCV's tools and ROS store the camera matrix.
pub(super) const CAMERA_MATRIX_KEYS: [&str; 4] = ["camera_matrix", "cameraMatrix", "K", "M1"];
/// … and the distortion coefficients.
const DISTORTION_KEYS: [&str; 5] = [
    "distortion_coefficients",
    "dist_coeffs",
    "distCoeffs",
    "D",
    "D1",
];

/// OpenCV `FileStorage` YAML or ROS `camera_info`: a 3x3 camera matrix, distortion
/// coefficients, `image_width` / `image_height`, and the model in `distortion_model` (ROS:
/// plumb_bob, rational_polynomial, equidistant) or, for OpenCV's fisheye calibration, a
/// `fisheye` flag or a model key naming it. Without a model name, plumb bob.
pub(super) fn opencv_or_ros(
    path: &Path,
    doc: &Yaml,
    format: CalibrationFormat,
) -> Result<Calibration, IoError> {
    let k_key = first_key(doc, &CAMERA_MATRIX_KEYS).unwrap_or("camera_matrix");
    let k = matrix(path, doc, k_key)?.unwrap_or_default();
    let intrinsics = intrinsics_from_matrix(path, &k)?;
    let coefficients = match first_key(doc, &DISTORTION_KEYS) {
        Some(key) => matrix(path, doc, key)?.unwrap_or_default(),
        None => Vec::new(),
    };
    let fisheye_flag = matches!(doc["fisheye"], Yaml::Boolean(true) | Yaml::Integer(1))
        || matches!(doc["is_fisheye"], Yaml::Boolean(true) | Yaml::Integer(1));
    let model = ["distortion_model", "camera_model", "model"]
        .iter()
        .find_map(|k| doc[*k].as_str())
        .unwrap_or(if fisheye_flag { "fisheye" } else { "plumb_bob" });
    let distortion =
        named_distortion(model, &coefficients).map_err(|m| IoError::layout(path, m))?;
    let size = match (
        number(&doc["image_width"]).or(number(&doc["width"])),
        number(&doc["image_height"]).or(number(&doc["height"])),
    ) {
        (Some(w), Some(h)) => Some(resolution(path, w, h)?),
        _ => None,
    };
    Ok(Calibration {
        path: path.to_path_buf(),
        format,
        intrinsics: Some(intrinsics),
        distortion,
        resolution: size,
    })
}
