//! Triangulation with the sanity checks every new point must pass: in front of every view,
//! not too deep, reprojecting within a threshold.

use monocle_camera::Camera;
use monocle_geometry::triangulate::{refine_point, reprojection_error, triangulate_linear};
use monocle_geometry::CameraFromWorld;
use nalgebra::{Point2, Point3, Vector3};

/// Gauss–Newton iterations that refine the linear triangulation on the bearings: the linear
/// (DLT) point is within a fraction of a pixel of the optimum, and three steps converge.
const REFINE_ITERATIONS: usize = 3;

/// What a triangulated point must satisfy.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TriangulationLimits {
    /// Largest reprojection error, pixels, in each checked view.
    pub max_reprojection: f64,
    /// Views from this one on have their reprojection checked (the earlier ones only their
    /// depth).
    pub check_from: usize,
    /// Largest depth in the last view; 0 for no limit.
    pub max_depth: f64,
}

/// Multi-view triangulation refined on the bearings; `None` unless the point is in front of
/// every view, no deeper than the limit in the last one, and reprojects within the threshold
/// in the checked views.
pub(crate) fn triangulate_checked(
    camera: &Camera,
    views: &[CameraFromWorld],
    rays: &[Vector3<f64>],
    pixels: &[Point2<f64>],
    limits: &TriangulationLimits,
) -> Option<Point3<f64>> {
    let x = triangulate_linear(views, rays).ok()?;
    let x = refine_point(views, rays, &x, REFINE_ITERATIONS);
    let last = views.last()?;
    let depth = last.transform_point(&x).z;
    if !(depth > 0.0) || (limits.max_depth > 0.0 && depth > limits.max_depth) {
        return None;
    }
    for (k, (v, px)) in views.iter().zip(pixels).enumerate() {
        if !(v.transform_point(&x).z > 0.0) {
            return None;
        }
        if k >= limits.check_from {
            match reprojection_error(camera, v, &x, px) {
                Some(e) if e <= limits.max_reprojection => {}
                _ => return None,
            }
        }
    }
    Some(x)
}
