//! Rigid transforms typed by direction.
//!
//! `Pose<To, From>` maps a point expressed in frame `From` into frame `To`:
//! `p_to = R p_from + t`. Composition type-checks the frames:
//! `Pose<A, B> * Pose<B, C> = Pose<A, C>`, and `inverse` swaps them.

use std::fmt;
use std::marker::PhantomData;
use std::ops::Mul;

use nalgebra::{IsometryMatrix3, Matrix3, Matrix3x4, Point3, Rotation3, Translation3, Vector3};

/// Marker for the world frame (by convention, the frame of the first camera).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum World {}

/// Marker for a camera frame: x right, y down, z along the optical axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Camera {}

/// A rigid transform mapping coordinates in frame `From` to coordinates in frame `To`.
pub struct Pose<To, From> {
    iso: IsometryMatrix3<f64>,
    frames: PhantomData<fn(From) -> To>,
}

/// Camera-to-world: its translation is the camera centre in the world. Trajectory files store this.
pub type WorldFromCamera = Pose<World, Camera>;
/// World-to-camera: the extrinsics `[R | t]` that project world points, `p_c = R p_w + t`.
pub type CameraFromWorld = Pose<Camera, World>;
/// Between two cameras; by the crate's convention `second_from_first`.
pub type CameraFromCamera = Pose<Camera, Camera>;

impl<To, From> Clone for Pose<To, From> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<To, From> Copy for Pose<To, From> {}

impl<To, From> PartialEq for Pose<To, From> {
    fn eq(&self, other: &Self) -> bool {
        self.iso == other.iso
    }
}

impl<To, From> fmt::Debug for Pose<To, From> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = std::any::type_name::<Self>();
        let short = name.rsplit("::").next().unwrap_or(name);
        f.debug_struct(short)
            .field("rotation", self.iso.rotation.matrix())
            .field("translation", &self.iso.translation.vector)
            .finish()
    }
}

impl<To, From> Default for Pose<To, From> {
    fn default() -> Self {
        Self::identity()
    }
}

impl<To, From> Pose<To, From> {
    /// The identity transform.
    pub fn identity() -> Self {
        Self::from_isometry(IsometryMatrix3::identity())
    }

    /// Wraps an isometry that maps `From` coordinates into `To` coordinates.
    pub fn from_isometry(iso: IsometryMatrix3<f64>) -> Self {
        Self {
            iso,
            frames: PhantomData,
        }
    }

    /// Builds `p_to = rotation * p_from + translation`.
    pub fn from_parts(rotation: Rotation3<f64>, translation: Vector3<f64>) -> Self {
        Self::from_isometry(IsometryMatrix3::from_parts(
            Translation3::from(translation),
            rotation,
        ))
    }

    /// The same pose with its rotation made orthonormal again. Each composition rounds, and
    /// the rounding compounds where poses are built from poses (a constant-velocity
    /// extrapolation over many frames grows it by a factor of about 2.4 per frame).
    pub fn renormalised(self) -> Self {
        let mut iso = self.iso;
        iso.rotation.renormalize();
        Self::from_isometry(iso)
    }

    /// The underlying isometry.
    pub fn isometry(&self) -> &IsometryMatrix3<f64> {
        &self.iso
    }

    /// The rotation part `R`.
    pub fn rotation(&self) -> &Rotation3<f64> {
        &self.iso.rotation
    }

    /// The translation part `t`: the origin of `From` expressed in `To`.
    pub fn translation(&self) -> &Vector3<f64> {
        &self.iso.translation.vector
    }

    /// The inverse transform, mapping `To` into `From`.
    pub fn inverse(&self) -> Pose<From, To> {
        Pose::from_isometry(self.iso.inverse())
    }

    /// Maps a point from `From` coordinates into `To` coordinates.
    pub fn transform_point(&self, p: &Point3<f64>) -> Point3<f64> {
        self.iso.transform_point(p)
    }

    /// Rotates a direction (no translation).
    pub fn transform_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.iso.rotation * v
    }

    /// The row-major 3x4 matrix `[R | t]`.
    pub fn to_matrix3x4(&self) -> Matrix3x4<f64> {
        let mut m = Matrix3x4::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(self.iso.rotation.matrix());
        m.fixed_view_mut::<3, 1>(0, 3)
            .copy_from(&self.iso.translation.vector);
        m
    }

    /// Builds a pose from `[R | t]`. The 3x3 block must be a rotation to within `tolerance`
    /// (max abs entry of `RᵀR − I`, and `det R > 0`); if it is not exactly orthonormal
    /// (beyond 1e-12) it is replaced by the nearest rotation (SVD projection).
    pub fn from_matrix3x4(m: &Matrix3x4<f64>, tolerance: f64) -> Result<Self, NotARotation> {
        if m.iter().any(|v| !v.is_finite()) {
            return Err(NotARotation {
                deviation: f64::NAN,
            });
        }
        let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        let rotation = rotation_from_matrix(&r, tolerance)?;
        let t: Vector3<f64> = m.fixed_view::<3, 1>(0, 3).into_owned();
        Ok(Self::from_parts(rotation, t))
    }

    /// Same frames, for a transform whose direction is documented elsewhere; use sparingly.
    pub fn cast<To2, From2>(self) -> Pose<To2, From2> {
        Pose::from_isometry(self.iso)
    }
}

impl WorldFromCamera {
    /// The camera centre in world coordinates.
    pub fn centre(&self) -> Point3<f64> {
        Point3::from(self.iso.translation.vector)
    }

    /// The pose after `self` if the camera moves again as it moved from `previous` to
    /// `self` (`self · previous⁻¹ · self`, in the camera's frame), renormalised: extrapolating
    /// from extrapolations (frames through a loss of tracking) would otherwise grow the
    /// rounding until the rotation is no rotation.
    pub fn extrapolated_from(&self, previous: &WorldFromCamera) -> WorldFromCamera {
        (*self * (previous.inverse() * *self)).renormalised()
    }
}

impl CameraFromWorld {
    /// The camera centre in world coordinates, `−Rᵀ t`.
    pub fn centre(&self) -> Point3<f64> {
        Point3::from(-(self.iso.rotation.inverse() * self.iso.translation.vector))
    }
}

/// A 3x3 block that is not a rotation matrix.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("not a rotation matrix (max |RᵀR − I| = {deviation:e}, or det ≤ 0, or not finite)")]
pub struct NotARotation {
    /// Max abs entry of `RᵀR − I`.
    pub deviation: f64,
}

/// Checks that `r` is a rotation to within `tolerance`, and projects it onto SO(3) when it
/// is not orthonormal to 1e-12 (so exactly orthonormal input passes through bit for bit).
pub fn rotation_from_matrix(
    r: &Matrix3<f64>,
    tolerance: f64,
) -> Result<Rotation3<f64>, NotARotation> {
    if r.iter().any(|v| !v.is_finite()) {
        return Err(NotARotation {
            deviation: f64::NAN,
        });
    }
    let deviation = (r.transpose() * r - Matrix3::identity()).abs().max();
    if deviation > tolerance || r.determinant() <= 0.0 {
        return Err(NotARotation { deviation });
    }
    if deviation <= 1e-12 {
        return Ok(Rotation3::from_matrix_unchecked(*r));
    }
    let svd = r.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(NotARotation { deviation });
    };
    Ok(Rotation3::from_matrix_unchecked(u * v_t))
}

impl<A, B, C> Mul<Pose<B, C>> for Pose<A, B> {
    type Output = Pose<A, C>;
    fn mul(self, rhs: Pose<B, C>) -> Pose<A, C> {
        Pose::from_isometry(self.iso * rhs.iso)
    }
}

impl<A, B, C> Mul<&Pose<B, C>> for &Pose<A, B> {
    type Output = Pose<A, C>;
    fn mul(self, rhs: &Pose<B, C>) -> Pose<A, C> {
        Pose::from_isometry(self.iso * rhs.iso)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn inverse_maps_back_and_centres_agree() {
        let rot = Rotation3::from_euler_angles(0.1, -0.2, 0.3);
        let wc = WorldFromCamera::from_parts(rot, Vector3::new(1.0, 2.0, 3.0));
        let cw: CameraFromWorld = wc.inverse();
        let p = Point3::new(0.5, -0.25, 4.0);
        assert_relative_eq!(
            cw.transform_point(&wc.transform_point(&p)),
            p,
            epsilon = 1e-12
        );
        assert_relative_eq!(cw.centre(), wc.centre(), epsilon = 1e-12);
        let id = wc * cw;
        assert_relative_eq!(id.translation().norm(), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn matrix_roundtrip_is_exact_and_rejects_non_rotations() {
        let rot = Rotation3::from_euler_angles(0.4, 0.2, -1.0);
        let p = CameraFromWorld::from_parts(rot, Vector3::new(-1.0, 0.5, 2.0));
        let m = p.to_matrix3x4();
        let back = CameraFromWorld::from_matrix3x4(&m, 1e-6).unwrap();
        assert_relative_eq!(back.to_matrix3x4(), m, epsilon = 1e-15);
        let mut bad = m;
        bad[(0, 0)] = 3.0;
        assert!(CameraFromWorld::from_matrix3x4(&bad, 1e-6).is_err());
        bad[(0, 0)] = f64::NAN;
        assert!(CameraFromWorld::from_matrix3x4(&bad, 1e-6).is_err());
        let mut mirror = m;
        mirror.fixed_view_mut::<3, 1>(0, 0).neg_mut();
        assert!(CameraFromWorld::from_matrix3x4(&mirror, 1e-6).is_err());
    }

    #[test]
    fn nearly_orthonormal_input_is_projected() {
        let rot = Rotation3::from_euler_angles(0.4, 0.2, -1.0);
        let mut m = *rot.matrix();
        m[(0, 1)] += 1e-7;
        let r = rotation_from_matrix(&m, 1e-5).unwrap();
        let dev = (r.matrix().transpose() * r.matrix() - Matrix3::identity())
            .abs()
            .max();
        assert!(dev < 1e-14);
    }

    /// Hundreds of frames extrapolated from extrapolations (a long blackout) keep a rotation:
    /// without renormalising, the rounding grows about 2.4 times a frame, and after forty
    /// frames the "rotation" had axes of 0.1 to 0.6.
    #[test]
    fn extrapolating_many_frames_keeps_a_rotation() {
        let turn = Rotation3::from_euler_angles(0.01, 0.03, -0.02);
        let mut poses = vec![
            WorldFromCamera::identity(),
            Pose::from_parts(turn, Vector3::new(0.1, 0.0, 0.5)),
        ];
        for i in 2..500 {
            poses.push(poses[i - 1].extrapolated_from(&poses[i - 2]));
        }
        let r = poses[499].rotation().matrix();
        let error = (r.transpose() * r - nalgebra::Matrix3::identity()).norm();
        assert!(error < 1e-12, "{error}");
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        // The motion is the first step's, again and again.
        let step = poses[1].inverse() * poses[2];
        assert_relative_eq!(step.translation(), poses[1].translation(), epsilon = 1e-12);
    }
}
