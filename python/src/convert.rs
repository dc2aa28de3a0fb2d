//! Conversions between numpy arrays and monocle's types, and of errors into `ValueError`.

use image::GrayImage;
use monocle_geometry::pose::rotation_from_matrix;
use monocle_geometry::WorldFromCamera;
use monocle_io::trajectory::ROTATION_TOLERANCE;
use nalgebra::{Matrix3, Vector3};
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// A `ValueError` carrying the Rust error's message.
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The 4x4 camera-to-world matrix of a pose, row-major.
fn matrix_rows(pose: &WorldFromCamera) -> [f64; 16] {
    let m = pose.to_matrix3x4();
    let mut out = [0.0; 16];
    for r in 0..3 {
        for c in 0..4 {
            out[r * 4 + c] = m[(r, c)];
        }
    }
    out[15] = 1.0;
    out
}

/// A pose as a 4x4 float64 array.
pub fn pose_array<'py>(
    py: Python<'py>,
    pose: &WorldFromCamera,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, matrix_rows(pose).to_vec()).reshape([4, 4])
}

/// Poses as an (N, 4, 4) float64 array.
pub fn poses_array<'py>(
    py: Python<'py>,
    poses: &[WorldFromCamera],
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let flat: Vec<f64> = poses.iter().flat_map(matrix_rows).collect();
    PyArray1::from_vec(py, flat).reshape([poses.len(), 4, 4])
}

/// Rows of `K` numbers as an (N, K) float64 array.
pub fn rows_array<'py, const K: usize>(
    py: Python<'py>,
    rows: impl Iterator<Item = [f64; K]>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.flatten().collect();
    let n = flat.len() / K;
    PyArray1::from_vec(py, flat).reshape([n, K])
}

/// Poses from an (N, 4, 4) or (N, 3, 4) array of camera-to-world matrices; a matrix whose
/// rotation block is not a rotation, or a non-finite entry, raises `ValueError`.
pub fn poses_from_array(name: &str, a: &Bound<'_, PyAny>) -> PyResult<Vec<WorldFromCamera>> {
    let a: PyReadonlyArray3<f64> = a.extract().map_err(|_| {
        value_error(format!(
            "{name}: expected a float64 array of shape (N, 4, 4) or (N, 3, 4)"
        ))
    })?;
    let shape = a.shape().to_vec();
    if !(shape[1] == 3 || shape[1] == 4) || shape[2] != 4 {
        return Err(value_error(format!(
            "{name}: expected shape (N, 4, 4) or (N, 3, 4), got {shape:?}"
        )));
    }
    let v = a.as_array();
    (0..shape[0])
        .map(|i| {
            let m = |r: usize, c: usize| v[[i, r, c]];
            if (0..shape[1]).any(|r| (0..4).any(|c| !m(r, c).is_finite())) {
                return Err(value_error(format!("{name}[{i}]: not finite")));
            }
            let r = Matrix3::from_fn(m);
            // The tolerance of the trajectory files' readers: poses written with 6 decimals,
            // or composed over many frames, are rotations only to about 1e-6.
            let rotation = rotation_from_matrix(&r, ROTATION_TOLERANCE)
                .map_err(|e| value_error(format!("{name}[{i}]: {e}")))?;
            Ok(WorldFromCamera::from_parts(
                rotation,
                Vector3::new(m(0, 3), m(1, 3), m(2, 3)),
            ))
        })
        .collect()
}

/// A gray frame from a C-contiguous uint8 array of shape (H, W), or (H, W, 3) RGB converted by
/// BT.601 luma as the CLI converts colour files.
pub fn gray_from_array(image: &Bound<'_, PyAny>) -> PyResult<GrayImage> {
    if let Ok(a) = image.extract::<PyReadonlyArray2<u8>>() {
        let (h, w) = (a.shape()[0], a.shape()[1]);
        let data = a
            .as_slice()
            .map_err(|_| value_error("the image must be C-contiguous (numpy.ascontiguousarray)"))?;
        return GrayImage::from_raw(w as u32, h as u32, data.to_vec())
            .ok_or_else(|| value_error("an image of zero size"));
    }
    if let Ok(a) = image.extract::<PyReadonlyArray3<u8>>() {
        let shape = a.shape().to_vec();
        if shape[2] == 3 {
            let data = a.as_slice().map_err(|_| {
                value_error("the image must be C-contiguous (numpy.ascontiguousarray)")
            })?;
            let gray: Vec<u8> = data
                .chunks_exact(3)
                .map(|p| monocle_io::image_io::luma_bt601(p[0], p[1], p[2]))
                .collect();
            return GrayImage::from_raw(shape[1] as u32, shape[0] as u32, gray)
                .ok_or_else(|| value_error("an image of zero size"));
        }
    }
    let describe = |attr: &str| {
        image
            .getattr(attr)
            .and_then(|v| v.str().map(|s| s.to_string()))
            .unwrap_or_else(|_| "?".into())
    };
    Err(value_error(format!(
        "expected a numpy uint8 array of shape (H, W) or (H, W, 3), got {} with dtype {} and shape {}",
        image.get_type().name().map(|n| n.to_string()).unwrap_or_default(),
        describe("dtype"),
        describe("shape"),
    )))
}
