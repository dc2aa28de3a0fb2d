//! Bootstrap with automatic keyframe selection (seed s000, algorithm 1): corners of a reference
//! frame are tracked through every following frame; once the two-view geometry is well
//! conditioned (baseline / median depth above a threshold, enough inliers that triangulate
//! sanely), the map is initialised. Until then each frame gets the pure rotation from the
//! reference. A reference that loses its tracks or waits too long is replaced by the current
//! frame.

use image::GrayImage;
use monocle_geometry::estimators::estimate_relative_pose;
use monocle_geometry::ransac::Estimator;
use monocle_geometry::rotation::{estimate_rotation, RotationEstimator};
use monocle_geometry::triangulate::{refine_point, reprojection_error, triangulate_linear};
use monocle_geometry::{CameraFromWorld, Pose, WorldFromCamera};
use monocle_optim::{bundle_adjust, BaOptions, BundleProblem, Observation};
use nalgebra::{Point3, Vector3};
use std::time::Instant;

use crate::frame::{FrameResult, FrameStatus, StageTimes};
use crate::map::FrameRecord;
use crate::tracks::{pixel, retain_by, upper_median};
use crate::vo::{Mode, VisualOdometry};

/// The bootstrap's state: a reference frame and its corners tracked since.
#[derive(Debug, Clone)]
pub(crate) struct Bootstrap {
    /// Index of the reference frame.
    ref_index: usize,
    /// Its pose.
    ref_pose: WorldFromCamera,
    /// Translation per frame before tracking was lost, to scale the new map; `None` on the
    /// first initialisation (the map then has unit baseline).
    speed: Option<f64>,
    /// `history[k][i]`: pixel of corner `i` in frame `ref_index + k`.
    history: Vec<Vec<[f32; 2]>>,
    /// Bearings of the corners in the reference frame.
    ref_bearings: Vec<Vector3<f64>>,
}

/// A successful two-view initialisation, in the reference frame with unit baseline.
struct TwoView {
    ref_from_key: Pose<monocle_geometry::Camera, monocle_geometry::Camera>,
    /// (corner, point in the reference camera).
    points: Vec<(usize, Point3<f64>)>,
}

impl Bootstrap {
    pub fn start(ref_index: usize, ref_pose: WorldFromCamera, speed: Option<f64>) -> Self {
        Self {
            ref_index,
            ref_pose,
            speed,
            history: Vec::new(),
            ref_bearings: Vec::new(),
        }
    }

    fn retain(&mut self, keep: &[bool]) {
        for row in &mut self.history {
            retain_by(row, keep);
        }
        retain_by(&mut self.ref_bearings, keep);
    }
}

impl VisualOdometry {
    /// Detects the reference corners on `image` (frame `index`).
    fn seed_reference(&mut self, b: &mut Bootstrap, index: usize, image: &GrayImage) {
        b.ref_index = index;
        b.history.clear();
        b.ref_bearings.clear();
        self.tracks.clear();
        let mut corners = Vec::new();
        if monocle_features::detect::detect_grid_into(
            image,
            None,
            &[],
            &self.grid,
            &mut self.detect_ws,
            &mut corners,
        )
        .is_err()
        {
            corners.clear();
        }
        let mut row = Vec::with_capacity(corners.len());
        for c in corners {
            let px = [c.x, c.y];
            if let Some(f) = self.bearing(px) {
                row.push(px);
                b.ref_bearings.push(f);
            }
        }
        b.history.push(row);
    }

    pub(crate) fn bootstrap_step(
        &mut self,
        b: &mut Bootstrap,
        index: usize,
        image: &GrayImage,
        times: &mut StageTimes,
    ) -> FrameResult {
        let mut result = FrameResult {
            index,
            pose: b.ref_pose,
            status: FrameStatus::Bootstrapping,
            tracked: 0,
            inliers: 0,
            keypoints: 0,
            candidates: 0,
            new_landmarks: 0,
            times: StageTimes::default(),
        };
        if b.history.is_empty() {
            self.seed_reference(b, index, image);
            result.pose = b.ref_pose;
            self.poses.push(result.pose);
            return result;
        }
        // Track the last row into this frame.
        let t0 = Instant::now();
        let last = b.history.last().cloned().unwrap_or_default();
        let ok = monocle_tracking::track_into(
            &self.previous,
            &self.current,
            &last,
            None,
            &self.klt,
            &mut self.klt_out,
        )
        .is_ok();
        let mut keep = vec![false; last.len()];
        let mut row = vec![[0.0f32; 2]; last.len()];
        let mut f2 = Vec::with_capacity(last.len());
        if ok {
            for (i, t) in self.klt_out.iter().enumerate() {
                if t.status == monocle_tracking::TrackStatus::Tracked {
                    if let Some(f) = self.bearing(t.position) {
                        keep[i] = true;
                        row[i] = t.position;
                        f2.push(f);
                    }
                }
            }
        }
        b.history.push(row);
        b.retain(&keep);
        times.tracking = t0.elapsed();
        result.tracked = f2.len();

        // The pure rotation from the reference: this frame's pose until initialisation.
        let t1 = Instant::now();
        let k = b.history.len() - 1;
        let params = self.ransac(
            self.config.bootstrap.ransac_threshold,
            self.config.bootstrap.ransac_iterations,
        );
        // Re-initialising after a loss, the camera keeps the velocity it had (so the trajectory
        // does not stall while a new map is found); otherwise it stays at the reference.
        if b.speed.is_some() {
            result.pose = self.predict(index);
        }
        let mut parallax = 0.0;
        if let Ok(rot) = estimate_rotation(&b.ref_bearings, &f2, self.focal, &params, &mut self.rng)
        {
            // world_from_ref · ref_from_current.
            let ref_from_current: Pose<monocle_geometry::Camera, monocle_geometry::Camera> =
                Pose::from_parts(rot.rotation.inverse(), Vector3::zeros());
            let rotated: WorldFromCamera = b.ref_pose * ref_from_current.cast();
            result.pose = Pose::from_parts(*rotated.rotation(), *result.pose.translation());
            // Median rotation-compensated displacement, pixels: the parallax available.
            let est = RotationEstimator {
                f1: &b.ref_bearings,
                f2: &f2,
                focal: self.focal,
            };
            let mut r: Vec<f64> = (0..f2.len())
                .map(|i| est.residual(&rot.rotation, i))
                .collect();
            parallax = upper_median(&mut r).unwrap_or(0.0);
        }
        let cfg = self.config.bootstrap.clone();
        // parallax ≤ baseline / depth (radians): no chance below a fraction of the ratio.
        let worth_trying = parallax > 0.2 * cfg.min_baseline_ratio * self.focal;
        let two_view = if worth_trying && f2.len() >= cfg.min_inliers {
            self.two_view(&b.ref_bearings, &f2, &b.history[k])
        } else {
            None
        };
        times.localisation = t1.elapsed();
        if let Some(tv) = two_view {
            let t2 = Instant::now();
            self.poses.push(result.pose);
            let r = self.initialise(b, index, image, tv, result);
            times.mapping = t2.elapsed();
            return r;
        }
        self.poses.push(result.pose);
        if f2.len() < cfg.min_inliers || k >= cfg.max_frames {
            tracing::debug!(
                frame = index,
                reference = b.ref_index,
                corners = f2.len(),
                "bootstrap: new reference frame"
            );
            // Start over from this frame, at the pose just estimated.
            b.ref_pose = result.pose;
            self.seed_reference(b, index, image);
        }
        result
    }

    /// Relative pose, triangulation and the sanity checks of s000 §1.2; `Some` when the pair
    /// qualifies as the second keyframe.
    fn two_view(
        &mut self,
        f1: &[Vector3<f64>],
        f2: &[Vector3<f64>],
        px2: &[[f32; 2]],
    ) -> Option<TwoView> {
        let cfg = self.config.bootstrap.clone();
        let params = self.ransac(cfg.ransac_threshold, cfg.ransac_iterations);
        let rel = estimate_relative_pose(f1, f2, self.focal, &params, &mut self.rng).ok()?;
        if rel.num_inliers < cfg.min_inliers {
            return None;
        }
        let first = CameraFromWorld::identity();
        let second: CameraFromWorld = rel.second_from_first.cast();
        let poses = [first, second];
        let mut points = Vec::with_capacity(rel.num_inliers);
        for i in (0..f1.len()).filter(|&i| rel.inliers[i]) {
            let bearings = [f1[i], f2[i]];
            let Ok(x) = triangulate_linear(&poses, &bearings) else {
                continue;
            };
            let x = refine_point(&poses, &bearings, &x, 3);
            let reproj = reprojection_error(&self.camera, &second, &x, &pixel(px2[i]));
            let depth_ok = x.z > 0.0 && second.transform_point(&x).z > 0.0;
            if depth_ok && reproj.is_some_and(|e| e < self.config.mapping.max_reprojection) {
                points.push((i, x));
            }
        }
        let median = Self::median_depth_of(&first, points.iter().map(|p| &p.1));
        if !(median > 0.0) {
            return None;
        }
        points.retain(|p| p.1.z < cfg.max_depth_factor * median);
        // The baseline is 1: baseline / median depth.
        let ratio = 1.0 / median;
        (ratio > cfg.min_baseline_ratio && points.len() >= cfg.min_inliers).then(|| TwoView {
            ref_from_key: rel.second_from_first.inverse(),
            points,
        })
    }

    /// Builds the map from a two-view initialisation: scales it, localises the frames between
    /// the two keyframes, bundle-adjusts them all and switches to tracking.
    fn initialise(
        &mut self,
        b: &mut Bootstrap,
        index: usize,
        image: &GrayImage,
        tv: TwoView,
        mut result: FrameResult,
    ) -> FrameResult {
        let k = b.history.len() - 1;
        let scale = b.speed.filter(|s| *s > 0.0).map_or(1.0, |s| s * k as f64);
        let world_from_ref = b.ref_pose;
        let ref_from_key: Pose<monocle_geometry::Camera, monocle_geometry::Camera> =
            Pose::from_parts(
                *tv.ref_from_key.rotation(),
                tv.ref_from_key.translation() * scale,
            );
        let points: Vec<Point3<f64>> = tv
            .points
            .iter()
            .map(|(_, x)| world_from_ref.transform_point(&Point3::from(x.coords * scale)))
            .collect();
        let corners: Vec<usize> = tv.points.iter().map(|p| p.0).collect();

        // Poses of every frame from the reference to the key frame: the two keyframes as
        // solved, the frames between by PnP on the new points (their rotation-only pose
        // if that fails), then one bundle adjustment over all of them.
        let mut cameras: Vec<CameraFromWorld> = Vec::with_capacity(k + 1);
        cameras.push(world_from_ref.inverse());
        for j in 1..k {
            let bearings: Vec<Vector3<f64>> = corners
                .iter()
                .filter_map(|&c| self.bearing(b.history[j][c]))
                .collect();
            let fallback = self.poses[b.ref_index + j].inverse();
            let pose = if bearings.len() == corners.len() {
                let params = self.ransac(
                    self.config.localisation.ransac_threshold,
                    self.config.localisation.ransac_iterations,
                );
                monocle_geometry::estimators::solve_pnp_ransac(
                    &bearings,
                    &points,
                    self.focal,
                    &params,
                    &mut self.rng,
                )
                .map(|p| p.camera_from_world)
                .unwrap_or(fallback)
            } else {
                fallback
            };
            cameras.push(pose);
        }
        cameras.push((world_from_ref * ref_from_key.cast()).inverse());
        let mut observations = Vec::with_capacity((k + 1) * corners.len());
        for (j, row) in b.history.iter().enumerate() {
            for (p, &c) in corners.iter().enumerate() {
                observations.push(Observation {
                    camera: j,
                    point: p,
                    pixel: pixel(row[c]),
                });
            }
        }
        let mut fixed = vec![false; k + 1];
        fixed[0] = true;
        fixed[k] = true;
        let mut problem = BundleProblem {
            cameras,
            points,
            observations,
            fixed_cameras: fixed,
            fixed_points: vec![],
        };
        let options = BaOptions {
            outlier_threshold: self.config.mapping.max_reprojection,
            ..self.ba_options()
        };
        let outliers = match bundle_adjust(&mut problem, &self.camera, &options) {
            Ok(summary) => summary.outliers,
            Err(_) => vec![false; problem.observations.len()],
        };
        let mut bad = vec![false; corners.len()];
        for (o, &out) in problem.observations.iter().zip(&outliers) {
            bad[o.point] |= out;
        }
        for (j, cam) in problem.cameras.iter().enumerate() {
            self.poses[b.ref_index + j] = cam.inverse();
        }

        // The state: the good corners become keypoints with landmarks.
        self.tracks.clear();
        self.window.records.clear();
        let mut ids = Vec::with_capacity(corners.len());
        for (p, &c) in corners.iter().enumerate() {
            if bad[p] {
                ids.push(None);
                continue;
            }
            let id = self.new_id();
            let landmark = self.map.push(problem.points[p], id);
            let f = self.bearing(b.history[0][c]).unwrap_or(b.ref_bearings[c]);
            self.tracks
                .push(id, b.history[k][c], b.ref_index, f, landmark);
            let last = self.tracks.len() - 1;
            self.tracks.first_px[last] = b.history[0][c];
            self.tracks.age[last] = k as u32;
            ids.push(Some(id));
        }
        // Every bootstrap frame enters the window as a keyframe.
        self.keyframe_keypoints = self.tracks.count_landmarks();
        for (j, row) in b.history.iter().enumerate() {
            let observations = corners
                .iter()
                .zip(&ids)
                .filter_map(|(&c, id)| id.map(|id| (id, pixel(row[c]))))
                .collect();
            self.window.push(FrameRecord {
                index: b.ref_index + j,
                observations,
            });
        }
        let pose = self.poses[index];
        self.detect_candidates(index, image);
        self.keyframes_since_ba = 0;
        self.mode = Mode::Tracking;
        tracing::info!(
            frame = index,
            reference = b.ref_index,
            landmarks = self.tracks.count_landmarks(),
            scale,
            "map initialised"
        );
        result.pose = pose;
        result.status = FrameStatus::Initialised;
        result.inliers = self.tracks.count_landmarks();
        result.keypoints = result.inliers;
        result.new_landmarks = result.inliers;
        result.candidates = self.tracks.len() - result.keypoints;
        result
    }
}

impl VisualOdometry {
    /// Drops every track and the window and starts a bootstrap with frame `index` (already
    /// posed at `pose`) as the reference.
    pub(crate) fn restart(
        &mut self,
        index: usize,
        image: &GrayImage,
        pose: WorldFromCamera,
        speed: Option<f64>,
    ) {
        self.window.records.clear();
        let mut b = Bootstrap::start(index, pose, speed);
        self.seed_reference(&mut b, index, image);
        self.mode = Mode::Bootstrapping(Box::new(b));
    }
}
