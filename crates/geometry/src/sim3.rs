//! Similarity transforms, typed by direction as [`Pose`] is: `Sim3<To, From>` maps
//! `p_to = s R p_from + t`. Monocular maps drift in scale as well as in pose, so a loop is a
//! similarity between two keyframes, not a rigid motion ("Scale Drift-Aware Large Scale
//! Monocular SLAM", Strasdat, Montiel and Davison, RSS 2010).
//!
//! Also Umeyama's closed-form least-squares similarity between point sets (S. Umeyama,
//! "Least-squares estimation of transformation parameters between two point patterns", PAMI
//! 1991, eqs. 40–42).

use std::fmt;
use std::marker::PhantomData;
use std::ops::Mul;

use nalgebra::{Matrix3, Point3, Rotation3, Vector3};

use crate::lie::{so3_exp, so3_log};
use crate::pose::Pose;

/// Seven numbers: a similarity's tangent, ordered `(ω, t, ln s)`.
pub type Sim3Tangent = nalgebra::SVector<f64, 7>;

/// `p_to = s R p_from + t`.
pub struct Sim3<To, From> {
    /// `s`, positive.
    pub scale: f64,
    /// `R`.
    pub rotation: Rotation3<f64>,
    /// `t`.
    pub translation: Vector3<f64>,
    frames: PhantomData<fn(From) -> To>,
}

impl<To, From> Clone for Sim3<To, From> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<To, From> Copy for Sim3<To, From> {}

impl<To, From> PartialEq for Sim3<To, From> {
    fn eq(&self, other: &Self) -> bool {
        (self.scale, self.rotation, self.translation)
            == (other.scale, other.rotation, other.translation)
    }
}

impl<To, From> fmt::Debug for Sim3<To, From> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Sim3")
            .field("scale", &self.scale)
            .field("rotation", self.rotation.matrix())
            .field("translation", &self.translation)
            .finish()
    }
}

impl<To, From> Sim3<To, From> {
    /// `s R x + t`.
    pub fn new(scale: f64, rotation: Rotation3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            scale,
            rotation,
            translation,
            frames: PhantomData,
        }
    }

    /// The identity.
    pub fn identity() -> Self {
        Self::new(1.0, Rotation3::identity(), Vector3::zeros())
    }

    /// A rigid transform as a similarity of scale 1.
    pub fn from_pose(pose: &Pose<To, From>) -> Self {
        Self::new(1.0, *pose.rotation(), *pose.translation())
    }

    /// The rigid part: rotation and translation (the pose of a camera whose map was
    /// corrected by this similarity keeps `R` and `t`; `s` rescales what it sees).
    pub fn rigid(&self) -> Pose<To, From> {
        Pose::from_parts(self.rotation, self.translation)
    }

    /// The inverse, `p_from = s⁻¹ Rᵀ (p_to − t)`.
    pub fn inverse(&self) -> Sim3<From, To> {
        let r = self.rotation.inverse();
        Sim3::new(1.0 / self.scale, r, -(r * self.translation) / self.scale)
    }

    /// Maps a point.
    pub fn transform_point(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rotation * p.coords * self.scale + self.translation)
    }

    /// Maps a direction (rotation only).
    pub fn transform_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * v
    }

    /// Whether every number is finite and the scale positive.
    pub fn is_valid(&self) -> bool {
        self.scale.is_finite()
            && self.scale > 0.0
            && self.translation.iter().all(|v| v.is_finite())
            && self.rotation.matrix().iter().all(|v| v.is_finite())
    }

    /// `(log R, t, ln s)`: the coordinates the pose graph measures a similarity's error in
    /// (zero exactly at the identity; not the group's logarithm, whose translation part is
    /// coupled with the rotation and scale: near the identity the two agree to first order).
    pub fn tangent(&self) -> Sim3Tangent {
        let w = so3_log(&self.rotation);
        let t = self.translation;
        Sim3Tangent::from_column_slice(&[w.x, w.y, w.z, t.x, t.y, t.z, self.scale.ln()])
    }

    /// `self · (e^σ, exp ω, t)`: a step `(ω, t, σ)` in the frame `From`, the retraction
    /// the pose graph's updates are taken through.
    pub fn retract(&self, step: &Sim3Tangent) -> Self {
        let delta = Sim3::<From, From>::new(
            step[6].exp(),
            so3_exp(&Vector3::new(step[0], step[1], step[2])),
            Vector3::new(step[3], step[4], step[5]),
        );
        *self * delta
    }
}

impl<A, B, C> Mul<Sim3<B, C>> for Sim3<A, B> {
    type Output = Sim3<A, C>;
    /// `(s₁, R₁, t₁)(s₂, R₂, t₂) = (s₁ s₂, R₁ R₂, s₁ R₁ t₂ + t₁)`.
    fn mul(self, rhs: Sim3<B, C>) -> Sim3<A, C> {
        Sim3::new(
            self.scale * rhs.scale,
            self.rotation * rhs.rotation,
            self.rotation * rhs.translation * self.scale + self.translation,
        )
    }
}

/// Umeyama's least-squares similarity mapping `source[i]` onto `target[i]` (the scale fixed at
/// 1 unless `with_scale`); `None` when there are no points, a coordinate is not finite, or the
/// spread leaves it undetermined. Without spread in `source` the scale is kept at 1.
pub fn umeyama<To, From>(
    source: &[Point3<f64>],
    target: &[Point3<f64>],
    with_scale: bool,
) -> Option<Sim3<To, From>> {
    let n = source.len();
    if n == 0 || n != target.len() {
        return None;
    }
    if !source
        .iter()
        .chain(target)
        .all(|p| p.coords.iter().all(|v| v.is_finite()))
    {
        return None;
    }
    let mean = |ps: &[Point3<f64>]| ps.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n as f64;
    let (mu_x, mu_y) = (mean(source), mean(target));
    // Σxy = 1/n Σ (yᵢ − μy)(xᵢ − μx)ᵀ and σx² = 1/n Σ |xᵢ − μx|² (eqs. 36, 38).
    let mut sigma = Matrix3::zeros();
    let mut var_x = 0.0;
    for (x, y) in source.iter().zip(target) {
        let (dx, dy) = (x.coords - mu_x, y.coords - mu_y);
        sigma += dy * dx.transpose();
        var_x += dx.norm_squared();
    }
    sigma /= n as f64;
    var_x /= n as f64;
    let svd = sigma.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return None;
    };
    // S = diag(1, 1, −1) when det(U)det(V) < 0, so that R is a rotation (eq. 39/43).
    let d = if (u.determinant() * vt.determinant()) < 0.0 {
        -1.0
    } else {
        1.0
    };
    let s_mat = Vector3::new(1.0, 1.0, d);
    let rotation = Rotation3::from_matrix_unchecked(u * Matrix3::from_diagonal(&s_mat) * vt);
    let scale = if with_scale && var_x > 1e-300 {
        // c = tr(D S) / σx² (eq. 42).
        svd.singular_values.component_mul(&s_mat).sum() / var_x
    } else {
        1.0
    };
    let translation = mu_y - rotation * mu_x * scale;
    let s = Sim3::new(scale, rotation, translation);
    s.is_valid().then_some(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::{Camera, World};
    use proptest::prelude::*;

    type WorldFromCameraSim = Sim3<World, Camera>;

    fn sim(axis: [f64; 3], t: [f64; 3], scale: f64) -> WorldFromCameraSim {
        Sim3::new(scale, Rotation3::new(Vector3::from(axis)), Vector3::from(t))
    }

    proptest! {
        #[test]
        fn composition_inverse_and_retraction_agree(
            axis in prop::array::uniform3(-2.0f64..2.0),
            t in prop::array::uniform3(-5.0f64..5.0),
            scale in 0.1f64..10.0,
            p in prop::array::uniform3(-10.0f64..10.0),
            step in prop::array::uniform3(-0.3f64..0.3),
        ) {
            let s = sim(axis, t, scale);
            let p = Point3::from(p);
            let back = s.inverse().transform_point(&s.transform_point(&p));
            prop_assert!((back - p).norm() < 1e-9 * (1.0 + p.coords.norm()));
            let identity = s.inverse() * s;
            prop_assert!(identity.tangent().norm() < 1e-9);
            // A retraction by a step and then by its negative returns (rotation-only steps
            // commute with themselves).
            let mut v = Sim3Tangent::zeros();
            v[0] = step[0]; v[1] = step[1]; v[2] = step[2]; v[6] = step[0];
            let mut minus = -v;
            minus[6] = -step[0];
            let round = s.retract(&v).retract(&minus);
            prop_assert!((round.inverse() * s).tangent().norm() < 1e-9);
            // The tangent of the retraction of the identity is the step.
            let id = WorldFromCameraSim::identity();
            prop_assert!((id.retract(&v).tangent() - v).norm() < 1e-9);
        }

        #[test]
        fn umeyama_recovers_a_similarity(
            axis in prop::array::uniform3(-2.0f64..2.0),
            t in prop::array::uniform3(-5.0f64..5.0),
            scale in 0.1f64..10.0,
            pts in prop::collection::vec(prop::array::uniform3(-10.0f64..10.0), 4..30),
        ) {
            let truth = sim(axis, t, scale);
            let source: Vec<Point3<f64>> = pts.iter().map(|p| Point3::from(*p)).collect();
            let mu = source.iter().map(|p| p.coords).sum::<Vector3<f64>>() / source.len() as f64;
            let spread = source.iter().map(|p| (p.coords - mu).norm()).fold(0.0, f64::max);
            prop_assume!(spread > 1.0);
            let mut m = Matrix3::zeros();
            for p in &source { let d = p.coords - mu; m += d * d.transpose(); }
            let sv = m.symmetric_eigenvalues();
            prop_assume!(sv.iter().all(|&e| e > 1e-2 * sv.max()));
            let target: Vec<_> = source.iter().map(|p| truth.transform_point(p)).collect();
            let est: WorldFromCameraSim = umeyama(&source, &target, true).unwrap();
            prop_assert!((est.scale - scale).abs() < 1e-6 * scale);
            prop_assert!((est.inverse() * truth).tangent().norm() < 1e-6 * (1.0 + scale));
        }
    }

    #[test]
    fn umeyama_refuses_empty_mismatched_and_non_finite_points() {
        let p = [Point3::origin(), Point3::new(1.0, 0.0, 0.0)];
        assert!(umeyama::<World, Camera>(&[], &[], true).is_none());
        assert!(umeyama::<World, Camera>(&p, &p[..1], true).is_none());
        let bad = [Point3::origin(), Point3::new(f64::NAN, 0.0, 0.0)];
        assert!(umeyama::<World, Camera>(&bad, &p, true).is_none());
    }
}
