//! Absolute trajectory error: per-pose translation error after alignment (RMSE as `evo_ape`
//! reports it) and the rotation error of the aligned orientations.

use monocle_geometry::WorldFromCamera;
use nalgebra::Point3;

use crate::align::{align, Alignment, Similarity};
use crate::noise::{reference_noise, ReferenceNoise};
use crate::stats::{angle, ErrorStats};
use crate::EvalError;

/// The absolute trajectory error of an estimate against a reference.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryError {
    /// The alignment applied to the estimate.
    pub alignment: Similarity,
    /// Translation errors (reference units).
    pub translation: ErrorStats,
    /// Rotation errors (radians) of the orientations relative to the first pose of each
    /// trajectory, `∠((R_e0ᵀ R_ei)ᵀ (R_r0ᵀ R_ri))`: free of the alignment, whose rotation is
    /// undetermined about a straight path.
    pub rotation: ErrorStats,
    /// Per-pose translation errors.
    pub per_pose: Vec<f64>,
    /// The reference's own white noise, seen through the aligned estimate
    /// ([`reference_noise`]); `None` with fewer than three poses.
    pub reference_noise: Option<ReferenceNoise>,
}

/// ATE of `estimate` against `reference` (same length, pose `i` ↔ pose `i`) after `kind`
/// alignment of the camera centres.
pub fn absolute_trajectory_error(
    estimate: &[WorldFromCamera],
    reference: &[WorldFromCamera],
    kind: Alignment,
) -> Result<TrajectoryError, EvalError> {
    let centres = |ps: &[WorldFromCamera]| -> Vec<Point3<f64>> {
        ps.iter().map(|p| Point3::from(*p.translation())).collect()
    };
    let (e, r) = (centres(estimate), centres(reference));
    let s = align(&e, &r, kind)?;
    let aligned: Vec<Point3<f64>> = e.iter().map(|e| s.apply(e)).collect();
    let per_pose: Vec<f64> = aligned
        .iter()
        .zip(&r)
        .map(|(e, r)| (e - r).norm())
        .collect();
    let (e0, r0) = match (estimate.first(), reference.first()) {
        (Some(e), Some(r)) => (*e.rotation(), *r.rotation()),
        _ => Default::default(),
    };
    let rot: Vec<f64> = estimate
        .iter()
        .zip(reference)
        .map(|(e, r)| {
            angle(&((e0.inverse() * e.rotation()).inverse() * (r0.inverse() * r.rotation())))
        })
        .collect();
    Ok(TrajectoryError {
        alignment: s,
        translation: ErrorStats::of(&per_pose),
        rotation: ErrorStats::of(&rot),
        per_pose,
        reference_noise: reference_noise(&aligned, &r),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use monocle_geometry::Pose;
    use nalgebra::{Rotation3, Vector3};

    fn path() -> Vec<WorldFromCamera> {
        (0..20)
            .map(|i| {
                let t = i as f64;
                Pose::from_parts(
                    Rotation3::new(Vector3::new(0.0, 0.05 * t, 0.0)),
                    Vector3::new(t, 0.1 * t * t, 0.0),
                )
            })
            .collect()
    }

    #[test]
    fn a_scaled_rotated_copy_has_zero_sim3_error_but_not_se3() {
        let gt = path();
        let g: Pose<monocle_geometry::World, monocle_geometry::World> = Pose::from_parts(
            Rotation3::new(Vector3::new(0.3, 0.1, -0.2)),
            Vector3::new(1.0, 2.0, 3.0),
        );
        let est: Vec<WorldFromCamera> = gt
            .iter()
            .map(|p| {
                let q = g * *p;
                Pose::from_parts(*q.rotation(), q.translation() * 0.5)
            })
            .collect();
        let sim = absolute_trajectory_error(&est, &gt, Alignment::Sim3).unwrap();
        assert!(sim.translation.rmse < 1e-9, "{:?}", sim.translation);
        assert!(sim.rotation.max < 1e-9);
        assert!((sim.alignment.scale - 2.0).abs() < 1e-9);
        let se3 = absolute_trajectory_error(&est, &gt, Alignment::Se3).unwrap();
        assert!(se3.translation.rmse > 1.0);
    }

    #[test]
    fn stats_of_known_errors() {
        let s = ErrorStats::of(&[3.0, 4.0]);
        assert_eq!(s.median, 3.5);
        assert!((s.rmse - (12.5f64).sqrt()).abs() < 1e-15);
        assert_eq!(s.max, 4.0);
    }
}
