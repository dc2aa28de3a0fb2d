//! The YAML calibrations: OpenCV `FileStorage`, ROS `camera_info`, Kalibr `camchain.yaml` and
//! EuRoC `sensor.yaml`, told apart by their keys.

use std::path::Path;

use yaml_rust2::{Yaml, YamlLoader};

use super::{intrinsics_from_matrix, named_distortion, resolution, Calibration, CalibrationFormat};
use crate::IoError;

/// The first document of a YAML text. OpenCV starts its files with `%YAML:1.0`, which is not a
/// YAML directive: that line is blanked (keeping the line numbers).
pub(crate) fn load_yaml(path: &Path, text: &str) -> Result<Yaml, IoError> {
    let text: String = text
        .lines()
        .map(|l| if l.starts_with("%YAML") { "" } else { l })
        .collect::<Vec<_>>()
        .join("\n");
    let docs = YamlLoader::load_from_str(&text)
        .map_err(|e| IoError::parse(path, e.marker().line().max(1), format!("not YAML: {e}")))?;
    docs.into_iter()
        .next()
        .filter(|d| !d.is_null())
        .ok_or_else(|| IoError::layout(path, "empty file"))
}

/// A number of a YAML value (integers included).
fn number(y: &Yaml) -> Option<f64> {
    match y {
        Yaml::Real(s) => s.parse().ok(),
        Yaml::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The numbers of a YAML list.
pub(crate) fn numbers(y: &Yaml) -> Option<Vec<f64>> {
    y.as_vec()?.iter().map(number).collect()
}

/// The numbers of a matrix written as OpenCV and ROS write them (`{rows, cols, data}`), or as
/// a plain list; `None` when the key is absent. A `rows` x `cols` that disagrees with `data`
/// is an error.
fn matrix(path: &Path, doc: &Yaml, key: &str) -> Result<Option<Vec<f64>>, IoError> {
    let y = &doc[key];
    if y.is_badvalue() || y.is_null() {
        return Ok(None);
    }
    let bad = || {
        IoError::layout(
            path,
            format!("`{key}` is not a list of numbers or a {{rows, cols, data}} matrix"),
        )
    };
    if let Some(v) = numbers(y) {
        return Ok(Some(v));
    }
    let data = numbers(&y["data"]).ok_or_else(bad)?;
    if let (Some(r), Some(c)) = (number(&y["rows"]), number(&y["cols"])) {
        if r * c != data.len() as f64 {
            return Err(IoError::layout(
                path,
                format!("`{key}` is {r}x{c} but holds {} numbers", data.len()),
            ));
        }
    }
    Ok(Some(data))
}

/// The first of `keys` present in `doc`.
fn first_key<'a>(doc: &Yaml, keys: &[&'a str]) -> Option<&'a str> {
    keys.iter()
        .copied()
        .find(|k| !doc[*k].is_badvalue() && !doc[*k].is_null())
}

/// A list of exactly `len` numbers under `key`.
fn list(path: &Path, doc: &Yaml, key: &str, len: usize) -> Result<Vec<f64>, IoError> {
    let v = numbers(&doc[key]).ok_or_else(|| {
        IoError::layout(path, format!("`{key}` is missing or not a list of numbers"))
    })?;
    if v.len() != len {
        return Err(IoError::layout(
            path,
            format!("`{key}` has {} numbers, expected {len}", v.len()),
        ));
    }
    Ok(v)
}

/// Parses a YAML calibration of any of the supported tools.
pub(super) fn parse_yaml_calibration(path: &Path, text: &str) -> Result<Calibration, IoError> {
    let doc = load_yaml(path, text)?;
    if let Some(cam) = kalibr_camera(&doc) {
        return kalibr(path, &doc[cam.as_str()], cam);
    }
    if !doc["intrinsics"].is_badvalue() && !doc["resolution"].is_badvalue() {
        return euroc_sensor(path, &doc);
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

/// The keys under which OpenCV's tools and ROS store the camera matrix.
const CAMERA_MATRIX_KEYS: [&str; 4] = ["camera_matrix", "cameraMatrix", "K", "M1"];
/// … and the distortion coefficients.
const DISTORTION_KEYS: [&str; 5] = [
    "distortion_coefficients",
    "dist_coeffs",
    "distCoeffs",
    "D",
    "D1",
];

/// The first Kalibr camera (`cam0`, else the lowest `camN`) of a camchain.
fn kalibr_camera(doc: &Yaml) -> Option<String> {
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
fn kalibr(path: &Path, cam: &Yaml, name: String) -> Result<Calibration, IoError> {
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

/// EuRoC's `sensor.yaml`: `camera_model: pinhole`, `intrinsics` [fu fv cu cv], `resolution`,
/// `distortion_model` (radial-tangential, equidistant) and `distortion_coefficients`.
pub(crate) fn euroc_sensor(path: &Path, doc: &Yaml) -> Result<Calibration, IoError> {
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

/// OpenCV `FileStorage` YAML or ROS `camera_info`: a 3x3 camera matrix, distortion
/// coefficients, `image_width` / `image_height`, and the model in `distortion_model` (ROS:
/// plumb_bob, rational_polynomial, equidistant) or, for OpenCV's fisheye calibration, a
/// `fisheye` flag or a model key naming it. Without a model name, plumb bob.
fn opencv_or_ros(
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
