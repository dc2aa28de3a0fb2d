//! Localisation: P3P RANSAC on the keypoints' bearings against their landmarks, then a
//! motion-only refinement through the camera model on the inliers.

use monocle_geometry::estimators::solve_pnp_ransac;
use monocle_geometry::triangulate::reprojection_error;
use monocle_geometry::CameraFromWorld;
use monocle_optim::{motion_only, BaOptions, OptimError, RobustLoss};
use nalgebra::{Point2, Point3, Vector3};
use rand_chacha::ChaCha8Rng;

use super::Backend;
use crate::config::LocalisationConfig;
use crate::frontend::{TrackChanges, Tracks, CANDIDATE};
use crate::support::{median_depth, pixel};

/// A localised frame.
#[derive(Debug)]
pub(crate) struct Localised {
    pub camera_from_world: CameraFromWorld,
    /// Keypoints within the threshold of the refined pose.
    pub inliers: usize,
    /// Median depth of the keypoints' landmarks in the refined pose.
    pub median_depth: f64,
    /// Drops the outlier keypoints.
    pub changes: TrackChanges,
    /// The refinement's error, when it failed and the RANSAC pose was kept.
    pub refine_error: Option<OptimError>,
}

impl Backend {
    /// The pose of the current frame from its keypoints; `None` when too few inliers remain
    /// (tracking is lost).
    pub fn localise(
        &self,
        tracks: &Tracks,
        cfg: &LocalisationConfig,
        rng: &mut ChaCha8Rng,
    ) -> Option<Localised> {
        let mut idx = Vec::new();
        let mut bearings: Vec<Vector3<f64>> = Vec::new();
        let mut points: Vec<Point3<f64>> = Vec::new();
        for i in 0..tracks.len() {
            let l = tracks.landmark[i];
            if l == CANDIDATE {
                continue;
            }
            idx.push(i);
            bearings.push(tracks.bearing[i]);
            points.push(self.map.points[l as usize].position);
        }
        if idx.len() < cfg.min_inliers {
            return None;
        }
        let pnp = solve_pnp_ransac(&bearings, &points, self.focal, &cfg.ransac(), rng).ok()?;
        let inlier_points: Vec<Point3<f64>> = (0..idx.len())
            .filter(|&k| pnp.inliers[k])
            .map(|k| points[k])
            .collect();
        let inlier_pixels: Vec<Point2<f64>> = (0..idx.len())
            .filter(|&k| pnp.inliers[k])
            .map(|k| pixel(tracks.px[idx[k]]))
            .collect();
        let options = BaOptions {
            loss: RobustLoss::Huber(cfg.huber),
            max_iterations: cfg.refine_iterations,
            outlier_threshold: cfg.ransac_threshold,
            ..BaOptions::default()
        };
        let refined = motion_only(
            &self.camera,
            &pnp.camera_from_world,
            &inlier_points,
            &inlier_pixels,
            &options,
        );
        let (pose, refine_error) = match refined {
            Ok((pose, _)) => (pose, None),
            Err(e) => (pnp.camera_from_world, Some(e)),
        };
        let mut keep = vec![true; tracks.len()];
        let mut inliers = 0;
        for (k, &i) in idx.iter().enumerate() {
            let e = reprojection_error(&self.camera, &pose, &points[k], &pixel(tracks.px[i]));
            if e.is_some_and(|e| e < cfg.ransac_threshold) {
                inliers += 1;
            } else {
                keep[i] = false;
            }
        }
        if inliers < cfg.min_inliers {
            return None;
        }
        Some(Localised {
            camera_from_world: pose,
            inliers,
            median_depth: median_depth(&pose, points.iter()),
            changes: TrackChanges::keep(keep),
            refine_error,
        })
    }
}
