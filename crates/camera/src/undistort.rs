//! Point undistortion: where the ideal pinhole with the same intrinsics sees a pixel.

use nalgebra::Point2;

use crate::{Camera, CameraModel};

/// The pixel of a distorted camera as seen by its ideal pinhole counterpart (same intrinsics):
/// unproject through the model, project with `K`. `None` outside the model's domain or behind
/// the image plane. Converges to better than 1e-9 px.
pub fn undistort_point(camera: &Camera, pixel: &Point2<f64>) -> Option<Point2<f64>> {
    let b = camera.unproject(pixel)?;
    if b.z <= 0.0 {
        return None;
    }
    let k = camera.intrinsics();
    Some(Point2::new(
        k.fx * b.x / b.z + k.cx,
        k.fy * b.y / b.z + k.cy,
    ))
}
