use nalgebra::{Matrix2, Matrix2x3, Point2, Point3, UnitVector3, Vector2};

use crate::CameraError;
use crate::{
    bearing, check_coefficients, monotonic_limit, perspective_jacobian, pinhole::MIN_DEPTH,
    CameraModel, Intrinsics,
};

/// Pinhole with Brown–Conrady radial-tangential distortion (OpenCV's plumb bob) on normalised
/// coordinates `m = (x/z, y/z)`, `r² = |m|²`:
///
/// `m_d = m (1 + k1 r² + k2 r⁴ + k3 r⁶) + (2 p1 x y + p2 (r² + 2x²), p1 (r² + 2y²) + 2 p2 x y)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadialTangential {
    k: Intrinsics,
    c: [f64; 5],
    /// Largest r² over which the radial part is monotonic: the valid field of view.
    r2_max: f64,
}

/// Largest normalised radius scanned for the valid field of view (≈ 84° off axis).
const R_SCAN: f64 = 10.0;

impl RadialTangential {
    /// Intrinsics and `[k1, k2, p1, p2, k3]`.
    pub fn new(k: Intrinsics, c: [f64; 5]) -> Result<Self, CameraError> {
        check_coefficients("radial-tangential", &c)?;
        let [k1, k2, _, _, k3] = c;
        let r_max = monotonic_limit(R_SCAN, 20_000, |r| {
            let r2 = r * r;
            r * (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3)))
        });
        if r_max <= 0.0 {
            return Err(CameraError(format!(
                "radial-tangential coefficients {c:?} leave no valid field of view"
            )));
        }
        Ok(Self {
            k,
            c,
            r2_max: r_max * r_max,
        })
    }

    /// `[k1, k2, p1, p2, k3]`.
    pub fn coefficients(&self) -> [f64; 5] {
        self.c
    }

    /// Distorts normalised coordinates; returns `m_d` and `∂m_d / ∂m`.
    pub fn distort(&self, m: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let [k1, k2, p1, p2, k3] = self.c;
        let (x, y) = (m.x, m.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        // d radial / d r²
        let dr = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let j = Matrix2::new(
            radial + 2.0 * x * x * dr + 2.0 * p1 * y + 6.0 * p2 * x,
            2.0 * x * y * dr + 2.0 * p1 * x + 2.0 * p2 * y,
            2.0 * x * y * dr + 2.0 * p1 * x + 2.0 * p2 * y,
            radial + 2.0 * y * y * dr + 6.0 * p1 * y + 2.0 * p2 * x,
        );
        (Vector2::new(xd, yd), j)
    }

    /// Inverts [`Self::distort`] by damped Newton iteration, to `tol` in normalised units.
    pub fn undistort_normalized(&self, md: &Vector2<f64>, tol: f64) -> Option<Vector2<f64>> {
        newton_2d(md, tol, self.r2_max, |m| self.distort(m))
    }
}

/// Solves `f(m) = target` by Newton steps with step halving, starting from `target`.
pub(crate) fn newton_2d(
    target: &Vector2<f64>,
    tol: f64,
    r2_max: f64,
    f: impl Fn(&Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>),
) -> Option<Vector2<f64>> {
    if !(target.x.is_finite() && target.y.is_finite()) {
        return None;
    }
    let mut m = *target;
    let (mut value, mut jac) = f(&m);
    let mut residual = (value - target).norm();
    for _ in 0..100 {
        if residual <= tol {
            return (m.norm_squared() <= r2_max).then_some(m);
        }
        let step = jac.lu().solve(&(value - target))?;
        let mut scale = 1.0;
        loop {
            let candidate = m - step * scale;
            let (v, j) = f(&candidate);
            let r = (v - target).norm();
            if r < residual || scale < 1e-6 {
                m = candidate;
                value = v;
                jac = j;
                residual = r;
                break;
            }
            scale *= 0.5;
        }
    }
    (residual <= tol && m.norm_squared() <= r2_max).then_some(m)
}

impl CameraModel for RadialTangential {
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        if !(p.z > MIN_DEPTH && p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return None;
        }
        let m = Vector2::new(p.x / p.z, p.y / p.z);
        if !(m.norm_squared() <= self.r2_max) {
            return None;
        }
        let (md, jd) = self.distort(&m);
        Some((
            self.k.to_pixel(&md),
            self.k.scale() * jd * perspective_jacobian(p),
        ))
    }

    fn unproject(&self, pixel: &Point2<f64>) -> Option<UnitVector3<f64>> {
        let md = self.k.to_normalized(pixel);
        // 1e-11 px on the smaller focal length.
        let tol = 1e-11 / self.k.fx.max(self.k.fy);
        self.undistort_normalized(&md, tol).map(|m| bearing(&m))
    }

    fn intrinsics(&self) -> Intrinsics {
        self.k
    }
}
