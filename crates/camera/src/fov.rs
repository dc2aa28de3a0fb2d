use nalgebra::{Matrix2, Matrix2x3, Point2, Point3, UnitVector3, Vector2};

use crate::CameraError;
use crate::{bearing, perspective_jacobian, pinhole::MIN_DEPTH, CameraModel, Intrinsics};

/// The FOV (arctan) model of Devernay and Faugeras ("Straight lines have to be straight",
/// 2001), as DSO and the TUM mono VO dataset use it: on normalised coordinates `m`, with
/// `r = |m|`, `r_d = atan(2 r tan(ω/2)) / ω` and `m_d = (r_d / r) m`. Its inverse is closed
/// form, `r = tan(r_d ω) / (2 tan(ω/2))`, valid while `r_d ω < π/2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fov {
    k: Intrinsics,
    omega: f64,
    /// `2 tan(ω/2)`.
    two_tan: f64,
}

impl Fov {
    /// Intrinsics and the field-of-view parameter ω (radians, in (0, π)).
    pub fn new(k: Intrinsics, omega: f64) -> Result<Self, CameraError> {
        if !(omega > 0.0 && omega < std::f64::consts::PI) {
            return Err(CameraError(format!(
                "fov omega must lie in (0, π), got {omega}"
            )));
        }
        Ok(Self {
            k,
            omega,
            two_tan: 2.0 * (0.5 * omega).tan(),
        })
    }

    /// ω.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// `r_d / r` and its derivative in r.
    fn ratio(&self, r: f64) -> (f64, f64) {
        let a = self.two_tan;
        if r < 1e-8 {
            // atan(a r) / (ω r) = (a / ω)(1 − (a r)² / 3 + …).
            let g0 = a / self.omega;
            return (
                g0 * (1.0 - (a * r).powi(2) / 3.0),
                -g0 * 2.0 * a * a * r / 3.0,
            );
        }
        let rd = (a * r).atan() / self.omega;
        let drd = a / (self.omega * (1.0 + (a * r).powi(2)));
        (rd / r, (drd * r - rd) / (r * r))
    }
}

impl CameraModel for Fov {
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        if !(p.z > MIN_DEPTH && p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return None;
        }
        let m = Vector2::new(p.x / p.z, p.y / p.z);
        let r = m.norm();
        let (g, dg) = self.ratio(r);
        // ∂(g(r) m)/∂m = g I + (g'(r) / r) m mᵀ
        let jm = if r > 0.0 {
            Matrix2::identity() * g + m * m.transpose() * (dg / r)
        } else {
            Matrix2::identity() * g
        };
        let md = m * g;
        Some((
            self.k.to_pixel(&md),
            self.k.scale() * jm * perspective_jacobian(p),
        ))
    }

    fn unproject(&self, pixel: &Point2<f64>) -> Option<UnitVector3<f64>> {
        let md = self.k.to_normalized(pixel);
        let rd = md.norm();
        if !rd.is_finite() {
            return None;
        }
        if rd * self.omega >= 0.5 * std::f64::consts::PI - 1e-9 {
            return None;
        }
        let m = if rd > 0.0 {
            md * ((rd * self.omega).tan() / (self.two_tan * rd))
        } else {
            md
        };
        Some(bearing(&m))
    }

    fn intrinsics(&self) -> Intrinsics {
        self.k
    }
}
