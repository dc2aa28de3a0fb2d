//! Exponential and logarithm maps of SO(3) and SE(3).
//!
//! Twists are ordered `(ω, v)`: rotation first. `se3_exp` returns the transform
//! `T = exp([ω, v]^)` with `R = exp(ω^)` and `t = V(ω) v` (Barfoot, "State Estimation for
//! Robotics", eq. 7.86 / 7.95). Small angles switch to Taylor series so that the maps are
//! accurate to machine precision near the identity.

use nalgebra::{Matrix3, Rotation3, Vector3, Vector6};

/// Below this angle (rad) the closed forms are replaced by their Taylor expansions.
const SMALL_ANGLE: f64 = 1e-5;

/// `[v]×`, the skew-symmetric cross-product matrix.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// SO(3) exponential: the rotation by angle `|ω|` about `ω / |ω|` (Rodrigues' formula).
pub fn so3_exp(omega: &Vector3<f64>) -> Rotation3<f64> {
    let theta2 = omega.norm_squared();
    let theta = theta2.sqrt();
    let k = skew(omega);
    let (a, b) = if theta < SMALL_ANGLE {
        (1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0)
    } else {
        (theta.sin() / theta, (1.0 - theta.cos()) / theta2)
    };
    Rotation3::from_matrix_unchecked(Matrix3::identity() + k * a + k * k * b)
}

/// SO(3) logarithm: the rotation vector `ω` with `|ω| ∈ [0, π]`.
pub fn so3_log(r: &Rotation3<f64>) -> Vector3<f64> {
    let m = r.matrix();
    let w = Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    );
    // |w| = 2 sin θ and tr R = 1 + 2 cos θ: atan2 keeps θ accurate near 0 and near π.
    let cos = ((m.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let theta = (0.5 * w.norm()).atan2(cos);
    if theta < SMALL_ANGLE {
        // sin θ / θ ≈ 1 − θ²/6  ⇒  ω ≈ w / 2 · (1 + θ²/6)
        w * (0.5 * (1.0 + theta * theta / 6.0))
    } else if theta > std::f64::consts::PI - 1e-3 {
        // Near π the antisymmetric part vanishes: recover the axis from the symmetric part,
        // a aᵀ = I + [a]×² = I + (R + Rᵀ − 2I) / (2 (1 − cos θ)), and its sign from w = 2 sin θ a.
        let s = (m + m.transpose() - Matrix3::identity() * 2.0) / (2.0 * (1.0 - cos));
        let aat = Matrix3::identity() + s;
        let d = aat.diagonal();
        let i = d.imax();
        let mut a = aat.column(i) / d[i].max(0.0).sqrt();
        a.normalize_mut();
        if a.dot(&w) < 0.0 {
            a = -a;
        }
        a * theta
    } else {
        w * (0.5 * theta / theta.sin())
    }
}

/// The left Jacobian `V(ω)` of SO(3): `t = V(ω) v` in the SE(3) exponential.
pub fn so3_left_jacobian(omega: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = omega.norm_squared();
    let theta = theta2.sqrt();
    let k = skew(omega);
    let (b, c) = if theta < SMALL_ANGLE {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        (
            (1.0 - theta.cos()) / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    };
    Matrix3::identity() + k * b + k * k * c
}

/// Inverse of [`so3_left_jacobian`].
pub fn so3_left_jacobian_inverse(omega: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = omega.norm_squared();
    let theta = theta2.sqrt();
    let k = skew(omega);
    // V⁻¹ = I − ½[ω]× + (1/θ² − (1 + cos θ)/(2 θ sin θ)) [ω]×²
    let c = if theta < SMALL_ANGLE {
        1.0 / 12.0 + theta2 / 720.0
    } else {
        1.0 / theta2 - (1.0 + theta.cos()) / (2.0 * theta * theta.sin())
    };
    Matrix3::identity() - k * 0.5 + k * k * c
}

/// SE(3) exponential of the twist `(ω, v)`: returns `(R, t)`.
pub fn se3_exp(xi: &Vector6<f64>) -> (Rotation3<f64>, Vector3<f64>) {
    let omega = Vector3::new(xi[0], xi[1], xi[2]);
    let v = Vector3::new(xi[3], xi[4], xi[5]);
    (so3_exp(&omega), so3_left_jacobian(&omega) * v)
}

/// SE(3) logarithm of `(R, t)`: the twist `(ω, v)`.
pub fn se3_log(r: &Rotation3<f64>, t: &Vector3<f64>) -> Vector6<f64> {
    let omega = so3_log(r);
    let v = so3_left_jacobian_inverse(&omega) * t;
    Vector6::new(omega.x, omega.y, omega.z, v.x, v.y, v.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn so3_log_inverts_exp(x in -3.0..3.0f64, y in -3.0..3.0f64, z in -3.0..3.0f64, s in prop::sample::select(vec![1.0, 1e-3, 1e-7, 1e-12])) {
            let w = Vector3::new(x, y, z) * s;
            prop_assume!(w.norm() < 3.1);
            let back = so3_log(&so3_exp(&w));
            prop_assert!((back - w).norm() <= 1e-12 * (1.0 + w.norm()));
        }

        #[test]
        fn se3_log_inverts_exp(a in prop::array::uniform6(-2.0..2.0f64), s in prop::sample::select(vec![1.0, 1e-4, 1e-9])) {
            let xi = Vector6::from_row_slice(&a) * s;
            // The log returns the rotation angle in [0, π]: stay inside that branch.
            prop_assume!(xi.fixed_rows::<3>(0).norm() < 3.1);
            let (r, t) = se3_exp(&xi);
            let back = se3_log(&r, &t);
            prop_assert!((back - xi).norm() <= 1e-11 * (1.0 + xi.norm()));
        }
    }

    #[test]
    fn exp_matches_nalgebra() {
        let w = Vector3::new(0.3, -0.7, 1.1);
        assert_relative_eq!(so3_exp(&w), Rotation3::new(w), epsilon = 1e-14);
        assert_relative_eq!(
            so3_left_jacobian(&w) * so3_left_jacobian_inverse(&w),
            Matrix3::identity(),
            epsilon = 1e-13
        );
    }

    #[test]
    fn log_near_pi_is_accurate() {
        let w = Vector3::new(1.0, 2.0, -0.5).normalize() * (std::f64::consts::PI - 1e-9);
        let back = so3_log(&so3_exp(&w));
        assert_relative_eq!(so3_exp(&back), so3_exp(&w), epsilon = 1e-12);
    }
}
