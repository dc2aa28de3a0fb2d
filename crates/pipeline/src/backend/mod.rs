//! The backend: the map, every pose, the keyframe window, localisation against the map,
//! triangulation and promotion of candidates, and bundle adjustment. It consumes the
//! frontend's observations (read-only) and returns poses and the changes it wants of the track
//! store ([`TrackChanges`]).

mod ba;
mod localise;
mod map;
mod mapping;
mod marginalisation;
mod self_calibration;
mod state;
mod triangulation;

use monocle_camera::{Camera, CameraModel};
use monocle_geometry::triangulate::parallax_angle;
use monocle_geometry::{Pose, WorldFromCamera};
use nalgebra::Point3;

pub(crate) use ba::{ba_options, build_problem};
pub use map::MapPoint;
pub(crate) use map::{FrameRecord, Map, Window};
pub(crate) use mapping::thin_keypoints;
pub(crate) use triangulation::{triangulate_checked, TriangulationLimits};

use crate::config::{BaConfig, KeyframeConfig, PipelineConfig};
use crate::frontend::{TrackChanges, Tracks, CANDIDATE};
use crate::support::pixel;
use monocle_geometry::depth::upper_median;

/// The map, the poses and the keyframe window.
#[derive(Debug)]
pub(crate) struct Backend {
    camera: Camera,
    /// Pixels per radian, for thresholds on bearings.
    focal: f64,
    /// Every frame's pose so far, refined in place by bundle adjustment.
    poses: Vec<WorldFromCamera>,
    map: Map,
    window: Window,
    /// Keyframes since the last windowed adjustment.
    keyframes_since_ba: usize,
    /// Keypoints when the last keyframe was recorded.
    keyframe_keypoints: usize,
    /// What the keyframes that left the window left on those in it.
    prior: Option<marginalisation::WindowPrior>,
    /// The windowed adjustment pending (`ba.schedule` other than `"keyframe"`).
    pending_ba: Option<ba::PendingBa>,
    /// Self-calibration of the radial k1 (`ba.self_calibrate`).
    self_calibration: Option<self_calibration::SelfCalibration>,
    /// The windowed adjustment's buffers, kept from one keyframe to the next.
    ba_workspace: monocle_optim::BaWorkspace,
    /// The first frame posed against the current map.
    map_start: usize,
}

impl Backend {
    pub fn new(camera: &Camera, config: &PipelineConfig) -> Self {
        Self {
            camera: camera.clone(),
            focal: camera.mean_focal(),
            poses: Vec::new(),
            map: Map::default(),
            window: Window::new(config.ba.window),
            keyframes_since_ba: 0,
            keyframe_keypoints: 0,
            prior: None,
            pending_ba: None,
            self_calibration: self_calibration::SelfCalibration::for_camera(camera, &config.ba),
            ba_workspace: Default::default(),
            map_start: 0,
        }
    }

    /// Constant-velocity prediction of frame `index` from the two before it.
    pub fn predict(&self, index: usize) -> WorldFromCamera {
        match index {
            0 => Pose::identity(),
            1 => self.poses[0],
            _ => {
                // The last motion applied once more.
                self.poses[index - 1].extrapolated_from(&self.poses[index - 2])
            }
        }
    }

    /// The pixel at which `pose` sees landmark `landmark`, if inside the image.
    pub fn project(
        &self,
        pose: &monocle_geometry::CameraFromWorld,
        landmark: u32,
    ) -> Option<[f32; 2]> {
        let x = pose.transform_point(&self.map.points[landmark as usize].position);
        let p = self.camera.project(&x)?;
        self.camera.contains(&p).then(|| [p.x as f32, p.y as f32])
    }

    /// Speed (translation per frame) over the last frames, if there are two.
    pub fn recent_speed(&self, index: usize) -> Option<f64> {
        (index >= 2).then(|| {
            (self.poses[index - 1].translation() - self.poses[index - 2].translation()).norm()
        })
    }

    /// Whether frame `index` (localised) enters the window: enough parallax or too few of the
    /// last keyframe's keypoints left, or too long since it.
    pub fn is_keyframe(&self, index: usize, tracks: &Tracks, cfg: &KeyframeConfig) -> bool {
        let Some(last) = self.window.records.back() else {
            return true;
        };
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
        for i in 0..tracks.len() {
            let l = tracks.landmark[i];
            if l == CANDIDATE || last.find(tracks.id[i]).is_none() {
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

    /// Pushes frame `index`'s observations of every track into the window: a keyframe. A full
    /// window first marginalises its oldest keyframe (with `ba.marginalise`).
    pub fn record_keyframe(&mut self, index: usize, tracks: &Tracks, cfg: &BaConfig) {
        if cfg.enabled && cfg.marginalise && self.window.records.len() >= self.window.capacity {
            self.marginalise_oldest(tracks, cfg);
        }
        self.keyframe_keypoints = tracks.count_landmarks();
        let observations = tracks
            .id
            .iter()
            .zip(&tracks.px)
            .map(|(&id, &p)| (id, pixel(p)))
            .collect();
        self.window.push(FrameRecord {
            index,
            observations,
        });
    }

    /// Starts a new map's window from the bootstrap's frames (every one a keyframe).
    pub fn start_window(&mut self, records: Vec<FrameRecord>, keypoints: usize) {
        self.clear_window();
        self.keyframe_keypoints = keypoints;
        for r in records {
            self.window.push(r);
        }
        self.keyframes_since_ba = 0;
    }

    /// Forgets the window and its prior (a new map).
    pub fn clear_window(&mut self) {
        self.window.records.clear();
        self.prior = None;
    }

    /// The keep mask that drops the tracks with these ids (sorted ascending).
    fn drop_ids(tracks: &Tracks, sorted_ids: &[u64]) -> TrackChanges {
        TrackChanges::keep(
            tracks
                .id
                .iter()
                .map(|id| sorted_ids.binary_search(id).is_err())
                .collect(),
        )
    }
}
