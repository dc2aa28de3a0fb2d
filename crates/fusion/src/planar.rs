//! Planar poses of a ground vehicle: position in the ground plane and heading.

use nalgebra::{Matrix2, Rotation3, Vector2};

/// An angle wrapped into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

/// The 2D rotation by `theta`.
pub fn rot2(theta: f64) -> Matrix2<f64> {
    let (s, c) = theta.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// `d rot2(θ) / dθ = rot2(θ) J`, with `J` the rotation by 90°.
pub fn rot2_derivative(theta: f64) -> Matrix2<f64> {
    let (s, c) = theta.sin_cos();
    Matrix2::new(-s, -c, c, -s)
}

/// The heading of a rotation of the vehicle frame (x forward, z up): the angle of its x axis
/// in the ground plane.
pub fn yaw_of(r: &Rotation3<f64>) -> f64 {
    let m = r.matrix();
    m[(1, 0)].atan2(m[(0, 0)])
}

/// A vehicle pose in the ground plane: `world_from_vehicle`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Planar {
    /// Position (metres).
    pub translation: Vector2<f64>,
    /// Heading (radians, counter-clockwise about up).
    pub yaw: f64,
}

impl Planar {
    /// A pose at `(x, y)` with heading `yaw`.
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self {
            translation: Vector2::new(x, y),
            yaw,
        }
    }

    /// The inverse pose: this pose's world origin in its own frame.
    pub fn inverse(&self) -> Planar {
        Planar {
            translation: -(rot2(-self.yaw) * self.translation),
            yaw: wrap_angle(-self.yaw),
        }
    }

    /// `other` expressed in this pose's frame: `self⁻¹ ∘ other`.
    pub fn local(&self, other: &Planar) -> Planar {
        Planar {
            translation: rot2(-self.yaw) * (other.translation - self.translation),
            yaw: wrap_angle(other.yaw - self.yaw),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_wrap_and_derivatives_match() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
        let (t, h) = (0.7, 1e-6);
        let fd = (rot2(t + h) - rot2(t - h)) / (2.0 * h);
        assert!((fd - rot2_derivative(t)).abs().max() < 1e-9);
        let (a, b) = (Planar::new(1.0, -2.0, 0.4), Planar::new(-0.5, 3.0, 2.9));
        let back = b.local(&a);
        let inv = a.local(&b).inverse();
        assert!((back.translation - inv.translation).norm() < 1e-12);
        assert!((back.yaw - inv.yaw).abs() < 1e-12);
        let r = Rotation3::from_euler_angles(0.0, 0.0, 1.2);
        assert!((yaw_of(&r) - 1.2).abs() < 1e-12);
    }
}
