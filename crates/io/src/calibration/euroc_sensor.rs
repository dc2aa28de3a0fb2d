//! EuRoC / ASL `sensor.yaml`, the camera file of the EuRoC MAV dataset.

use std::path::Path;

use yaml_rust2::Yaml;

use super::named::{named_distortion, resolution};
use super::yaml::{list, numbers};
use super::{Calibration, CalibrationFormat};
use crate::IoError;

/// EuRoC's `sensor.yaml`: `camera_model: pinhole`, `intrinsics` [fu fv cu cv], `resolution`,
/// `distortion_model` (radial-tangential, equidistant) and `distortion_coefficients`.
pub fn euroc_sensor(path: &Path, doc: &Yaml) -> Result<Calibration, IoError> {
    let model = doc["camera_model"].as_str().unwrap_or("pinhole");
    if model != "pinhole" {
        return Err(IoError::layout(
            path,
            format!("camera_model `{model}` is not supported (only pinhole, with radial-tangential or equidistant distortion)"),
        ));
    }
    let r = list(path, doc, "resolution", 2)?;
    let k = list(path, doc, "intrinsics", 4)?;
    let intrinsics = monocle_camera::Intrinsics::new(k[0], k[1], k[2], k[3])
        .map_err(|e| IoError::layout(path, e.to_string()))?;
    let coefficients = numbers(&doc["distortion_coefficients"]).unwrap_or_default();
    let distortion = named_distortion(
        doc["distortion_model"].as_str().unwrap_or("none"),
        &coefficients,
    )
    .map_err(|m| IoError::layout(path, m))?;
    Ok(Calibration {
        path: path.to_path_buf(),
        format: CalibrationFormat::EurocSensor,
        intrinsics: Some(intrinsics),
        distortion,
        resolution: Some(resolution(path, r[0], r[1])?),
    })
}
