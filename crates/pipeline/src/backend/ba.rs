//! Bundle adjustment of recorded frames: one problem builder for the bootstrap's frames and
//! for the keyframe window, and the windowed adjustment with its policy. The oldest keyframes
//! of the window stay fixed (they hold the gauge and the scale); observations flagged as
//! outliers detach their keypoint, and landmarks that are mostly outliers are rejected.
//!
//! The adjustment runs on the keyframe and is applied at once (`ba.schedule = "keyframe"`),
//! at the start of the next frame before it reads the map (`"next-frame"`: the same
//! result), half on the keyframe and half there (`"split"`: the same result), or on a
//! thread of its own and is applied at the next keyframe (`"background"`): the frames
//! tracked meanwhile take their keyframe's correction, and no landmark is born in between
//! (mapping happens on keyframes, after the result is applied).

use monocle_geometry::{CameraFromWorld, Pose, World};
use monocle_optim::{
    bundle_adjust, bundle_adjust_in, BaOptions, BaRun, BaSummary, BundleProblem, Observation,
    OptimError, RobustLoss,
};
use nalgebra::Point3;

use super::{Backend, FrameRecord};
use crate::config::{BaConfig, BaSchedule};
use crate::frontend::{TrackChanges, Tracks};

/// A bundle-adjustment problem over recorded frames, and how to map it back.
#[derive(Debug)]
pub(crate) struct BaJob {
    pub problem: BundleProblem,
    /// The caller's key of each point (a landmark index, or a bootstrap corner).
    pub keys: Vec<u32>,
    /// Track id of each observation.
    pub tracks: Vec<u64>,
}

/// A windowed adjustment built on a keyframe and not yet applied, and how to apply its
/// result.
#[derive(Debug)]
pub(crate) struct PendingBa {
    solver: PendingSolver,
    job: BaJob,
    frames: Vec<usize>,
    fixed: usize,
}

/// Where a pending adjustment is solved.
#[derive(Debug)]
enum PendingSolver {
    /// On a thread of its own, which holds the job's problem and hands it back.
    Thread(std::thread::JoinHandle<(BundleProblem, Result<BaSummary, OptimError>)>),
    /// On the tracking thread when it lands, with these settings.
    Later(BaOptions),
    /// Begun on the tracking thread, its remaining iterations when it lands.
    Begun(Box<BaRun>, BaOptions),
}

/// The LM settings of bundle adjustment in the pipeline.
pub(crate) fn ba_options(cfg: &BaConfig, outlier_threshold: f64) -> BaOptions {
    BaOptions {
        loss: RobustLoss::Huber(cfg.huber),
        max_iterations: cfg.max_iterations,
        outlier_threshold,
        ..BaOptions::default()
    }
}

/// The problem over `records` seen from `cameras` (one per record), with the points that
/// `point_of` knows (track id → key and position) seen at least twice, in first-seen order;
/// observations in record order. Keys are dense indices (landmarks, a bootstrap's corners):
/// the bookkeeping is sized by the largest. `None` when no point qualifies.
pub(crate) fn build_problem<'a>(
    records: impl Iterator<Item = &'a FrameRecord>,
    cameras: Vec<CameraFromWorld>,
    fixed_cameras: Vec<bool>,
    point_of: impl Fn(u64) -> Option<(u32, Point3<f64>)>,
) -> Option<BaJob> {
    // Keys are landmark indices: dense, so counts and local indices live in vectors.
    let mut seen = Vec::new();
    let mut count: Vec<u32> = Vec::new();
    let mut order: Vec<(u32, Point3<f64>)> = Vec::new();
    for (c, r) in records.enumerate() {
        for &(id, px) in &r.observations {
            if let Some((key, position)) = point_of(id) {
                let k = key as usize;
                if k >= count.len() {
                    count.resize(k + 1, 0);
                }
                if count[k] == 0 {
                    order.push((key, position));
                }
                count[k] += 1;
                seen.push((c, key, id, px));
            }
        }
    }
    const NOT_ADJUSTED: usize = usize::MAX;
    let mut local = vec![NOT_ADJUSTED; count.len()];
    let mut points = Vec::new();
    let mut keys = Vec::new();
    for &(key, position) in &order {
        if count[key as usize] >= 2 {
            local[key as usize] = points.len();
            points.push(position);
            keys.push(key);
        }
    }
    if points.is_empty() {
        return None;
    }
    let mut observations = Vec::with_capacity(seen.len());
    let mut tracks = Vec::with_capacity(seen.len());
    for (c, key, id, px) in seen {
        let p = local[key as usize];
        if p != NOT_ADJUSTED {
            observations.push(Observation {
                camera: c,
                point: p,
                pixel: px,
            });
            tracks.push(id);
        }
    }
    Some(BaJob {
        problem: BundleProblem {
            cameras,
            points,
            observations,
            fixed_cameras,
            fixed_points: vec![],
            prior: None,
        },
        keys,
        tracks,
    })
}

/// A landmark is rejected when more than this fraction of its observations in the window are
/// outliers: one bad observation is a bad track, a majority is a bad point.
const MAX_OUTLIER_FRACTION: f64 = 0.5;

impl Backend {
    /// The problem over the window's keyframes at their current poses (`fixed` per keyframe),
    /// with the landmarks bundle adjustment may move and the prior, if any; and the frame of
    /// each keyframe. `None` when no landmark is seen twice.
    pub(crate) fn window_problem(&self, fixed: Vec<bool>) -> Option<(BaJob, Vec<usize>)> {
        let records = &self.window.records;
        let frames: Vec<usize> = records.iter().map(|r| r.index).collect();
        let cameras = frames.iter().map(|&f| self.poses[f].inverse()).collect();
        let map = &self.map;
        let mut job = build_problem(records.iter(), cameras, fixed, |id| {
            map.adjustable(id)
                .map(|l| (l, map.points[l as usize].position))
        })?;
        job.problem.prior = self.prior.as_ref().and_then(|p| p.for_window(&frames));
        Some((job, frames))
    }

    /// Adjusts the window and applies the result; `current` is the frame just processed.
    /// Returns the changes of the track store (keypoints detached by outliers).
    pub fn windowed_ba(
        &mut self,
        current: usize,
        tracks: &Tracks,
        cfg: &BaConfig,
    ) -> Result<TrackChanges, OptimError> {
        let records = &self.window.records;
        if records.len() < cfg.fixed + 2 {
            return Ok(TrackChanges::default());
        }
        // The oldest keyframes hold the gauge; the prior ties the window to the keyframes
        // that left it. (Holding fewer, 3 or 5, or a longer window, 40–80, is as accurate
        // and no more; docs/pipeline.md.)
        let fixed = (0..records.len()).map(|c| c < cfg.fixed).collect();
        let Some((mut job, frames)) = self.window_problem(fixed) else {
            return Ok(TrackChanges::default());
        };
        let options = ba_options(cfg, cfg.outlier_threshold);
        let solver = match cfg.schedule {
            BaSchedule::Keyframe => None,
            BaSchedule::NextFrame => Some(PendingSolver::Later(options)),
            BaSchedule::Split => {
                let ws = &mut self.ba_workspace;
                let camera = std::slice::from_ref(&self.camera);
                let mut run = BaRun::start(&job.problem, camera, &options, ws)?;
                for _ in 0..options.max_iterations.div_ceil(2) {
                    run.iterate(&mut job.problem, camera, &options, ws);
                }
                Some(PendingSolver::Begun(Box::new(run), options))
            }
            BaSchedule::Background => {
                let camera = self.camera.clone();
                let mut problem = std::mem::take(&mut job.problem);
                Some(PendingSolver::Thread(std::thread::spawn(move || {
                    // On a pool of its own: every worker of the frames' pool may be waiting
                    // for an adjustment (`finish_ba`), with none left to help this one.
                    let summary = match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
                        Ok(pool) => pool.install(|| bundle_adjust(&mut problem, &camera, &options)),
                        Err(_) => bundle_adjust(&mut problem, &camera, &options),
                    };
                    (problem, summary)
                })))
            }
        };
        if let Some(solver) = solver {
            self.pending_ba = Some(PendingBa {
                solver,
                job,
                frames,
                fixed: cfg.fixed,
            });
            return Ok(TrackChanges::default());
        }
        let summary = bundle_adjust_in(
            &mut job.problem,
            &self.camera,
            &options,
            &mut self.ba_workspace,
        )?;
        Ok(self.apply_ba(&job, &frames, cfg.fixed, &summary, current, tracks))
    }

    /// Whether an adjustment is pending (`ba.schedule` other than `"keyframe"`).
    pub fn ba_in_flight(&self) -> bool {
        self.pending_ba.is_some()
    }

    /// Whether an adjustment waits to be solved (or finished) on the tracking thread at the
    /// start of the next frame (`ba.schedule = "next-frame"` or `"split"`).
    pub fn ba_deferred(&self) -> bool {
        self.pending_ba
            .as_ref()
            .is_some_and(|p| matches!(p.solver, PendingSolver::Later(_) | PendingSolver::Begun(..)))
    }

    /// Solves (or waits for) the pending adjustment, if any, and applies it to every frame
    /// up to `current`; returns the changes of the track store, as [`Self::windowed_ba`].
    pub fn finish_ba(
        &mut self,
        current: usize,
        tracks: &Tracks,
    ) -> Result<TrackChanges, OptimError> {
        let Some(mut pending) = self.pending_ba.take() else {
            return Ok(TrackChanges::default());
        };
        let summary = match pending.solver {
            PendingSolver::Thread(worker) => {
                let summary;
                (pending.job.problem, summary) = match worker.join() {
                    Ok(done) => done,
                    // A panic in the adjustment is a bug: raise it here, where it would have
                    // been.
                    Err(panic) => std::panic::resume_unwind(panic),
                };
                summary
            }
            PendingSolver::Later(options) => bundle_adjust_in(
                &mut pending.job.problem,
                &self.camera,
                &options,
                &mut self.ba_workspace,
            ),
            PendingSolver::Begun(mut run, options) => {
                let camera = std::slice::from_ref(&self.camera);
                let problem = &mut pending.job.problem;
                while run.iterate(problem, camera, &options, &mut self.ba_workspace) {}
                Ok(run.finish(problem, camera, &options))
            }
        };
        Ok(self.apply_ba(
            &pending.job,
            &pending.frames,
            pending.fixed,
            &summary?,
            current,
            tracks,
        ))
    }

    fn apply_ba(
        &mut self,
        job: &BaJob,
        frames: &[usize],
        fixed: usize,
        summary: &BaSummary,
        current: usize,
        tracks: &Tracks,
    ) -> TrackChanges {
        tracing::debug!(
            frame = current,
            keyframes = frames.len(),
            points = job.keys.len(),
            observations = job.problem.observations.len(),
            rms_before = summary.initial_rms,
            rms_after = summary.final_rms,
            outliers = summary.num_outliers,
            "windowed BA"
        );
        if !(summary.final_cost <= summary.initial_cost) {
            return TrackChanges::default();
        }
        // world_new_from_world_old of each keyframe, applied to the frames after it up to the
        // next keyframe (the last one's up to `current`). A keyframe takes its adjusted pose
        // as it is: composing its correction with its old pose instead would multiply that
        // pose's rotation by its own transpose, which doubles any departure from
        // orthonormality at every adjustment (a keyframe is adjusted `window − fixed` times:
        // past about 28, rounding errors grew into a visibly sheared, diverging chain).
        let first_free = frames.get(fixed).map_or(current + 1, |&f| f);
        let corrections: Vec<(usize, Pose<World, World>)> = frames
            .iter()
            .zip(&job.problem.cameras)
            .map(|(&f, cam)| (f, cam.inverse() * self.poses[f].inverse()))
            .collect();
        let mut k = 0;
        for f in first_free..=current.min(self.poses.len() - 1) {
            while k + 1 < corrections.len() && corrections[k + 1].0 <= f {
                k += 1;
            }
            self.poses[f] = if corrections[k].0 == f {
                job.problem.cameras[k].inverse()
            } else {
                corrections[k].1 * self.poses[f]
            };
        }
        if let Some(settings) = &mut self.self_calibration {
            if let Some(camera) =
                settings.update(&self.camera, &job.problem, &mut self.ba_workspace)
            {
                if camera != self.camera {
                    tracing::debug!(frame = current, camera = %camera.describe(), "self-calibrated");
                    self.camera = camera;
                }
            }
        }
        let mut outliers = vec![0usize; job.keys.len()];
        let mut seen = vec![0usize; job.keys.len()];
        let last = frames.len() - 1;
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
        for (p, &l) in job.keys.iter().enumerate() {
            let mp = &mut self.map.points[l as usize];
            mp.position = job.problem.points[p];
            if outliers[p] as f64 > MAX_OUTLIER_FRACTION * seen[p] as f64 {
                mp.bad = true;
                detach.push(mp.track);
            }
        }
        if detach.is_empty() {
            return TrackChanges::default();
        }
        detach.sort_unstable();
        Self::drop_ids(tracks, &detach)
    }
}
