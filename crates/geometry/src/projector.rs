//! What the refinements need of a camera: projection with its Jacobian. `monocle-io`
//! implements it for every camera model; [`PinholeProjector`] serves users of this crate alone.

use nalgebra::{Matrix2x3, Point2, Point3};

/// Projects camera-frame points to pixels.
pub trait Projector {
    /// The pixel of `p` (camera frame) and `∂pixel/∂p`, or `None` outside the model's domain.
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)>;
}

/// The ideal pinhole `u = fx x/z + cx`, `v = fy y/z + cy`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinholeProjector {
    /// Focal length x (pixels).
    pub fx: f64,
    /// Focal length y (pixels).
    pub fy: f64,
    /// Principal point x.
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
}

impl PinholeProjector {
    /// The projector of normalised image coordinates scaled to `focal` pixels per unit: for
    /// residuals in "pixels" when the points are bearings.
    pub fn normalized(focal: f64) -> Self {
        Self {
            fx: focal,
            fy: focal,
            cx: 0.0,
            cy: 0.0,
        }
    }
}

impl Projector for PinholeProjector {
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        if !(p.z > 1e-9) {
            return None;
        }
        let iz = 1.0 / p.z;
        let (x, y) = (p.x * iz, p.y * iz);
        let j = Matrix2x3::new(
            self.fx * iz,
            0.0,
            -self.fx * x * iz,
            0.0,
            self.fy * iz,
            -self.fy * y * iz,
        );
        Some((Point2::new(self.fx * x + self.cx, self.fy * y + self.cy), j))
    }
}
