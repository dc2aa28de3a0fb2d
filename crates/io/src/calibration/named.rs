//! What the formats share: a distortion model named as the tools name it, an image size, and
//! intrinsics from a 3x3 camera matrix.

use std::path::Path;

use monocle_camera::{Distortion, Intrinsics};

use crate::IoError;

/// Intrinsics from a row-major 3x3 camera matrix without skew.
pub fn intrinsics_from_matrix(path: &Path, k: &[f64]) -> Result<Intrinsics, IoError> {
    if k.len() != 9 {
        return Err(IoError::layout(
            path,
            format!("the camera matrix has {} numbers, expected 9", k.len()),
        ));
    }
    if k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        return Err(IoError::layout(
            path,
            format!("the camera matrix must have the form [fx 0 cx; 0 fy cy; 0 0 1] (no skew), got {k:?}"),
        ));
    }
    Intrinsics::new(k[0], k[4], k[2], k[5]).map_err(|e| IoError::layout(path, e.to_string()))
}

/// The distortion a tool names `model` with `coefficients`, in the tools' common spellings.
/// All-zero coefficients are no distortion, and so are none.
pub fn named_distortion(model: &str, coefficients: &[f64]) -> Result<Distortion, String> {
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
pub fn resolution(path: &Path, w: f64, h: f64) -> Result<(u32, u32), IoError> {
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
