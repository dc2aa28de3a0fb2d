//! Triangulation of world points from bearings in posed cameras, and the checks that decide
//! whether a triangulated point is worth keeping.

use nalgebra::{Matrix3, Point2, Point3, Vector3};

use crate::error::{check_finite, check_len, check_min, GeometryError};
use crate::pose::CameraFromWorld;
use crate::refine::{bearing_residual, tangent_basis};
use monocle_camera::CameraModel;

/// Linear triangulation from two or more views: the least-squares solution of the stacked DLT
/// rows `[f]× (R X + t) = 0`. With unit bearings, `[f]×ᵀ[f]× = I − f fᵀ`, so the normal
/// equations are `Σ (I − dᵢdᵢᵀ) X = Σ (I − dᵢdᵢᵀ) cᵢ` with `dᵢ` the world ray directions and `cᵢ`
/// the camera centres: the point closest to all rays. Errors for parallel rays (a point at
/// infinity) and for a point behind any camera.
pub fn triangulate_linear(
    poses: &[CameraFromWorld],
    bearings: &[Vector3<f64>],
) -> Result<Point3<f64>, GeometryError> {
    check_len("triangulate_linear", poses.len(), bearings.len())?;
    check_min("triangulate_linear", 2, poses.len())?;
    check_finite("triangulate_linear", bearings.iter().flat_map(|b| b.iter()))?;
    // Relative to the first centre, so that far-away scenes stay well conditioned.
    let origin = poses[0].centre().coords;
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (pose, f) in poses.iter().zip(bearings) {
        let d = pose.rotation().inverse() * f.normalize();
        let p = Matrix3::identity() - d * d.transpose();
        a += p;
        b += p * (pose.centre().coords - origin);
    }
    let n = poses.len() as f64;
    if !(a.determinant() > 1e-18 * n * n * n) {
        return Err(GeometryError::Degenerate(
            "parallel rays: the point is at infinity",
        ));
    }
    let x = a
        .cholesky()
        .ok_or(GeometryError::Degenerate("parallel rays"))?
        .solve(&b);
    let x = Point3::from(x + origin);
    if poses
        .iter()
        .zip(bearings)
        .any(|(pose, f)| pose.transform_point(&x).coords.dot(f) <= 0.0)
    {
        return Err(GeometryError::NoSolution("the rays meet behind a camera"));
    }
    Ok(x)
}

/// Midpoint triangulation from two views: the point halfway between the closest points of the
/// two rays. Errors for parallel rays and for points behind either camera.
pub fn triangulate_midpoint(
    pose1: &CameraFromWorld,
    f1: &Vector3<f64>,
    pose2: &CameraFromWorld,
    f2: &Vector3<f64>,
) -> Result<Point3<f64>, GeometryError> {
    check_finite("triangulate_midpoint", f1.iter().chain(f2.iter()))?;
    let (c1, c2) = (pose1.centre(), pose2.centre());
    let d1 = pose1.rotation().inverse() * f1.normalize();
    let d2 = pose2.rotation().inverse() * f2.normalize();
    // λ₁ d₁ − λ₂ d₂ = c₂ − c₁ in least squares.
    let b = c2 - c1;
    let (a11, a12, a22) = (d1.dot(&d1), -d1.dot(&d2), d2.dot(&d2));
    let det = a11 * a22 - a12 * a12;
    if det <= 1e-14 {
        return Err(GeometryError::Degenerate("parallel rays"));
    }
    let (r1, r2) = (d1.dot(&b), -d2.dot(&b));
    let l1 = (a22 * r1 - a12 * r2) / det;
    let l2 = (a11 * r2 - a12 * r1) / det;
    if l1 <= 0.0 || l2 <= 0.0 {
        return Err(GeometryError::NoSolution("the rays meet behind a camera"));
    }
    Ok(Point3::from(
        ((c1 + d1 * l1).coords + (c2 + d2 * l2).coords) * 0.5,
    ))
}

/// Gauss–Newton refinement of a point against its bearings (angular residuals), a few steps.
pub fn refine_point(
    poses: &[CameraFromWorld],
    bearings: &[Vector3<f64>],
    initial: &Point3<f64>,
    iterations: usize,
) -> Point3<f64> {
    let units: Vec<Vector3<f64>> = bearings.iter().map(|b| b.normalize()).collect();
    let bases: Vec<_> = units.iter().map(tangent_basis).collect();
    let cost = |x: &Point3<f64>| -> Option<f64> {
        let mut c = 0.0;
        for (k, pose) in poses.iter().enumerate() {
            c += bearing_residual(&units[k], &bases[k], &pose.transform_point(x).coords, 1.0)?
                .0
                .norm_squared();
        }
        Some(c)
    };
    let mut x = *initial;
    let Some(mut best) = cost(&x) else { return x };
    for _ in 0..iterations {
        let mut h = Matrix3::zeros();
        let mut g = Vector3::zeros();
        for (k, pose) in poses.iter().enumerate() {
            let p = pose.transform_point(&x).coords;
            let Some((r, jp)) = bearing_residual(&units[k], &bases[k], &p, 1.0) else {
                return x;
            };
            let j = jp * pose.rotation().matrix();
            h += j.transpose() * j;
            g += j.transpose() * r;
        }
        let Some(step) = h.cholesky().map(|c| c.solve(&(-g))) else {
            break;
        };
        let candidate = x + step;
        match cost(&candidate) {
            Some(c) if c < best => {
                best = c;
                x = candidate;
            }
            _ => break,
        }
        if step.norm() <= 1e-14 * (1.0 + x.coords.norm()) {
            break;
        }
    }
    x
}

/// The angle (rad) at `x` between the rays from two camera centres: the parallax.
pub fn parallax_angle(centre1: &Point3<f64>, centre2: &Point3<f64>, x: &Point3<f64>) -> f64 {
    bearing_angle(&(centre1 - x), &(centre2 - x))
}

/// The angle (rad) between two directions, `atan2(|a × b|, a · b)`: accurate near 0 and π,
/// where `acos` of the dot product loses half the digits.
pub fn bearing_angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// Depth of a world point along a camera's optical axis (negative behind it).
pub fn depth(pose: &CameraFromWorld, x: &Point3<f64>) -> f64 {
    pose.transform_point(x).z
}

/// Reprojection error (pixels) of a world point against its observed pixel; `None` outside
/// the camera's domain (e.g. behind it).
pub fn reprojection_error<P: CameraModel + ?Sized>(
    projector: &P,
    pose: &CameraFromWorld,
    x: &Point3<f64>,
    pixel: &Point2<f64>,
) -> Option<f64> {
    projector
        .project_with_jacobian(&pose.transform_point(x))
        .map(|(p, _)| (p - pixel).norm())
}

/// Angle (rad) between a bearing and the direction to a world point from the camera.
pub fn angular_error(pose: &CameraFromWorld, x: &Point3<f64>, f: &Vector3<f64>) -> f64 {
    bearing_angle(&pose.transform_point(x).coords, f)
}
