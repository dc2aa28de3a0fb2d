//! The linear part of every model.

use nalgebra::{Matrix2, Matrix3, Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::CameraError;

/// Focal lengths and principal point, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along x.
    pub fx: f64,
    /// Focal length along y.
    pub fy: f64,
    /// Principal point x.
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
}

impl Intrinsics {
    /// Validated intrinsics: finite, positive focal lengths.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Result<Self, CameraError> {
        let all = [fx, fy, cx, cy];
        if all.iter().any(|v| !v.is_finite()) {
            return Err(CameraError(format!(
                "intrinsics must be finite, got fx {fx} fy {fy} cx {cx} cy {cy}"
            )));
        }
        if fx <= 0.0 || fy <= 0.0 {
            return Err(CameraError(format!(
                "focal lengths must be positive, got fx {fx} fy {fy}"
            )));
        }
        Ok(Self { fx, fy, cx, cy })
    }

    /// The mean of the two focal lengths: pixels per radian at the principal point.
    pub fn mean_focal(&self) -> f64 {
        0.5 * (self.fx + self.fy)
    }

    /// The calibration matrix `K`.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// Normalised image coordinates to pixels.
    pub fn to_pixel(&self, m: &Vector2<f64>) -> Point2<f64> {
        Point2::new(self.fx * m.x + self.cx, self.fy * m.y + self.cy)
    }

    /// Pixels to normalised image coordinates.
    pub fn to_normalized(&self, px: &Point2<f64>) -> Vector2<f64> {
        Vector2::new((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy)
    }

    pub(crate) fn scale(&self) -> Matrix2<f64> {
        Matrix2::new(self.fx, 0.0, 0.0, self.fy)
    }
}
