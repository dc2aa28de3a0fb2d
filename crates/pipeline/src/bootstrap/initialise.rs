//! Building the map from a two-view initialisation: scale it, pose the frames between the two
//! keyframes by PnP, bundle-adjust them all, and hand the good corners to the backend as
//! landmarks and to the window as keyframes.

use std::collections::HashMap;

use monocle_geometry::estimators::solve_pnp_ransac;
use monocle_geometry::{CameraFromCamera, CameraFromWorld};
use monocle_optim::bundle_adjust;
use nalgebra::{Point3, Vector3};

use super::backfill;
use super::two_view::TwoView;
use super::Bootstrap;
use crate::backend::{ba_options, build_problem, FrameRecord};
use crate::context::Step;
use crate::frame::{FrameResult, Stage};
use crate::frontend::TrackChanges;
use crate::support::{bearing, pixel, retain_by};

impl Bootstrap {
    /// Initialises the map on the current frame (the second keyframe).
    pub(super) fn initialise(
        &mut self,
        step: &mut Step,
        tv: TwoView,
        speed: Option<f64>,
        result: &mut FrameResult,
    ) {
        let config = step.config;
        let k = self.history.len() - 1;
        // The first map has unit baseline; a map after a loss continues at the old speed.
        let scale = speed.filter(|s| *s > 0.0).map_or(1.0, |s| s * k as f64);
        let world_from_ref = self.ref_pose;
        let ref_from_key = CameraFromCamera::from_parts(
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
        // solved, the frames between by PnP on the new points (their rotation-only pose if
        // that fails), then one bundle adjustment over all of them.
        let backend = &mut *step.backend;
        backend.begin_map(self.ref_index);
        let mut cameras: Vec<CameraFromWorld> = Vec::with_capacity(k + 1);
        cameras.push(world_from_ref.inverse());
        for j in 1..k {
            let bearings: Vec<Vector3<f64>> = corners
                .iter()
                .filter_map(|&c| bearing(backend.camera(), &pixel(self.history[j][c])))
                .collect();
            let fallback = backend.poses()[self.ref_index + j].inverse();
            let pose = if bearings.len() == corners.len() {
                let params = config.bootstrap.pnp_ransac();
                solve_pnp_ransac(&bearings, &points, backend.focal(), &params, step.rng)
                    .map(|p| p.camera_from_world)
                    .unwrap_or(fallback)
            } else {
                fallback
            };
            cameras.push(pose);
        }
        cameras.push((world_from_ref * ref_from_key.cast()).inverse());

        let ids = &step.frontend.tracks().id;
        let records: Vec<FrameRecord> = self
            .history
            .iter()
            .enumerate()
            .map(|(j, row)| FrameRecord {
                index: self.ref_index + j,
                observations: corners.iter().map(|&c| (ids[c], pixel(row[c]))).collect(),
            })
            .collect();
        let point_of: HashMap<u64, u32> = corners
            .iter()
            .enumerate()
            .map(|(p, &c)| (ids[c], p as u32))
            .collect();
        let mut fixed = vec![false; k + 1];
        fixed[0] = true;
        fixed[k] = true;
        let job = build_problem(records.iter(), cameras, fixed, |id| {
            point_of.get(&id).map(|&p| (p, points[p as usize]))
        });
        let Some(mut job) = job else {
            // No corner seen twice: nothing to build a map from (cannot happen with the
            // corners of a qualifying pair, each seen in every frame).
            return;
        };
        let options = ba_options(&config.ba, config.bootstrap.max_reprojection);
        // A corner outside the problem (seen once) is as bad as one with an outlier.
        let mut bad = vec![true; corners.len()];
        let mut point_index = vec![0; corners.len()];
        for (i, &p) in job.keys.iter().enumerate() {
            bad[p as usize] = false;
            point_index[p as usize] = i;
        }
        match bundle_adjust(&mut job.problem, backend.camera(), &options) {
            Ok(summary) => {
                for (o, &out) in job.problem.observations.iter().zip(&summary.outliers) {
                    bad[job.keys[o.point] as usize] |= out;
                }
            }
            Err(e) => result.fail(Stage::BundleAdjustment, &e),
        }
        for (j, cam) in job.problem.cameras.iter().enumerate() {
            backend.set_pose(self.ref_index + j, cam.inverse());
        }

        // The good corners become keypoints with landmarks; the rest are dropped.
        let tracks = step.frontend.tracks();
        let mut changes = TrackChanges::keep(vec![false; tracks.len()]);
        let mut in_reference = Vec::new();
        let first_landmark = backend.landmarks().len();
        for (p, &c) in corners.iter().enumerate() {
            if !bad[p] {
                let point = job.problem.points[point_index[p]];
                let landmark = backend.add_landmark(point, tracks.id[c]);
                changes.keep[c] = true;
                changes.promoted.push((c, landmark));
                in_reference.push((landmark, self.history[0][c]));
            }
        }
        // Every bootstrap frame enters the window as a keyframe.
        let good: Vec<bool> = bad.iter().map(|b| !b).collect();
        let records = records
            .into_iter()
            .map(|mut r| {
                retain_by(&mut r.observations, &good);
                r
            })
            .collect();
        step.frontend.apply(&changes);
        let keypoints = step.frontend.tracks().count_landmarks();
        backend.start_window(records, keypoints);
        let cap = config.mapping.max_candidates;
        if let Err(e) = step.frontend.detect_candidates(step.image, step.index, cap) {
            result.fail(Stage::Detection, &e);
        }
        let new_landmarks = first_landmark..step.backend.landmarks().len();
        backfill::backfill(
            step,
            &self.backlog,
            self.ref_index,
            &in_reference,
            new_landmarks,
        );
        let backend = &*step.backend;
        let tracks = step.frontend.tracks();
        result.pose = backend.poses()[step.index];
        result.inliers = keypoints;
        result.keypoints = keypoints;
        result.new_landmarks = keypoints;
        result.keyframe = true;
        result.candidates = tracks.len() - keypoints;
        tracing::debug!(frame = step.index, scale, "bootstrap scale");
    }
}
