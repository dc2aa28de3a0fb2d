use nalgebra::{Matrix2, Matrix2x3, Point2, Point3, UnitVector3, Vector2};

use crate::CameraError;
use crate::{
    bearing, check_coefficients, monotonic_limit, perspective_jacobian, pinhole::MIN_DEPTH,
    CameraModel, Intrinsics,
};

/// The radial model of the VAMR course exercises: distortion applied to the pixel offset
/// `d = u − c` of the ideal pinhole pixel `u` from the principal point, with `r = |d|` in
/// pixels: `u_d = c + (1 + k1 r² + k2 r⁴) d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VamrRadial {
    k: Intrinsics,
    c: [f64; 2],
    /// Largest r (pixels) over which `r (1 + k1 r² + k2 r⁴)` increases.
    r_max: f64,
}

impl VamrRadial {
    /// Intrinsics and `[k1, k2]` (per pixel² and pixel⁴).
    pub fn new(k: Intrinsics, c: [f64; 2]) -> Result<Self, CameraError> {
        check_coefficients("vamr-radial", &c)?;
        let [k1, k2] = c;
        let scan = 20.0 * k.fx.max(k.fy);
        let r_max = monotonic_limit(scan, 20_000, |r| {
            let r2 = r * r;
            r * (1.0 + r2 * (k1 + r2 * k2))
        });
        if r_max <= 0.0 {
            return Err(CameraError(format!(
                "vamr-radial coefficients {c:?} leave no valid field of view"
            )));
        }
        Ok(Self { k, c, r_max })
    }

    /// `[k1, k2]`.
    pub fn coefficients(&self) -> [f64; 2] {
        self.c
    }

    fn factor(&self, r2: f64) -> (f64, f64) {
        let [k1, k2] = self.c;
        (1.0 + r2 * (k1 + r2 * k2), k1 + 2.0 * k2 * r2)
    }
}

impl CameraModel for VamrRadial {
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        if !(p.z > MIN_DEPTH && p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return None;
        }
        let m = Vector2::new(p.x / p.z, p.y / p.z);
        let d = Vector2::new(self.k.fx * m.x, self.k.fy * m.y);
        let r2 = d.norm_squared();
        if !(r2 <= self.r_max * self.r_max) {
            return None;
        }
        let (f, df) = self.factor(r2);
        // ∂(f d)/∂d = f I + 2 f'(r²) d dᵀ
        let jd = Matrix2::identity() * f + d * d.transpose() * (2.0 * df);
        let px = Point2::new(self.k.cx + f * d.x, self.k.cy + f * d.y);
        Some((px, jd * self.k.scale() * perspective_jacobian(p)))
    }

    fn unproject(&self, pixel: &Point2<f64>) -> Option<UnitVector3<f64>> {
        let dd = Vector2::new(pixel.x - self.k.cx, pixel.y - self.k.cy);
        let target = dd.norm();
        if !target.is_finite() {
            return None;
        }
        let mut r = target.min(self.r_max);
        let mut converged = target == 0.0;
        for _ in 0..100 {
            if converged {
                break;
            }
            let (f, df) = self.factor(r * r);
            let residual = r * f - target;
            if residual.abs() <= 1e-11 {
                converged = true;
                break;
            }
            // d(r f(r²))/dr = f + 2 r² f'
            let slope = f + 2.0 * r * r * df;
            if slope <= 0.0 {
                return None;
            }
            r = (r - residual / slope).clamp(0.0, self.r_max);
        }
        if !converged {
            return None;
        }
        let d = if target == 0.0 { dd } else { dd * (r / target) };
        Some(bearing(&Vector2::new(d.x / self.k.fx, d.y / self.k.fy)))
    }

    fn intrinsics(&self) -> Intrinsics {
        self.k
    }
}
