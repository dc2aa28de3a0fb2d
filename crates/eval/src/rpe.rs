//! Relative pose error: the error of the motion between two poses, free of global drift.
//! Per frame pair at a fixed frame offset, and over distance segments as the KITTI devkit
//! computes it (segments of 100..800 m from every 10th frame; translation error in % of the
//! segment length, rotation error in degrees per 100 m).

use monocle_geometry::WorldFromCamera;

use crate::stats::{angle, ErrorStats};
use crate::EvalError;

/// The error of the motion from pose `i` to pose `j`: `(Δ_ref⁻¹ Δ_est)` with `Δ = P_i⁻¹ P_j`.
/// Returns (translation error, rotation error in radians).
fn motion_error(
    est: &[WorldFromCamera],
    reference: &[WorldFromCamera],
    i: usize,
    j: usize,
    scale: f64,
) -> (f64, f64) {
    let de = est[i].inverse() * est[j];
    let de = WorldFromCamera::from_parts(*de.rotation(), de.translation() * scale);
    let dr = reference[i].inverse() * reference[j];
    let e = dr
        .inverse()
        .cast::<monocle_geometry::Camera, monocle_geometry::Camera>()
        * de.cast::<monocle_geometry::Camera, monocle_geometry::Camera>();
    (e.translation().norm(), angle(e.rotation()))
}

fn check(est: &[WorldFromCamera], reference: &[WorldFromCamera]) -> Result<(), EvalError> {
    if est.len() != reference.len() {
        return Err(EvalError::LengthMismatch {
            estimate: est.len(),
            reference: reference.len(),
        });
    }
    Ok(())
}

/// Relative pose error over pairs `delta` frames apart, the estimate's translations scaled by
/// `scale` (1 for metric estimates; the Sim(3) alignment's scale for monocular ones).
#[derive(Debug, Clone, PartialEq)]
pub struct RelativeError {
    /// Frame offset of the pairs.
    pub delta: usize,
    /// Translation errors (reference units).
    pub translation: ErrorStats,
    /// Rotation errors (radians).
    pub rotation: ErrorStats,
}

/// RPE over all pairs `(i, i + delta)`.
pub fn relative_pose_error(
    est: &[WorldFromCamera],
    reference: &[WorldFromCamera],
    delta: usize,
    scale: f64,
) -> Result<RelativeError, EvalError> {
    check(est, reference)?;
    let delta = delta.max(1);
    let (mut t, mut r) = (Vec::new(), Vec::new());
    for i in 0..est.len().saturating_sub(delta) {
        let (et, er) = motion_error(est, reference, i, i + delta, scale);
        t.push(et);
        r.push(er);
    }
    Ok(RelativeError {
        delta,
        translation: ErrorStats::of(&t),
        rotation: ErrorStats::of(&r),
    })
}

/// KITTI devkit segment errors for one segment length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentError {
    /// Segment length (reference units, metres on KITTI).
    pub length: f64,
    /// Segments evaluated.
    pub count: usize,
    /// Mean translation error, % of the length.
    pub translation_percent: f64,
    /// Mean rotation error, degrees per 100 units.
    pub rotation_deg_per_100: f64,
}

/// The KITTI odometry devkit's errors: from every `step`-th frame, the first frame at least
/// `length` further along the reference path closes a segment; its motion error is divided by
/// the length. `lengths` is 100, 200, …, 800 on KITTI. Lengths with no segment are omitted.
pub fn segment_errors(
    est: &[WorldFromCamera],
    reference: &[WorldFromCamera],
    lengths: &[f64],
    step: usize,
    scale: f64,
) -> Result<Vec<SegmentError>, EvalError> {
    check(est, reference)?;
    let mut dist = vec![0.0; reference.len()];
    for i in 1..reference.len() {
        dist[i] =
            dist[i - 1] + (reference[i].translation() - reference[i - 1].translation()).norm();
    }
    let mut out = Vec::new();
    for &length in lengths {
        let (mut t, mut r, mut n) = (0.0, 0.0, 0);
        for first in (0..reference.len()).step_by(step.max(1)) {
            let Some(last) = (first..reference.len()).find(|&j| dist[j] > dist[first] + length)
            else {
                continue;
            };
            let (et, er) = motion_error(est, reference, first, last, scale);
            t += et / length;
            r += er / length;
            n += 1;
        }
        if n > 0 {
            out.push(SegmentError {
                length,
                count: n,
                translation_percent: 100.0 * t / n as f64,
                rotation_deg_per_100: (r / n as f64).to_degrees() * 100.0,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn straight(n: usize, step: f64) -> Vec<WorldFromCamera> {
        (0..n)
            .map(|i| {
                WorldFromCamera::from_parts(
                    nalgebra::Rotation3::identity(),
                    Vector3::new(0.0, 0.0, step * i as f64),
                )
            })
            .collect()
    }

    #[test]
    fn a_perfect_estimate_has_no_relative_error() {
        let gt = straight(50, 1.0);
        let r = relative_pose_error(&gt, &gt, 1, 1.0).unwrap();
        assert_eq!(r.translation.max, 0.0);
        assert!(segment_errors(&gt, &gt, &[10.0], 1, 1.0).unwrap()[0].translation_percent < 1e-12);
    }

    /// A hand computation: the estimate moves 1.1 m per frame where the truth moves 1 m. Every
    /// 10 m segment (11 frames, as the devkit closes it at the first frame beyond 10 m) has a
    /// motion error of 1.1 m over 10 m: 11 %, and no rotation error.
    #[test]
    fn segment_errors_match_a_hand_computation() {
        let gt = straight(41, 1.0);
        let est = straight(41, 1.1);
        let s = segment_errors(&est, &gt, &[10.0, 20.0], 10, 1.0).unwrap();
        assert_eq!(s.len(), 2);
        // From frames 0, 10, 20, 30: segments of 10 m end at frames 11, 21, 31 (30 has none).
        assert_eq!(s[0].count, 3);
        assert!((s[0].translation_percent - 11.0).abs() < 1e-9, "{s:?}");
        assert_eq!(s[0].rotation_deg_per_100, 0.0);
        // 20 m: frames 0 → 21 and 10 → 31, error 2.1 m over 20 m.
        assert_eq!(s[1].count, 2);
        assert!((s[1].translation_percent - 10.5).abs() < 1e-9, "{s:?}");
        // The RPE over one frame is 0.1 m everywhere; scaled by 1/1.1 it vanishes.
        let r = relative_pose_error(&est, &gt, 1, 1.0).unwrap();
        assert!((r.translation.rmse - 0.1).abs() < 1e-12);
        let r = relative_pose_error(&est, &gt, 1, 1.0 / 1.1).unwrap();
        assert!(r.translation.max < 1e-12);
    }

    #[test]
    fn lengths_beyond_the_path_are_omitted_and_mismatches_are_errors() {
        let gt = straight(5, 1.0);
        assert!(segment_errors(&gt, &gt, &[100.0], 1, 1.0)
            .unwrap()
            .is_empty());
        assert!(relative_pose_error(&gt, &gt[..3], 1, 1.0).is_err());
    }
}
