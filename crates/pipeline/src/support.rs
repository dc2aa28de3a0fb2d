//! Small helpers every stage uses: pixel conversion, bearings, medians, masked retention.

use monocle_camera::{Camera, CameraModel};
use monocle_geometry::CameraFromWorld;
use nalgebra::{Point2, Point3, Vector3};

/// A track's `[f32; 2]` pixel as the geometry crates take it.
pub(crate) fn pixel(p: [f32; 2]) -> Point2<f64> {
    Point2::new(p[0] as f64, p[1] as f64)
}

/// The unit bearing of a pixel, if the camera model covers it.
pub(crate) fn bearing(camera: &Camera, px: &Point2<f64>) -> Option<Vector3<f64>> {
    camera.unproject(px).map(|b| b.into_inner())
}

/// Keeps `v[i]` where `keep[i]`.
pub(crate) fn retain_by<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut i = 0;
    v.retain(|_| {
        i += 1;
        keep[i - 1]
    });
}

/// The upper median (element `len / 2` in order) of `values`, reordering them; `None` when
/// empty.
pub(crate) fn upper_median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mid = values.len() / 2;
    Some(*values.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// Median depth of `points` in `pose`, over those in front of it (0 when none is).
pub(crate) fn median_depth<'a>(
    pose: &CameraFromWorld,
    points: impl Iterator<Item = &'a Point3<f64>>,
) -> f64 {
    let mut d: Vec<f64> = points
        .map(|p| pose.transform_point(p).z)
        .filter(|z| *z > 0.0)
        .collect();
    upper_median(&mut d).unwrap_or(0.0)
}
