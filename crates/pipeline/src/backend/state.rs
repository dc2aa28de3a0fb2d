//! What the steps read of the backend's state, and the few ways they change it: a frame's pose
//! set, a landmark added, the world moved, the windowed adjustment run when it is due. Every
//! other change is the backend's own (localisation, mapping, adjustment, marginalisation).

use std::ops::Range;

use monocle_camera::Camera;
use monocle_geometry::{Pose, World, WorldFromCamera};
use monocle_optim::OptimError;
use nalgebra::Point3;

use super::{Backend, MapPoint};
use crate::config::BaConfig;
use crate::frontend::{TrackChanges, Tracks};

impl Backend {
    /// The camera (self-calibration may refine its lens).
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Pixels per radian, for thresholds on bearings.
    pub fn focal(&self) -> f64 {
        self.focal
    }

    /// Every frame's pose so far, as bundle adjustment has refined them.
    pub fn poses(&self) -> &[WorldFromCamera] {
        &self.poses
    }

    /// Frames posed so far: the index the next frame gets.
    pub fn frames(&self) -> usize {
        self.poses.len()
    }

    /// Poses the next frame.
    pub fn push_pose(&mut self, pose: WorldFromCamera) {
        self.poses.push(pose);
    }

    /// Poses frame `index` again (localised against an adjusted map, initialised, backfilled).
    pub fn set_pose(&mut self, index: usize, pose: WorldFromCamera) {
        self.poses[index] = pose;
    }

    /// The first frame posed against the current map: its bootstrap's reference, or the
    /// earliest frame the backfill posed before it. After a loss, the frames from the loss to
    /// it kept the poses extrapolated for them.
    pub fn map_start(&self) -> usize {
        self.map_start
    }

    /// The current map was initialised from reference frame `reference`.
    pub fn begin_map(&mut self, reference: usize) {
        self.map_start = reference;
    }

    /// Every landmark, rejected ones included (indexed by landmark id).
    pub fn landmarks(&self) -> &[MapPoint] {
        &self.map.points
    }

    /// A new landmark at `position`, triangulated from track `track`; its id.
    pub fn add_landmark(&mut self, position: Point3<f64>, track: u64) -> u32 {
        self.map.push(position, track)
    }

    /// Moves the frames from `first_frame` on and the landmarks `landmarks` by `anchor` (the
    /// world they were posed in, seen from the one they belong to).
    pub fn move_world(
        &mut self,
        first_frame: usize,
        landmarks: Range<usize>,
        anchor: Pose<World, World>,
    ) {
        self.map_start = self.map_start.min(first_frame);
        for pose in &mut self.poses[first_frame..] {
            *pose = anchor * *pose;
        }
        for point in &mut self.map.points[landmarks] {
            point.position = anchor.transform_point(&point.position);
        }
    }

    /// Counts keyframe `index` and, every `ba.period` keyframes (when `ba.enabled`), adjusts
    /// the window: `None` when no adjustment was due, else its changes of the track store.
    pub fn adjust_if_due(
        &mut self,
        index: usize,
        tracks: &Tracks,
        cfg: &BaConfig,
    ) -> Option<Result<TrackChanges, OptimError>> {
        self.keyframes_since_ba += 1;
        if !cfg.enabled || self.keyframes_since_ba < cfg.period {
            return None;
        }
        self.keyframes_since_ba = 0;
        Some(self.windowed_ba(index, tracks, cfg))
    }
}
