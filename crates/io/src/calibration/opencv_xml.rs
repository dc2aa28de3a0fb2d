//! OpenCV `FileStorage` XML: `<opencv_storage>` holding `<camera_matrix type_id="opencv-matrix">`
//! (`rows`, `cols`, `dt`, `data`), `<distortion_coefficients>`, `<image_width>`,
//! `<image_height>`, and for fisheye calibrations a `<distortion_model>` or `<fisheye>` entry.

use std::path::Path;

use roxmltree::{Document, Node};

use super::named::{intrinsics_from_matrix, named_distortion, resolution};
use super::{Calibration, CalibrationFormat};
use crate::IoError;

/// The text of the child element `name` of `node`.
fn child_text<'a>(node: Node<'a, 'a>, name: &str) -> Option<&'a str> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == name)
        .map(|c| c.text().unwrap_or("").trim())
}

/// Whitespace-separated numbers, checked.
fn numbers_of(path: &Path, what: &str, text: &str) -> Result<Vec<f64>, IoError> {
    text.split_whitespace()
        .map(|s| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    IoError::layout(path, format!("`{what}`: '{s}' is not a finite number"))
                })
        })
        .collect()
}

/// The numbers of an `opencv-matrix` element (or of a plain element holding numbers).
fn matrix(path: &Path, root: Node, names: &[&str]) -> Result<Option<Vec<f64>>, IoError> {
    let Some(node) = root
        .children()
        .find(|c| c.is_element() && names.contains(&c.tag_name().name()))
    else {
        return Ok(None);
    };
    let name = node.tag_name().name();
    match child_text(node, "data") {
        Some(data) => {
            let v = numbers_of(path, name, data)?;
            let dims = (child_text(node, "rows"), child_text(node, "cols"));
            if let (Some(r), Some(c)) = dims {
                let (r, c) = (r.parse::<usize>().ok(), c.parse::<usize>().ok());
                if r.zip(c).map(|(r, c)| r * c) != Some(v.len()) {
                    return Err(IoError::layout(
                        path,
                        format!(
                            "`{name}`: rows x cols does not match its {} numbers",
                            v.len()
                        ),
                    ));
                }
            }
            Ok(Some(v))
        }
        None => Ok(Some(numbers_of(path, name, node.text().unwrap_or(""))?)),
    }
}

/// Parses an OpenCV XML calibration.
pub(super) fn parse_opencv_xml(path: &Path, text: &str) -> Result<Calibration, IoError> {
    let doc = Document::parse(text)
        .map_err(|e| IoError::parse(path, e.pos().row as usize, format!("not XML: {e}")))?;
    let root = doc.root_element();
    if root.tag_name().name() != "opencv_storage" {
        return Err(IoError::layout(
            path,
            format!(
                "an XML file, but its root is <{}>, not OpenCV's <opencv_storage>",
                root.tag_name().name()
            ),
        ));
    }
    let k = matrix(path, root, &["camera_matrix", "cameraMatrix", "K", "M1"])?
        .ok_or_else(|| IoError::layout(path, "no <camera_matrix> (or cameraMatrix, K)"))?;
    let intrinsics = intrinsics_from_matrix(path, &k)?;
    let coefficients = matrix(
        path,
        root,
        &[
            "distortion_coefficients",
            "dist_coeffs",
            "distCoeffs",
            "D",
            "D1",
        ],
    )?
    .unwrap_or_default();
    let flag = |name: &str| {
        child_text(root, name).is_some_and(|t| t == "1" || t.eq_ignore_ascii_case("true"))
    };
    let fisheye = flag("fisheye") || flag("is_fisheye");
    let model = ["distortion_model", "camera_model", "model"]
        .iter()
        .find_map(|n| child_text(root, n))
        .map(|m| m.trim_matches('"').to_string())
        .unwrap_or_else(|| if fisheye { "fisheye" } else { "plumb_bob" }.to_string());
    let distortion =
        named_distortion(&model, &coefficients).map_err(|m| IoError::layout(path, m))?;
    let number = |name: &str| child_text(root, name).and_then(|t| t.parse::<f64>().ok());
    let size = match (number("image_width"), number("image_height")) {
        (Some(w), Some(h)) => Some(resolution(path, w, h)?),
        _ => None,
    };
    Ok(Calibration {
        path: path.to_path_buf(),
        format: CalibrationFormat::OpencvXml,
        intrinsics: Some(intrinsics),
        distortion,
        resolution: size,
    })
}
