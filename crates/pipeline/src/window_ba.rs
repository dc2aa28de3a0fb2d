//! Windowed bundle adjustment over the keyframes of the window and the landmarks they see
//! twice or more; the oldest keyframes stay fixed (gauge and scale, s000 §4.2). Observations
//! flagged as outliers detach their keypoint; landmarks that are mostly outliers are rejected.
//!
//! The adjustment runs synchronously on the keyframe and is applied at once. (Deferring it to a
//! background thread and applying it a few frames later was tried: carrying the keyframe's
//! correction to the frames tracked meanwhile destabilised the map on parking, and on two cores
//! the overlap bought under 1 ms of median frame time.)

use std::collections::HashMap;

use monocle_geometry::{CameraFromWorld, Pose, World};
use monocle_optim::{bundle_adjust, BaOptions, BaSummary, BundleProblem, Observation, RobustLoss};

use crate::vo::VisualOdometry;

/// One windowed adjustment: the problem and how to map it back into the state.
#[derive(Debug)]
pub(crate) struct WindowJob {
    problem: BundleProblem,
    /// Frame index of each camera.
    frames: Vec<usize>,
    /// Landmark index of each point.
    landmarks: Vec<u32>,
    /// Track id of each observation.
    tracks: Vec<u64>,
    /// Cameras held fixed (the first ones).
    fixed: usize,
}

impl VisualOdometry {
    /// The LM settings of bundle adjustment in the pipeline.
    pub(crate) fn ba_options(&self) -> BaOptions {
        BaOptions {
            loss: RobustLoss::Huber(self.config.ba.huber),
            max_iterations: self.config.ba.max_iterations,
            outlier_threshold: self.config.localisation.ransac_threshold,
            ..BaOptions::default()
        }
    }

    /// Adjusts the window and applies the result; `current` is the frame just processed.
    pub(crate) fn windowed_ba(&mut self, current: usize) {
        if let Some(mut job) = self.window_job() {
            if let Ok(summary) = bundle_adjust(&mut job.problem, &self.camera, &self.ba_options()) {
                self.apply_ba(&job, &summary, current);
            }
        }
    }

    fn window_job(&self) -> Option<WindowJob> {
        let fixed = self.config.ba.fixed;
        let records = &self.window.records;
        if records.len() < fixed + 2 {
            return None;
        }
        // Every observation of a usable landmark, in record order, and the landmarks seen at
        // least twice, in first-seen order.
        let mut seen = Vec::new();
        let mut count: HashMap<u32, usize> = HashMap::new();
        let mut order: Vec<u32> = Vec::new();
        for (c, r) in records.iter().enumerate() {
            for &(id, px) in &r.observations {
                if let Some(l) = self.map.of_track(id) {
                    let n = count.entry(l).or_insert(0);
                    if *n == 0 {
                        order.push(l);
                    }
                    *n += 1;
                    seen.push((c, l, id, px));
                }
            }
        }
        let mut local: HashMap<u32, usize> = HashMap::new();
        let mut points = Vec::new();
        let mut landmarks = Vec::new();
        for &l in &order {
            if count[&l] >= 2 {
                local.insert(l, points.len());
                points.push(self.map.points[l as usize].position);
                landmarks.push(l);
            }
        }
        if points.is_empty() {
            return None;
        }
        let mut observations = Vec::new();
        let mut tracks = Vec::new();
        for (c, l, id, px) in seen {
            if let Some(&p) = local.get(&l) {
                observations.push(Observation {
                    camera: c,
                    point: p,
                    pixel: px,
                });
                tracks.push(id);
            }
        }
        let cameras: Vec<CameraFromWorld> = records
            .iter()
            .map(|r| self.poses[r.index].inverse())
            .collect();
        let fixed_cameras = (0..cameras.len()).map(|c| c < fixed).collect();
        Some(WindowJob {
            problem: BundleProblem {
                cameras,
                points,
                observations,
                fixed_cameras,
                fixed_points: vec![],
            },
            frames: records.iter().map(|r| r.index).collect(),
            landmarks,
            tracks,
            fixed,
        })
    }

    fn apply_ba(&mut self, job: &WindowJob, summary: &BaSummary, current: usize) {
        tracing::debug!(
            frame = current,
            keyframes = job.frames.len(),
            points = job.landmarks.len(),
            observations = job.problem.observations.len(),
            rms_before = summary.initial_rms,
            rms_after = summary.final_rms,
            outliers = summary.num_outliers,
            "windowed BA"
        );
        if !(summary.final_cost <= summary.initial_cost) {
            return;
        }
        // world_new_from_world_old of each keyframe, applied to it and the frames after it
        // up to the next keyframe (the last one's up to `current`).
        let first_free = job.frames.get(job.fixed).map_or(current + 1, |&f| f);
        let corrections: Vec<(usize, Pose<World, World>)> = job
            .frames
            .iter()
            .zip(&job.problem.cameras)
            .map(|(&f, cam)| (f, cam.inverse() * self.poses[f].inverse()))
            .collect();
        let mut k = 0;
        for f in first_free..=current.min(self.poses.len() - 1) {
            while k + 1 < corrections.len() && corrections[k + 1].0 <= f {
                k += 1;
            }
            self.poses[f] = corrections[k].1 * self.poses[f];
        }
        let mut outliers = vec![0usize; job.landmarks.len()];
        let mut seen = vec![0usize; job.landmarks.len()];
        let last = job.frames.len() - 1;
        let mut detach = Vec::new();
        for ((o, &out), &id) in job
            .problem
            .observations
            .iter()
            .zip(&summary.outliers)
            .zip(&job.tracks)
        {
            seen[o.point] += 1;
            if out {
                outliers[o.point] += 1;
                if o.camera == last {
                    detach.push(id);
                }
            }
        }
        for (p, &l) in job.landmarks.iter().enumerate() {
            let mp = &mut self.map.points[l as usize];
            mp.position = job.problem.points[p];
            if 2 * outliers[p] > seen[p] {
                mp.bad = true;
                detach.push(mp.track);
            }
        }
        if !detach.is_empty() {
            detach.sort_unstable();
            let keep: Vec<bool> = self
                .tracks
                .id
                .iter()
                .map(|id| detach.binary_search(id).is_err())
                .collect();
            self.tracks.retain(&keep);
        }
    }
}
