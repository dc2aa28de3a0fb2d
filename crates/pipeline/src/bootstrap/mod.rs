//! Bootstrap with automatic keyframe selection (the VAMR mini-project's initialisation):
//! corners of a reference frame are tracked through every following frame; once the two-view
//! geometry is well conditioned (baseline / median depth above a threshold, a wider one while
//! the reference keeps most of its corners; enough inliers that triangulate sanely), the map
//! is initialised. Until then each frame gets the pure
//! rotation from the reference. A reference that loses its corners or waits too long is
//! replaced by the current frame.
//!
//! The corners live in the frontend's track store as candidates; the bootstrap keeps their
//! pixel in every frame since the reference.

mod backfill;
mod initialise;
mod two_view;

use std::time::Instant;

use monocle_geometry::ransac::Estimator;
use monocle_geometry::rotation::{estimate_rotation, RotationEstimator};
use monocle_geometry::{Pose, WorldFromCamera};
use nalgebra::Vector3;

use crate::context::Step;
use crate::frame::{FrameResult, FrameStatus, Stage};
use crate::frontend::Prediction;
use crate::support::retain_by;
use monocle_geometry::depth::upper_median;

/// What a bootstrap frame found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// Not enough parallax yet.
    Waiting,
    /// The reference lost its corners or waited too long; this frame is the new reference.
    NewReference {
        /// The reference given up.
        old_reference: usize,
    },
    /// The map was initialised on this frame.
    Initialised,
}

/// The bootstrap's state: a reference frame and its corners' pixels since.
#[derive(Debug, Clone)]
pub(crate) struct Bootstrap {
    /// Index of the reference frame.
    ref_index: usize,
    /// Its pose.
    ref_pose: WorldFromCamera,
    /// `history[k][i]`: pixel of corner `i` (the frontend's track `i`) in frame
    /// `ref_index + k`. Empty before the reference is seeded.
    history: Vec<Vec<[f32; 2]>>,
    /// How many corners the reference was seeded with.
    seeded: usize,
    /// The frames since the bootstrap began, for the backfill.
    backlog: backfill::Backlog,
}

impl Bootstrap {
    /// A bootstrap whose reference will be the next frame, at the origin.
    pub fn first() -> Self {
        Self {
            ref_index: 0,
            ref_pose: Pose::identity(),
            history: Vec::new(),
            seeded: 0,
            backlog: backfill::Backlog::default(),
        }
    }

    /// A bootstrap with frame `step.index` (already posed at `pose`) as the reference: every
    /// track and the window are dropped, and the reference corners detected.
    pub fn begin(step: &mut Step, pose: WorldFromCamera, result: &mut FrameResult) -> Self {
        step.backend.clear_window();
        let mut b = Self {
            ref_index: step.index,
            ref_pose: pose,
            history: Vec::new(),
            seeded: 0,
            backlog: backfill::Backlog::default(),
        };
        b.seed(step, result);
        b
    }

    /// Takes the current frame as the reference and detects its corners.
    fn seed(&mut self, step: &mut Step, result: &mut FrameResult) {
        self.ref_index = step.index;
        self.history.clear();
        step.frontend.clear();
        if let Err(e) = step.frontend.detect(step.image, step.index, None) {
            result.fail(Stage::Detection, &e);
        }
        self.history.push(step.frontend.tracks().px.clone());
        self.seeded = step.frontend.tracks().len();
        self.remember(step);
    }

    /// Keeps the frame's image for the backfill.
    fn remember(&mut self, step: &Step) {
        let keep = step.config.bootstrap.backfill_frames;
        self.backlog
            .push(step.index, step.image, self.ref_index, keep);
    }

    /// One frame: the rotation from the reference as its pose and, when the parallax can
    /// suffice, the two-view initialisation. `speed`: re-initialising after a loss, the
    /// translation per frame of before it (frames keep that velocity, so the trajectory does
    /// not stall, and the new map is scaled by it).
    pub fn step(&mut self, step: &mut Step, speed: Option<f64>) -> (FrameResult, Outcome) {
        let config = step.config;
        let cfg = &config.bootstrap;
        let mut result = FrameResult::new(step.index, self.ref_pose, FrameStatus::Bootstrapping);
        if self.history.is_empty() {
            self.seed(step, &mut result);
            step.backend.push_pose(result.pose);
            return (result, Outcome::Waiting);
        }
        // Track the corners into this frame.
        let t0 = Instant::now();
        if let Err(e) = step.frontend.track(Prediction::Stationary) {
            result.fail(Stage::Tracking, &e);
        }
        for row in &mut self.history {
            retain_by(row, step.frontend.kept());
        }
        let tracks = step.frontend.tracks();
        self.history.push(tracks.px.clone());
        step.times.tracking = t0.elapsed();
        self.remember(step);
        result.tracked = tracks.len();

        // The pure rotation from the reference: this frame's pose until initialisation.
        let t1 = Instant::now();
        let k = self.history.len() - 1;
        if speed.is_some() {
            result.pose = step.backend.predict(step.index);
        }
        let (f1, f2) = (&tracks.first_bearing, &tracks.bearing);
        let focal = step.backend.focal();
        let mut parallax = 0.0;
        if let Ok(rot) = estimate_rotation(f1, f2, focal, &cfg.ransac(), step.rng) {
            // world_from_ref · ref_from_current.
            let ref_from_current: Pose<monocle_geometry::Camera, monocle_geometry::Camera> =
                Pose::from_parts(rot.rotation.inverse(), Vector3::zeros());
            let rotated: WorldFromCamera = self.ref_pose * ref_from_current.cast();
            result.pose = Pose::from_parts(*rotated.rotation(), *result.pose.translation());
            // Median rotation-compensated displacement, pixels: the parallax available.
            let est = RotationEstimator { f1, f2, focal };
            let mut r: Vec<f64> = (0..f2.len())
                .map(|i| est.residual(&rot.rotation, i))
                .collect();
            parallax = upper_median(&mut r).unwrap_or(0.0);
        }
        let worth_trying = parallax > cfg.min_parallax_fraction * cfg.min_baseline_ratio * focal;
        let two_view = if worth_trying && f2.len() >= cfg.min_inliers {
            let kept = f2.len() as f64 / self.seeded.max(1) as f64;
            let required = cfg.required_baseline_ratio(kept);
            two_view::two_view(
                step.backend.camera(),
                focal,
                cfg,
                required,
                tracks,
                step.rng,
            )
        } else {
            None
        };
        step.times.localisation = t1.elapsed();
        step.backend.push_pose(result.pose);
        if let Some(tv) = two_view {
            let t2 = Instant::now();
            self.initialise(step, tv, speed, &mut result);
            step.times.mapping = t2.elapsed();
            return (result, Outcome::Initialised);
        }
        if result.tracked < cfg.min_inliers || k >= cfg.max_frames {
            // Start over from this frame, at the pose just estimated.
            let old_reference = self.ref_index;
            self.ref_pose = result.pose;
            self.seed(step, &mut result);
            return (result, Outcome::NewReference { old_reference });
        }
        (result, Outcome::Waiting)
    }
}
