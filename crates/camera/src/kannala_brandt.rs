use nalgebra::{Matrix2x3, Point2, Point3, UnitVector3, Vector2, Vector3};

use crate::CameraError;
use crate::{check_coefficients, monotonic_limit, CameraModel, Intrinsics};

/// Kannala–Brandt fisheye (OpenCV's `cv::fisheye`, the equidistant model with a polynomial):
/// with `θ = atan2(√(x² + y²), z)` the angle off the optical axis,
/// `θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸)` and `m_d = θ_d (x, y) / √(x² + y²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KannalaBrandt {
    k: Intrinsics,
    c: [f64; 4],
    /// Largest θ over which θ_d(θ) increases: the valid field of view (at most π).
    theta_max: f64,
}

impl KannalaBrandt {
    /// Intrinsics and `[k1, k2, k3, k4]`.
    pub fn new(k: Intrinsics, c: [f64; 4]) -> Result<Self, CameraError> {
        check_coefficients("kannala-brandt", &c)?;
        let model = Self {
            k,
            c,
            theta_max: 0.0,
        };
        let theta_max = monotonic_limit(std::f64::consts::PI, 20_000, |t| model.theta_d(t).0);
        if theta_max <= 0.0 {
            return Err(CameraError(format!(
                "kannala-brandt coefficients {c:?} leave no valid field of view"
            )));
        }
        Ok(Self { theta_max, ..model })
    }

    /// `[k1, k2, k3, k4]`.
    pub fn coefficients(&self) -> [f64; 4] {
        self.c
    }

    /// The largest incidence angle (rad) the model accepts.
    pub fn max_incidence(&self) -> f64 {
        self.theta_max
    }

    /// `θ_d(θ)` and its derivative.
    fn theta_d(&self, theta: f64) -> (f64, f64) {
        let [k1, k2, k3, k4] = self.c;
        let t2 = theta * theta;
        let poly = 1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)));
        let dpoly = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)));
        (theta * poly, dpoly)
    }
}

impl CameraModel for KannalaBrandt {
    fn project_with_jacobian(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return None;
        }
        let r2 = p.x * p.x + p.y * p.y;
        let r = r2.sqrt();
        let n2 = r2 + p.z * p.z;
        if n2 == 0.0 {
            return None;
        }
        let theta = r.atan2(p.z);
        if theta > self.theta_max {
            return None;
        }
        let (td, dtd) = self.theta_d(theta);
        let (m, jm) = if r < 1e-12 * p.z.abs().max(1e-300) {
            // On the axis θ_d / r → 1/z: the map is the pinhole one to first order.
            let iz = 1.0 / p.z;
            (
                Vector2::new(p.x * iz, p.y * iz),
                Matrix2x3::new(iz, 0.0, -p.x * iz * iz, 0.0, iz, -p.y * iz * iz),
            )
        } else {
            // g = θ_d / r;  m = g (x, y).
            let g = td / r;
            let dtheta_dr = p.z / n2;
            let dtheta_dz = -r / n2;
            let dg_dr = (dtd * dtheta_dr - g) / r;
            let dg_dz = dtd * dtheta_dz / r;
            let (ux, uy) = (p.x / r, p.y / r);
            (
                Vector2::new(g * p.x, g * p.y),
                Matrix2x3::new(
                    g + p.x * dg_dr * ux,
                    p.x * dg_dr * uy,
                    p.x * dg_dz,
                    p.y * dg_dr * ux,
                    g + p.y * dg_dr * uy,
                    p.y * dg_dz,
                ),
            )
        };
        Some((self.k.to_pixel(&m), self.k.scale() * jm))
    }

    fn unproject(&self, pixel: &Point2<f64>) -> Option<UnitVector3<f64>> {
        let md = self.k.to_normalized(pixel);
        let target = md.norm();
        if !target.is_finite() {
            return None;
        }
        if target == 0.0 {
            return Some(Vector3::z_axis());
        }
        let tol = 1e-11 / self.k.fx.max(self.k.fy);
        let mut theta = target.min(self.theta_max);
        let mut converged = false;
        for _ in 0..100 {
            let (td, dtd) = self.theta_d(theta);
            let residual = td - target;
            if residual.abs() <= tol {
                converged = true;
                break;
            }
            if dtd <= 0.0 {
                return None;
            }
            theta = (theta - residual / dtd).clamp(0.0, self.theta_max);
        }
        if !converged || theta > self.theta_max {
            return None;
        }
        let (s, c) = theta.sin_cos();
        Some(UnitVector3::new_normalize(Vector3::new(
            s * md.x / target,
            s * md.y / target,
            c,
        )))
    }

    fn intrinsics(&self) -> Intrinsics {
        self.k
    }
}
