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
use crate::support::pixel;
use monocle_geometry::depth::median_depth;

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

/// A pose fitted to 2D–3D correspondences.
#[derive(Debug)]
pub(crate) struct PoseFit {
    pub camera_from_world: CameraFromWorld,
    /// `inlier[k]`: correspondence `k` reprojects within the threshold of the refined pose.
    pub inlier: Vec<bool>,
    pub inliers: usize,
    /// The refinement's error, when it failed and the RANSAC pose was kept.
    pub refine_error: Option<OptimError>,
}

impl Backend {
    /// P3P RANSAC on `bearings` against `points`, then the motion-only refinement on the
    /// inliers' `pixels`; `None` when fewer than `cfg.min_inliers` remain.
    pub fn fit_pose(
        &self,
        bearings: &[Vector3<f64>],
        points: &[Point3<f64>],
        pixels: &[Point2<f64>],
        cfg: &LocalisationConfig,
        rng: &mut ChaCha8Rng,
    ) -> Option<PoseFit> {
        if points.len() < cfg.min_inliers {
            return None;
        }
        let pnp = solve_pnp_ransac(bearings, points, self.focal, &cfg.ransac(), rng).ok()?;
        let inlier_points: Vec<Point3<f64>> = (0..points.len())
            .filter(|&k| pnp.inliers[k])
            .map(|k| points[k])
            .collect();
        let inlier_pixels: Vec<Point2<f64>> = (0..points.len())
            .filter(|&k| pnp.inliers[k])
            .map(|k| pixels[k])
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
        let inlier: Vec<bool> = points
            .iter()
            .zip(pixels)
            .map(|(x, px)| {
                reprojection_error(&self.camera, &pose, x, px)
                    .is_some_and(|e| e < cfg.ransac_threshold)
            })
            .collect();
        let inliers = inlier.iter().filter(|&&b| b).count();
        (inliers >= cfg.min_inliers).then_some(PoseFit {
            camera_from_world: pose,
            inlier,
            inliers,
            refine_error,
        })
    }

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
        let mut pixels: Vec<Point2<f64>> = Vec::new();
        for i in 0..tracks.len() {
            let l = tracks.landmark[i];
            if l == CANDIDATE {
                continue;
            }
            idx.push(i);
            bearings.push(tracks.bearing[i]);
            points.push(self.map.points[l as usize].position);
            pixels.push(pixel(tracks.px[i]));
        }
        let fit = self.fit_pose(&bearings, &points, &pixels, cfg, rng)?;
        let mut keep = vec![true; tracks.len()];
        for (k, &i) in idx.iter().enumerate() {
            keep[i] = fit.inlier[k];
        }
        let pose = fit.camera_from_world;
        Some(Localised {
            camera_from_world: pose,
            inliers: fit.inliers,
            median_depth: median_depth(&pose, points.iter()),
            changes: TrackChanges::keep(keep),
            refine_error: fit.refine_error,
        })
    }
}
