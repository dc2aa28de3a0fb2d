//! The two-view test of a bootstrap frame: relative pose by the 5-point RANSAC on the corners'
//! bearings, triangulation with sanity checks, and the baseline / median-depth ratio.

use monocle_camera::Camera;
use monocle_geometry::estimators::estimate_relative_pose;
use monocle_geometry::{CameraFromCamera, CameraFromWorld};
use nalgebra::Point3;
use rand_chacha::ChaCha8Rng;

use crate::backend::{triangulate_checked, TriangulationLimits};
use crate::config::BootstrapConfig;
use crate::frontend::Tracks;
use crate::support::pixel;
use monocle_geometry::depth::median_depth;

/// A successful two-view initialisation, in the reference frame with unit baseline.
#[derive(Debug)]
pub(super) struct TwoView {
    pub ref_from_key: CameraFromCamera,
    /// (corner, point in the reference camera).
    pub points: Vec<(usize, Point3<f64>)>,
}

/// Relative pose, triangulation and the sanity checks; `Some` when the current frame
/// qualifies as the second keyframe, with a baseline / median depth above `required`. The
/// corners are `tracks` (reference bearing and pixel: the first observation; current ones:
/// the current observation).
pub(super) fn two_view(
    camera: &Camera,
    focal: f64,
    cfg: &BootstrapConfig,
    required: f64,
    tracks: &Tracks,
    rng: &mut ChaCha8Rng,
) -> Option<TwoView> {
    let (f1, f2) = (&tracks.first_bearing, &tracks.bearing);
    let rel = estimate_relative_pose(f1, f2, focal, &cfg.ransac(), rng).ok()?;
    if rel.num_inliers < cfg.min_inliers {
        return None;
    }
    let first = CameraFromWorld::identity();
    let second: CameraFromWorld = rel.second_from_first.cast();
    let views = [first, second];
    // The reference's pixel is where the corner was detected: only its depth is checked.
    let limits = TriangulationLimits {
        max_reprojection: cfg.max_reprojection,
        check_from: 1,
        max_depth: 0.0,
    };
    let mut points = Vec::with_capacity(rel.num_inliers);
    for i in (0..f1.len()).filter(|&i| rel.inliers[i]) {
        let rays = [f1[i], f2[i]];
        let pixels = [pixel(tracks.first_px[i]), pixel(tracks.px[i])];
        if let Some(x) = triangulate_checked(camera, &views, &rays, &pixels, &limits) {
            points.push((i, x));
        }
    }
    let median = median_depth(&first, points.iter().map(|p| &p.1));
    if !(median > 0.0) {
        return None;
    }
    points.retain(|p| p.1.z < cfg.max_depth_over_median * median);
    // The baseline is 1: baseline / median depth.
    let ratio = 1.0 / median;
    (ratio > required && points.len() >= cfg.min_inliers).then(|| TwoView {
        ref_from_key: rel.second_from_first.inverse(),
        points,
    })
}
