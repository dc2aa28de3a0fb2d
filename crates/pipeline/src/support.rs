//! Small helpers every stage uses: pixel conversion, bearings, masked retention.

use monocle_camera::{Camera, CameraModel};
use nalgebra::{Point2, Vector3};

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
