use nalgebra::{Matrix2x3, Point2, Point3, UnitVector3};

use crate::{bearing, perspective_jacobian, CameraModel, Intrinsics};

/// The ideal perspective camera: `u = fx x / z + cx`, `v = fy y / z + cy`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    k: Intrinsics,
}

/// Points closer to the image plane than this (in z) are outside the pinhole domain.
pub(crate) const MIN_DEPTH: f64 = 1e-9;

impl Pinhole {
    /// A pinhole camera with the given intrinsics.
    pub const fn new(k: Intrinsics) -> Self {
        Self { k }
    }
}

impl CameraModel for Pinhole {
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        if !(p.z > MIN_DEPTH && p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return None;
        }
        let m = nalgebra::Vector2::new(p.x / p.z, p.y / p.z);
        Some((
            self.k.to_pixel(&m),
            self.k.scale() * perspective_jacobian(p),
        ))
    }

    fn unproject(&self, pixel: &Point2<f64>) -> Option<UnitVector3<f64>> {
        if !(pixel.x.is_finite() && pixel.y.is_finite()) {
            return None;
        }
        Some(bearing(&self.k.to_normalized(pixel)))
    }

    fn intrinsics(&self) -> Intrinsics {
        self.k
    }
}
