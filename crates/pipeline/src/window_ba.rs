//! Windowed bundle adjustment over the frames of the window and the landmarks they see twice
//! or more; the oldest poses stay fixed (gauge and scale, s000 §4.2). Observations flagged as
//! outliers detach their keypoint; landmarks that are mostly outliers are rejected.

use std::collections::HashMap;

use monocle_geometry::{CameraFromWorld, Pose, World};
use monocle_optim::{bundle_adjust, BaOptions, BundleProblem, Observation, RobustLoss};

use crate::vo::VisualOdometry;

impl VisualOdometry {
    /// Adjusts the window; `current` is the frame just processed. Frames between keyframes
    /// follow the correction of the keyframe before them.
    pub(crate) fn windowed_ba(&mut self, current: usize) {
        let cfg = self.config.ba.clone();
        let records = &self.window.records;
        if records.len() < cfg.fixed + 2 {
            return;
        }
        // Landmarks seen at least twice in the window, in first-seen order.
        let mut count: HashMap<u32, usize> = HashMap::new();
        let mut order: Vec<u32> = Vec::new();
        for r in records {
            for &(id, _) in &r.observations {
                if let Some(l) = self.map.of_track(id) {
                    let c = count.entry(l).or_insert(0);
                    if *c == 0 {
                        order.push(l);
                    }
                    *c += 1;
                }
            }
        }
        let mut local: HashMap<u32, usize> = HashMap::new();
        let mut points = Vec::new();
        let mut global = Vec::new();
        for &l in &order {
            if count[&l] >= 2 {
                local.insert(l, points.len());
                points.push(self.map.points[l as usize].position);
                global.push(l);
            }
        }
        if points.is_empty() {
            return;
        }
        let mut observations = Vec::new();
        let mut obs_track = Vec::new();
        for (c, r) in records.iter().enumerate() {
            for &(id, px) in &r.observations {
                if let Some(&p) = self.map.of_track(id).and_then(|l| local.get(&l)) {
                    observations.push(Observation {
                        camera: c,
                        point: p,
                        pixel: px,
                    });
                    obs_track.push(id);
                }
            }
        }
        let cameras: Vec<CameraFromWorld> = records.iter().map(|r| self.poses[r.index].inverse()).collect();
        let fixed_cameras = (0..cameras.len()).map(|c| c < cfg.fixed).collect();
        let mut problem = BundleProblem {
            cameras,
            points,
            observations,
            fixed_cameras,
            fixed_points: vec![],
        };
        let options = BaOptions {
            loss: RobustLoss::Huber(cfg.huber),
            max_iterations: cfg.max_iterations,
            outlier_threshold: self.config.localisation.ransac_threshold,
            ..BaOptions::default()
        };
        if std::env::var_os("MONOCLE_DEBUG").is_some() {
            let mut worst: Vec<(f64, usize, u64)> = problem
                .observations
                .iter()
                .zip(&obs_track)
                .filter_map(|(o, &id)| {
                    let e = monocle_geometry::triangulate::reprojection_error(
                        &self.camera,
                        &problem.cameras[o.camera],
                        &problem.points[o.point],
                        &o.pixel,
                    )?;
                    Some((e, o.camera, id))
                })
                .collect();
            worst.sort_by(|a, b| b.0.total_cmp(&a.0));
            eprintln!("worst {:?}", &worst[..worst.len().min(5)]);
        }
        let Ok(summary) = bundle_adjust(&mut problem, &self.camera, &options) else {
            return;
        };
        if std::env::var_os("MONOCLE_DEBUG").is_some() {
            eprintln!(
                "ba @{current}: {} kf {} pts {} obs rms {:.3} -> {:.3} outliers {} iters {} span {:.4} -> {:.4}",
                problem.cameras.len(),
                problem.points.len(),
                problem.observations.len(),
                summary.initial_rms,
                summary.final_rms,
                summary.num_outliers,
                summary.iterations,
                (problem.cameras[0].inverse().translation() - self.poses[records[records.len() - 1].index].translation()).norm(),
                (problem.cameras[0].inverse().translation() - problem.cameras[problem.cameras.len() - 1].inverse().translation()).norm(),
            );
        }
        if !(summary.final_cost <= summary.initial_cost) {
            return;
        }
        // world_new_from_world_old of each keyframe, applied to it and the frames after it.
        let first_free = records.get(cfg.fixed).map_or(current + 1, |r| r.index);
        let corrections: Vec<(usize, Pose<World, World>)> = records
            .iter()
            .zip(&problem.cameras)
            .map(|(r, cam)| (r.index, cam.inverse() * self.poses[r.index].inverse()))
            .collect();
        let mut k = 0;
        for f in first_free..=current {
            while k + 1 < corrections.len() && corrections[k + 1].0 <= f {
                k += 1;
            }
            self.poses[f] = corrections[k].1 * self.poses[f];
        }
        let mut outliers = vec![0usize; global.len()];
        let mut seen = vec![0usize; global.len()];
        let last = records.len() - 1;
        let mut detach = Vec::new();
        for ((o, &out), &id) in problem.observations.iter().zip(&summary.outliers).zip(&obs_track) {
            seen[o.point] += 1;
            if out {
                outliers[o.point] += 1;
                if o.camera == last {
                    detach.push(id);
                }
            }
        }
        for (p, &l) in global.iter().enumerate() {
            let mp = &mut self.map.points[l as usize];
            mp.position = problem.points[p];
            if 2 * outliers[p] > seen[p] {
                mp.bad = true;
                detach.push(mp.track);
            }
        }
        if !detach.is_empty() {
            detach.sort_unstable();
            let keep: Vec<bool> = self.tracks.id.iter().map(|id| detach.binary_search(id).is_err()).collect();
            self.tracks.retain(&keep);
        }
    }
}
