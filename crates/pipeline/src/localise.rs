//! Tracking mode: KLT of every track, P3P RANSAC on the keypoints, motion-only refinement, then
//! mapping and windowed BA. Too few inliers and the frame is lost: its pose is extrapolated
//! and a new bootstrap starts from it.

use std::time::Instant;

use image::GrayImage;
use monocle_camera::CameraModel;
use monocle_geometry::estimators::solve_pnp_ransac;
use monocle_geometry::triangulate::{parallax_angle, reprojection_error};
use monocle_geometry::CameraFromWorld;
use monocle_optim::{motion_only, BaOptions, RobustLoss};
use nalgebra::{Point2, Point3, Vector3};

use crate::frame::{FrameResult, FrameStatus, StageTimes};
use crate::tracks::{pixel, upper_median, CANDIDATE};
use crate::vo::VisualOdometry;

impl VisualOdometry {
    pub(crate) fn tracking_step(
        &mut self,
        index: usize,
        image: &GrayImage,
        times: &mut StageTimes,
    ) -> FrameResult {
        let predicted = self.predict(index);
        let t0 = Instant::now();
        // Keypoints start where the predicted pose projects their landmarks.
        let predicted_cw = predicted.inverse();
        self.guesses.clear();
        for i in 0..self.tracks.len() {
            let prev = self.tracks.px[i];
            let l = self.tracks.landmark[i];
            let guess = if l == CANDIDATE {
                // Candidates keep their last image motion.
                let f = self.tracks.flow[i];
                [prev[0] + f[0], prev[1] + f[1]]
            } else {
                let x = predicted_cw.transform_point(&self.map.points[l as usize].position);
                match self.camera.project(&x) {
                    Some(p) if self.camera.contains(&p) => [p.x as f32, p.y as f32],
                    _ => prev,
                }
            };
            self.guesses.push(guess);
        }
        let tracked = self.track_all();
        times.tracking = t0.elapsed();

        let t1 = Instant::now();
        let located = self.localise();
        times.localisation = t1.elapsed();
        let mut result = FrameResult {
            index,
            pose: predicted,
            status: FrameStatus::Tracked,
            tracked,
            inliers: 0,
            keypoints: 0,
            candidates: 0,
            new_landmarks: 0,
            times: StageTimes::default(),
        };
        let Some((camera_from_world, inliers, median_depth)) = located else {
            // Lost: extrapolate, and bootstrap again from here.
            tracing::warn!(
                frame = index,
                tracked,
                "tracking lost: too few localisation inliers; re-initialising"
            );
            self.poses.push(predicted);
            self.reinitialisations += 1;
            let speed = self.recent_speed(index);
            self.restart(index, image, predicted, speed);
            result.status = FrameStatus::Lost;
            return result;
        };
        let pose = camera_from_world.inverse();
        self.poses.push(pose);
        let t2 = Instant::now();
        // Mapping happens on keyframes only, so that every landmark is born with at least
        // two observations in the window (its first one and this one) and enters the next
        // bundle adjustment: a landmark triangulated between keyframes would keep poses that
        // the adjustment then moves.
        let keyframe = self.is_keyframe(index);
        if keyframe {
            result.new_landmarks = self.promote_candidates(index, median_depth);
            self.thin_keypoints();
            self.detect_candidates(index, image);
            self.record_frame(index);
        }
        times.mapping = t2.elapsed();

        let t3 = Instant::now();
        if keyframe {
            self.keyframes_since_ba += 1;
            if self.config.ba.enabled && self.keyframes_since_ba >= self.config.ba.period {
                self.keyframes_since_ba = 0;
                self.windowed_ba(index);
            }
        }
        times.ba = t3.elapsed();

        result.pose = self.poses[index];
        result.inliers = inliers;
        result.keypoints = self.tracks.count_landmarks();
        result.candidates = self.tracks.len() - result.keypoints;
        result
    }

    /// Whether frame `index` (localised) enters the window: enough parallax or too few of the
    /// last keyframe's keypoints left, or too long since it.
    fn is_keyframe(&self, index: usize) -> bool {
        let Some(last) = self.window.records.back() else {
            return true;
        };
        let cfg = &self.config.keyframes;
        if index - last.index >= cfg.max_interval {
            return true;
        }
        let (c0, c1) = (
            *self.poses[last.index].translation(),
            *self.poses[index].translation(),
        );
        let (c0, c1) = (Point3::from(c0), Point3::from(c1));
        let mut still = 0;
        let mut parallax = Vec::new();
        for i in 0..self.tracks.len() {
            let l = self.tracks.landmark[i];
            if l == CANDIDATE || last.find(self.tracks.id[i]).is_none() {
                continue;
            }
            still += 1;
            parallax.push(parallax_angle(
                &c0,
                &c1,
                &self.map.points[l as usize].position,
            ));
        }
        if (still as f64) < cfg.min_tracked_fraction * self.keyframe_keypoints as f64
            || parallax.is_empty()
        {
            return true;
        }
        upper_median(&mut parallax).is_some_and(|m| m >= cfg.parallax_deg.to_radians())
    }

    /// P3P RANSAC on the keypoints and a motion-only refinement on the inliers; outlier
    /// keypoints are dropped. The pose, its inliers and the median depth of the keypoints'
    /// landmarks; `None` when too few inliers remain.
    fn localise(&mut self) -> Option<(CameraFromWorld, usize, f64)> {
        let cfg = self.config.localisation.clone();
        let mut idx = Vec::new();
        let mut bearings: Vec<Vector3<f64>> = Vec::new();
        let mut points: Vec<Point3<f64>> = Vec::new();
        for i in 0..self.tracks.len() {
            let l = self.tracks.landmark[i];
            if l == CANDIDATE {
                continue;
            }
            if let Some(f) = self.bearing(self.tracks.px[i]) {
                idx.push(i);
                bearings.push(f);
                points.push(self.map.points[l as usize].position);
            }
        }
        if idx.len() < cfg.min_inliers {
            return None;
        }
        let params = self.ransac(cfg.ransac_threshold, cfg.ransac_iterations);
        let pnp = solve_pnp_ransac(&bearings, &points, self.focal, &params, &mut self.rng).ok()?;
        let inlier_points: Vec<Point3<f64>> = (0..idx.len())
            .filter(|&k| pnp.inliers[k])
            .map(|k| points[k])
            .collect();
        let inlier_pixels: Vec<Point2<f64>> = (0..idx.len())
            .filter(|&k| pnp.inliers[k])
            .map(|k| pixel(self.tracks.px[idx[k]]))
            .collect();
        let options = BaOptions {
            loss: RobustLoss::Huber(cfg.huber),
            max_iterations: 10,
            outlier_threshold: cfg.ransac_threshold,
            ..BaOptions::default()
        };
        let pose = motion_only(
            &self.camera,
            &pnp.camera_from_world,
            &inlier_points,
            &inlier_pixels,
            &options,
        )
        .map(|(p, _)| p)
        .unwrap_or(pnp.camera_from_world);
        let mut keep = vec![true; self.tracks.len()];
        let mut inliers = 0;
        for (k, &i) in idx.iter().enumerate() {
            let e = reprojection_error(&self.camera, &pose, &points[k], &pixel(self.tracks.px[i]));
            if e.is_some_and(|e| e < cfg.ransac_threshold) {
                inliers += 1;
            } else {
                keep[i] = false;
            }
        }
        if inliers < cfg.min_inliers {
            return None;
        }
        self.tracks.retain(&keep);
        Some((pose, inliers, Self::median_depth_of(&pose, points.iter())))
    }
}
