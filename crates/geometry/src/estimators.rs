//! RANSAC estimators for two-view and absolute pose, and the one-call solvers built on them.

use nalgebra::{Matrix3, Point3, Vector3};
use rand::RngExt;

use crate::error::{check_bearings, check_len, check_points_and_vectors_finite, GeometryError};
use crate::five_point::essential_5pt;
use crate::pnp::p3p;
use crate::pose::{CameraFromCamera, CameraFromWorld};
use crate::ransac::{ransac, Estimator, RansacParams};
use crate::refine::{refine_pose_bearings, RefineParams};
use crate::two_view::{
    decompose_essential, epipolar_residual, essential_8pt, essential_from_pose,
    refine_relative_pose, select_by_cheirality,
};

/// Essential-matrix RANSAC on bearing pairs: 5-point minimal samples, 8-point least-squares
/// refits; residual = the Sampson-normalised epipolar distance in pixels (through `focal`).
#[derive(Debug, Clone, Copy)]
pub struct EssentialEstimator<'a> {
    /// Bearings in the first camera.
    pub f1: &'a [Vector3<f64>],
    /// Bearings in the second camera.
    pub f2: &'a [Vector3<f64>],
    /// Pixels per radian, to express thresholds in pixels.
    pub focal: f64,
}

impl EssentialEstimator<'_> {
    /// Cauchy scale of the refinement, in residual units: ~1 px.
    fn cauchy_scale(&self) -> f64 {
        1.0 / (self.focal * std::f64::consts::SQRT_2)
    }
}

impl Estimator for EssentialEstimator<'_> {
    type Model = Matrix3<f64>;
    const MIN_SAMPLES: usize = 5;

    fn len(&self) -> usize {
        self.f1.len()
    }

    /// The 5-point solver: up to 10 models per sample.
    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Matrix3<f64>>) {
        let a: [Vector3<f64>; 5] = std::array::from_fn(|k| self.f1[sample[k]]);
        let b: [Vector3<f64>; 5] = std::array::from_fn(|k| self.f2[sample[k]]);
        if let Ok(models) = essential_5pt(&a, &b) {
            out.extend(models);
        }
    }

    /// The linear 8-point on the inliers, then a robust nonlinear refinement of (R, t) from
    /// the better of that and the seed: under forward motion the linear fit alone cannot pull
    /// a noisy minimal model into the right basin.
    fn fit_inliers(&self, inliers: &[usize], seed: &Matrix3<f64>) -> Option<Matrix3<f64>> {
        let a: Vec<_> = inliers.iter().map(|&i| self.f1[i]).collect();
        let b: Vec<_> = inliers.iter().map(|&i| self.f2[i]).collect();
        let cost = |e: &Matrix3<f64>| -> f64 {
            a.iter()
                .zip(&b)
                .map(|(p, q)| epipolar_residual(e, p, q).powi(2))
                .sum()
        };
        let linear = essential_8pt(&a, &b).ok();
        let start = match linear {
            Some(l) if cost(&l) < cost(seed) => l,
            _ => *seed,
        };
        let candidates = decompose_essential(&start).ok()?;
        let (pose, in_front) = select_by_cheirality(&candidates, &a, &b, |_| true);
        if in_front < 5 {
            return linear;
        }
        let scale = self.cauchy_scale();
        Some(essential_from_pose(&refine_relative_pose(
            &pose,
            &a,
            &b,
            5,
            Some(scale),
        )))
    }

    fn residual(&self, e: &Matrix3<f64>, i: usize) -> f64 {
        // Sampson-normalised: for pixel noise σ in both images this has a spread of about σ
        // (√2 σ in the sum of both images, halved by the normalisation over two gradients).
        epipolar_residual(e, &self.f1[i], &self.f2[i]).abs() * self.focal * std::f64::consts::SQRT_2
    }
}

/// A relative pose with its support.
#[derive(Debug, Clone)]
pub struct RelativePose {
    /// `second_from_first`, with `|t| = 1`.
    pub second_from_first: CameraFromCamera,
    /// The essential matrix.
    pub essential: Matrix3<f64>,
    /// Inliers of the epipolar constraint that also triangulate in front of both cameras.
    pub inliers: Vec<bool>,
    /// Their number.
    pub num_inliers: usize,
}

/// Relative pose from bearing pairs: essential-matrix RANSAC (threshold in pixels through
/// `focal`), decomposition, and cheirality on the inliers.
pub fn estimate_relative_pose<R: RngExt + ?Sized>(
    f1: &[Vector3<f64>],
    f2: &[Vector3<f64>],
    focal: f64,
    params: &RansacParams,
    rng: &mut R,
) -> Result<RelativePose, GeometryError> {
    check_bearings("estimate_relative_pose", f1, f2, 0)?;
    let est = EssentialEstimator { f1, f2, focal };
    let result = ransac(&est, params, rng)?;
    let candidates = decompose_essential(&result.model)?;
    let (pose, in_front) = select_by_cheirality(&candidates, f1, f2, |i| result.inliers[i]);
    if in_front < 8 {
        return Err(GeometryError::NoSolution(
            "too few points in front of both cameras",
        ));
    }
    // Nonlinear refinement of (R, t) on the inliers: the linear refit minimises an algebraic
    // error, this the (Sampson-normalised) epipolar distance.
    // The inliers of the RANSAC model pin the refinement near it: re-classify under the refined
    // pose and refine again until the inlier set settles.
    // Matches that satisfy the epipolar constraint but triangulate behind a camera are outliers
    // too, and must not pull the refinement.
    let in_front = |pose: &CameraFromCamera, i: usize| matches!(crate::two_view::midpoint_depths(pose, &f1[i], &f2[i]), Some((a, b)) if a > 0.0 && b > 0.0);
    let mut pose = pose;
    let mut inliers: Vec<bool> = (0..f1.len())
        .map(|i| result.inliers[i] && in_front(&pose, i))
        .collect();
    for _ in 0..4 {
        let (a, b): (Vec<_>, Vec<_>) = (0..f1.len())
            .filter(|&i| inliers[i])
            .map(|i| (f1[i], f2[i]))
            .unzip();
        // Cauchy scale: half the threshold, back in residual units.
        let scale = 0.5 * params.threshold / (focal * std::f64::consts::SQRT_2);
        pose = refine_relative_pose(&pose, &a, &b, 10, Some(scale));
        let e = essential_from_pose(&pose);
        let next: Vec<bool> = (0..f1.len())
            .map(|i| est.residual(&e, i) < params.threshold && in_front(&pose, i))
            .collect();
        if next == inliers {
            break;
        }
        inliers = next;
    }

    let num_inliers = inliers.iter().filter(|&&b| b).count();
    // If the rotation alone explains the matches to within the threshold, the translation is
    // not observable: pure rotation or a zero baseline.
    let mut parallax: Vec<f64> = (0..f1.len())
        .filter(|&i| inliers[i])
        .map(|i| crate::triangulate::bearing_angle(&(pose.rotation() * f1[i]), &f2[i]) * focal)
        .collect();
    parallax.sort_by(f64::total_cmp);
    if parallax
        .get(parallax.len() / 2)
        .is_none_or(|&m| m < params.threshold)
    {
        return Err(GeometryError::Degenerate(
            "no parallax beyond the noise: pure rotation or zero baseline",
        ));
    }
    Ok(RelativePose {
        second_from_first: pose,
        essential: essential_from_pose(&pose),
        inliers,
        num_inliers,
    })
}

/// P3P RANSAC on bearings of world points; residual = angle × `focal` (pixels).
#[derive(Debug, Clone, Copy)]
pub struct PnpEstimator<'a> {
    /// Unit bearings in the camera.
    pub bearings: &'a [Vector3<f64>],
    /// The world points.
    pub points: &'a [Point3<f64>],
    /// Pixels per radian.
    pub focal: f64,
}

impl Estimator for PnpEstimator<'_> {
    type Model = CameraFromWorld;
    const MIN_SAMPLES: usize = 3;

    fn len(&self) -> usize {
        self.points.len()
    }

    fn fit_minimal(&self, s: &[usize], out: &mut Vec<CameraFromWorld>) {
        let b = [
            self.bearings[s[0]],
            self.bearings[s[1]],
            self.bearings[s[2]],
        ];
        let p = [self.points[s[0]], self.points[s[1]], self.points[s[2]]];
        if let Ok(solutions) = p3p(&b, &p) {
            out.extend(solutions);
        }
    }

    fn fit_inliers(&self, inliers: &[usize], seed: &CameraFromWorld) -> Option<CameraFromWorld> {
        let b: Vec<_> = inliers.iter().map(|&i| self.bearings[i]).collect();
        let p: Vec<_> = inliers.iter().map(|&i| self.points[i]).collect();
        // Inside RANSAC a refit only needs to land near the optimum: two Gauss–Newton steps.
        let params = RefineParams {
            huber: None,
            max_iterations: 2,
        };
        refine_pose_bearings(&b, &p, self.focal, seed, &params)
            .ok()
            .map(|r| r.pose)
    }

    fn residual(&self, pose: &CameraFromWorld, i: usize) -> f64 {
        let p = pose.transform_point(&self.points[i]).coords;
        let f = &self.bearings[i];
        let c = p.dot(f);
        if c <= 0.0 {
            return f64::INFINITY;
        }
        // tan of the angle ≈ the normalised-plane distance, × focal ≈ pixels.
        p.cross(f).norm() / c * self.focal
    }
}

/// An absolute pose with its support.
#[derive(Debug, Clone)]
pub struct AbsolutePose {
    /// The pose.
    pub camera_from_world: CameraFromWorld,
    /// Inlier flags.
    pub inliers: Vec<bool>,
    /// Their number.
    pub num_inliers: usize,
}

/// P3P RANSAC (bearings must be unit length), then a Huber refinement on the inliers.
pub fn solve_pnp_ransac<R: RngExt + ?Sized>(
    bearings: &[Vector3<f64>],
    points: &[Point3<f64>],
    focal: f64,
    params: &RansacParams,
    rng: &mut R,
) -> Result<AbsolutePose, GeometryError> {
    check_len("solve_pnp_ransac", bearings.len(), points.len())?;
    check_points_and_vectors_finite("solve_pnp_ransac", points, bearings)?;
    let est = PnpEstimator {
        bearings,
        points,
        focal,
    };
    // P3P is stable under noise, and the winner is refined below: no local optimisation.
    let result = ransac(
        &est,
        &RansacParams {
            local_optimisation: false,
            ..*params
        },
        rng,
    )?;
    let idx: Vec<usize> = (0..points.len()).filter(|&i| result.inliers[i]).collect();
    let b: Vec<_> = idx.iter().map(|&i| bearings[i]).collect();
    let p: Vec<_> = idx.iter().map(|&i| points[i]).collect();
    let refine = RefineParams {
        huber: Some(params.threshold),
        max_iterations: 10,
    };
    let pose = refine_pose_bearings(&b, &p, focal, &result.model, &refine)
        .map(|r| r.pose)
        .unwrap_or(result.model);
    let inliers: Vec<bool> = (0..points.len())
        .map(|i| est.residual(&pose, i) < params.threshold)
        .collect();
    let num_inliers = inliers.iter().filter(|&&b| b).count();
    Ok(AbsolutePose {
        camera_from_world: pose,
        inliers,
        num_inliers,
    })
}
