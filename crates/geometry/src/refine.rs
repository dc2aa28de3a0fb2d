//! Nonlinear pose refinement: Levenberg–Marquardt on SE(3) minimising reprojection error,
//! robustified with a Huber loss (iteratively reweighted).
//!
//! The pose is `CameraFromWorld`, perturbed on the left: `T ← exp(δ^) T`, `δ = (ω, v)`, so for
//! a camera-frame point `p`, `∂p/∂δ = [−[p]× | I]` (Barfoot, eq. 7.185).

use nalgebra::{Matrix2x3, Matrix3, Matrix6, Point2, Point3, SMatrix, Vector2, Vector3, Vector6};

use crate::error::{
    check_finite, check_len, check_min, check_points_and_vectors_finite, GeometryError,
};
use crate::lie::{se3_exp, skew};
use crate::pose::CameraFromWorld;
use monocle_camera::CameraModel;

/// Settings of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineParams {
    /// Huber threshold in pixels; `None` for plain least squares.
    pub huber: Option<f64>,
    /// Iteration cap.
    pub max_iterations: usize,
}

impl Default for RefineParams {
    fn default() -> Self {
        Self {
            huber: Some(1.0),
            max_iterations: 10,
        }
    }
}

/// The outcome of a refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refined {
    /// The refined pose.
    pub pose: CameraFromWorld,
    /// Robust cost before (sum over points, pixels²).
    pub initial_cost: f64,
    /// Robust cost after.
    pub final_cost: f64,
    /// Iterations run.
    pub iterations: usize,
}

/// Huber cost and IRLS weight of a squared residual.
fn huber(s: f64, k: Option<f64>) -> (f64, f64) {
    match k {
        Some(k) if s > k * k => {
            let r = s.sqrt();
            (2.0 * k * r - k * k, k / r)
        }
        _ => (s, 1.0),
    }
}

/// Cost charged for a point that leaves the model's domain (e.g. goes behind the camera).
fn domain_penalty(k: Option<f64>) -> f64 {
    let k = k.unwrap_or(10.0);
    huber((100.0 * k).powi(2), Some(k)).0
}

/// The LM core: `residual(i, p_cam)` returns the 2-vector residual of point `i` in pixels and
/// its Jacobian with respect to the camera-frame point.
fn levenberg_marquardt(
    points: &[Point3<f64>],
    initial: &CameraFromWorld,
    params: &RefineParams,
    residual: impl Fn(usize, &Point3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)>,
) -> Refined {
    let cost_of = |pose: &CameraFromWorld| -> f64 {
        points
            .iter()
            .enumerate()
            .map(|(i, x)| match residual(i, &pose.transform_point(x)) {
                Some((r, _)) => huber(r.norm_squared(), params.huber).0,
                None => domain_penalty(params.huber),
            })
            .sum()
    };
    let mut pose = *initial;
    let initial_cost = cost_of(&pose);
    let mut cost = initial_cost;
    let mut lambda = 1e-4;
    let mut iterations = 0;
    while iterations < params.max_iterations {
        iterations += 1;
        let mut h = Matrix6::zeros();
        let mut g = Vector6::zeros();
        for (i, x) in points.iter().enumerate() {
            let p = pose.transform_point(x);
            let Some((r, jp)) = residual(i, &p) else {
                continue;
            };
            let (_, w) = huber(r.norm_squared(), params.huber);
            let mut dp = SMatrix::<f64, 3, 6>::zeros();
            dp.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(-skew(&p.coords)));
            dp.fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&Matrix3::identity());
            let j = jp * dp;
            h += j.transpose() * j * w;
            g += j.transpose() * r * w;
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut damped = h;
            for k in 0..6 {
                damped[(k, k)] += lambda * h[(k, k)].max(1e-9);
            }
            let Some(delta) = damped.cholesky().map(|c| c.solve(&(-g))) else {
                lambda *= 10.0;
                continue;
            };
            let (dr, dt) = se3_exp(&delta);
            let candidate =
                CameraFromWorld::from_parts(dr * pose.rotation(), dr * pose.translation() + dt);
            let c = cost_of(&candidate);
            if c < cost {
                // Converged when the step or the relative decrease is negligible.
                let negligible = delta.norm() < 1e-12 || cost - c <= 1e-10 * cost;
                pose = candidate;
                cost = c;
                lambda = (lambda * 0.1).max(1e-12);
                improved = !negligible;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Refined {
        pose,
        initial_cost,
        final_cost: cost,
        iterations,
    }
}

/// Refines a pose by minimising the reprojection error of world points against their pixels
/// through any camera model.
pub fn refine_pose<P: CameraModel + ?Sized>(
    projector: &P,
    points: &[Point3<f64>],
    pixels: &[Point2<f64>],
    initial: &CameraFromWorld,
    params: &RefineParams,
) -> Result<Refined, GeometryError> {
    check_len("refine_pose", points.len(), pixels.len())?;
    check_min("refine_pose", 3, points.len())?;
    check_finite(
        "refine_pose",
        points
            .iter()
            .flat_map(|p| p.coords.iter())
            .chain(pixels.iter().flat_map(|p| p.coords.iter())),
    )?;
    Ok(levenberg_marquardt(points, initial, params, |i, p| {
        projector
            .project_with_jacobian(p)
            .map(|(px, j)| (px - pixels[i], j))
    }))
}

/// An orthonormal basis (as rows) of the plane perpendicular to a unit vector.
pub(crate) fn tangent_basis(f: &Vector3<f64>) -> SMatrix<f64, 2, 3> {
    let a = if f.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let b1 = f.cross(&a).normalize();
    let b2 = f.cross(&b1);
    SMatrix::<f64, 2, 3>::from_rows(&[b1.transpose(), b2.transpose()])
}

/// The tangent-plane residual (× `focal`, so roughly pixels) of a camera-frame point against a
/// unit bearing, and its Jacobian; `None` when the point is in the opposite hemisphere.
pub(crate) fn bearing_residual(
    f: &Vector3<f64>,
    basis: &SMatrix<f64, 2, 3>,
    p: &Vector3<f64>,
    focal: f64,
) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
    let n = p.norm();
    if !(n > 0.0) {
        return None;
    }
    let u = p / n;
    if u.dot(f) <= 0.0 {
        return None;
    }
    let r = basis * u * focal;
    let du = (Matrix3::identity() - u * u.transpose()) / n;
    Some((r, basis * du * focal))
}

/// Refines a pose against unit bearings (any camera, including beyond 90° off axis), with an
/// angular residual scaled by `focal` so that thresholds stay in pixels.
pub fn refine_pose_bearings(
    bearings: &[Vector3<f64>],
    points: &[Point3<f64>],
    focal: f64,
    initial: &CameraFromWorld,
    params: &RefineParams,
) -> Result<Refined, GeometryError> {
    check_len("refine_pose_bearings", points.len(), bearings.len())?;
    check_min("refine_pose_bearings", 3, points.len())?;
    check_points_and_vectors_finite("refine_pose_bearings", points, bearings)?;
    let units: Vec<Vector3<f64>> = bearings.iter().map(|b| b.normalize()).collect();
    let bases: Vec<_> = units.iter().map(tangent_basis).collect();
    Ok(levenberg_marquardt(points, initial, params, |i, p| {
        bearing_residual(&units[i], &bases[i], &p.coords, focal)
    }))
}
