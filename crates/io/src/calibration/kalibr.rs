//! Kalibr's `camchain.yaml`: one camera (`cam0`, or the one named) with `camera_model`,
//! `intrinsics`, `distortion_model`, `distortion_coeffs` and `resolution`.

use std::path::Path;

use yaml_rust2::Yaml;

use super::named::{named_distortion, resolution};
use super::yaml::{list, numbers};
use super::{Calibration, CalibrationFormat};
use crate::IoError;

/// The first Kalibr camera (`cam0`, else the lowest `camN`) of a camchain.
pub(super) fn kalibr_camera(doc: &Yaml) -> Option<String> {
    let hash = doc.as_hash()?;
    let mut cams: Vec<(u32, String)> = hash
        .iter()
        .filter_map(|(k, v)| {
            let k = k.as_str()?;
            let n: u32 = k.strip_prefix("cam")?.parse().ok()?;
            (!v["intrinsics"].is_badvalue()).then(|| (n, k.to_string()))
        })
        .collect();
    cams.sort();
    cams.into_iter().next().map(|(_, k)| k)
}

/// One camera of a Kalibr camchain: `camera_model` (pinhole), `intrinsics` [fu fv pu pv],
/// `distortion_model` (radtan, equidistant, fov, none), `distortion_coeffs`, `resolution`.
pub(super) fn kalibr(path: &Path, cam: &Yaml, name: String) -> Result<Calibration, IoError> {
    let model = cam["camera_model"].as_str().unwrap_or("pinhole");
    if model != "pinhole" {
        return Err(IoError::layout(
            path,
            format!("{name}: camera_model `{model}` is not supported (only pinhole, with radtan, equidistant or fov distortion)"),
        ));
    }
    let k = list(path, cam, "intrinsics", 4)?;
    let intrinsics = monocle_camera::Intrinsics::new(k[0], k[1], k[2], k[3])
        .map_err(|e| IoError::layout(path, format!("{name}: {e}")))?;
    let coefficients = numbers(&cam["distortion_coeffs"]).unwrap_or_default();
    let distortion = named_distortion(
        cam["distortion_model"].as_str().unwrap_or("none"),
        &coefficients,
    )
    .map_err(|m| IoError::layout(path, format!("{name}: {m}")))?;
    let r = list(path, cam, "resolution", 2)?;
    Ok(Calibration {
        path: path.to_path_buf(),
        format: CalibrationFormat::Kalibr(name),
        intrinsics: Some(intrinsics),
        distortion,
        resolution: Some(resolution(path, r[0], r[1])?),
    })
}
