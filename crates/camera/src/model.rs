//! The one trait every camera model implements, and the helpers the models share.

use nalgebra::{Matrix2x3, Point2, Point3, UnitVector3, Vector2};

use crate::{CameraError, Intrinsics};

/// A camera model: projection of camera-frame points to pixels and back to bearings.
pub trait CameraModel {
    /// Projects a point in the camera frame to a pixel, or `None` outside the model's valid
    /// domain (behind a perspective camera, or beyond the field of view where the distortion
    /// polynomial stops being monotonic).
    fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        self.project_with_jacobian(p).map(|(px, _)| px)
    }

    /// The projection and its 2x3 Jacobian `∂pixel / ∂p`: what every refinement (pose,
    /// point, bundle adjustment) needs of a camera.
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)>;

    /// The unit bearing of a pixel, or `None` where the pixel has no preimage in the model's
    /// domain (or the iterative inversion does not converge).
    fn unproject(&self, pixel: &Point2<f64>) -> Option<UnitVector3<f64>>;

    /// The linear part of the model: focal lengths and principal point.
    fn intrinsics(&self) -> Intrinsics;
}

/// Checks distortion coefficients for finiteness.
pub(crate) fn check_coefficients(name: &str, c: &[f64]) -> Result<(), CameraError> {
    if c.iter().any(|v| !v.is_finite()) {
        return Err(CameraError(format!(
            "{name} coefficients must be finite, got {c:?}"
        )));
    }
    Ok(())
}

/// The largest radius (up to `limit`) over which `r ↦ r · f(r)` keeps increasing, scanned in
/// `steps` steps: beyond it the distortion folds back and has no unique inverse.
pub(crate) fn monotonic_limit(limit: f64, steps: usize, g: impl Fn(f64) -> f64) -> f64 {
    let mut prev = g(0.0);
    for i in 1..=steps {
        let r = limit * i as f64 / steps as f64;
        let v = g(r);
        if !(v > prev) {
            // Stay one step inside the fold.
            return limit * (i.saturating_sub(1)) as f64 / steps as f64;
        }
        prev = v;
    }
    limit
}

/// `∂(x/z, y/z) / ∂(x, y, z)`.
pub(crate) fn perspective_jacobian(p: &Point3<f64>) -> Matrix2x3<f64> {
    let iz = 1.0 / p.z;
    Matrix2x3::new(iz, 0.0, -p.x * iz * iz, 0.0, iz, -p.y * iz * iz)
}

/// Bearing of normalised coordinates `(x, y, 1)`.
pub(crate) fn bearing(m: &Vector2<f64>) -> UnitVector3<f64> {
    UnitVector3::new_normalize(nalgebra::Vector3::new(m.x, m.y, 1.0))
}
