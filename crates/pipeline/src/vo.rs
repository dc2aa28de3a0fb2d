//! The streaming pipeline: one call per frame, the Markov state S = (P, X, C, F, T) inside.

use std::time::Instant;

use image::GrayImage;
use monocle_camera::{Camera, CameraModel};
use monocle_features::detect::DetectWorkspace;
use monocle_features::{GridParams, Response, ResponseParams};
use monocle_geometry::ransac::RansacParams;
use monocle_geometry::{CameraFromWorld, Pose, WorldFromCamera};
use monocle_tracking::{KltParams, Pyramid, Track};
use nalgebra::{Point2, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::bootstrap::Bootstrap;
use crate::config::{Equalize, PipelineConfig};
use crate::error::PipelineError;
use crate::frame::{FrameResult, FrameStatus, StageTimes};
use crate::map::{FrameRecord, Map, MapPoint, Window};
use crate::tracks::{pixel, upper_median, Tracks};

/// One current track, for display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackView {
    /// Pixel in the current frame.
    pub pixel: Point2<f64>,
    /// Pixel in the previous frame (equal to `pixel` for a track born on this frame).
    pub previous: Point2<f64>,
    /// The keypoint's landmark; `None` for a candidate.
    pub landmark: Option<Point3<f64>>,
}

/// Where the pipeline is.
#[derive(Debug)]
pub(crate) enum Mode {
    /// Looking for a second keyframe.
    Bootstrapping(Box<Bootstrap>),
    /// Localising against the map.
    Tracking,
}

/// Monocular visual odometry over a stream of frames from one camera.
///
/// ```no_run
/// # fn frames() -> Vec<image::GrayImage> { vec![] }
/// use monocle_camera::{Camera, Intrinsics};
/// use monocle_pipeline::{PipelineConfig, VisualOdometry};
/// let camera = Camera::pinhole(640, 480, Intrinsics::new(480.0, 480.0, 320.0, 240.0)?)?;
/// let mut vo = VisualOdometry::new(camera, PipelineConfig::default())?;
/// for image in frames() {
///     let result = vo.process(&image)?;
///     println!("{} {:?}", result.index, result.pose.translation());
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct VisualOdometry {
    pub(crate) config: PipelineConfig,
    pub(crate) camera: Camera,
    /// Pixels per radian, for thresholds on bearings.
    pub(crate) focal: f64,
    pub(crate) klt: KltParams,
    pub(crate) grid: GridParams,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) previous: Pyramid,
    pub(crate) current: Pyramid,
    pub(crate) detect_ws: DetectWorkspace,
    /// Every frame's pose so far, refined in place by bundle adjustment.
    pub(crate) poses: Vec<WorldFromCamera>,
    pub(crate) mode: Mode,
    pub(crate) tracks: Tracks,
    pub(crate) map: Map,
    pub(crate) window: Window,
    pub(crate) next_id: u64,
    pub(crate) keyframes_since_ba: usize,
    /// Keypoints when the last keyframe was recorded.
    pub(crate) keyframe_keypoints: usize,
    pub(crate) reinitialisations: usize,
    // Per-frame scratch, reused.
    pub(crate) klt_out: Vec<Track>,
    pub(crate) guesses: Vec<[f32; 2]>,
}

impl VisualOdometry {
    /// A pipeline for `camera` with `config` (validated here).
    pub fn new(camera: Camera, config: PipelineConfig) -> Result<Self, PipelineError> {
        config.validate()?;
        if camera.width() < 64 || camera.height() < 64 {
            return Err(PipelineError::ImageTooSmall(
                camera.width(),
                camera.height(),
            ));
        }
        let k = camera.intrinsics();
        let t = &config.tracking;
        let klt = KltParams {
            window: t.window,
            levels: t.levels,
            max_iterations: t.max_iterations,
            epsilon: t.epsilon,
            max_forward_backward: Some(t.max_forward_backward),
            backward_levels: t.backward_levels,
            ..KltParams::default()
        };
        let f = &config.features;
        let grid = GridParams {
            rows: f.rows,
            cols: f.cols,
            per_cell: f.per_cell,
            nms_radius: f.nms_radius,
            min_quality: f.min_quality,
            min_distance: f.min_distance,
            response: ResponseParams {
                response: Response::Harris { kappa: f.kappa },
                ..ResponseParams::default()
            },
            ..GridParams::default()
        };
        let window = Window {
            capacity: config.ba.window,
            ..Window::default()
        };
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            focal: 0.5 * (k.fx + k.fy),
            klt,
            grid,
            previous: Pyramid::default(),
            current: Pyramid::default(),
            detect_ws: DetectWorkspace::default(),
            poses: Vec::new(),
            mode: Mode::Bootstrapping(Box::new(Bootstrap::start(0, Pose::identity(), None))),
            tracks: Tracks::default(),
            map: Map::default(),
            window,
            next_id: 0,
            keyframes_since_ba: 0,
            keyframe_keypoints: 0,
            reinitialisations: 0,
            klt_out: Vec::new(),
            guesses: Vec::new(),
            config,
            camera,
        })
    }

    /// Processes the next frame: its pose (world = first camera) and the state's counters.
    /// Errors only for a frame of the wrong size; a frame that cannot be localised is reported
    /// as [`FrameStatus::Lost`] and the pipeline re-initialises by itself.
    pub fn process(&mut self, image: &GrayImage) -> Result<FrameResult, PipelineError> {
        let start = Instant::now();
        let index = self.poses.len();
        if image.width() != self.camera.width() || image.height() != self.camera.height() {
            return Err(PipelineError::ImageSize {
                index,
                got_w: image.width(),
                got_h: image.height(),
                want_w: self.camera.width(),
                want_h: self.camera.height(),
            });
        }
        let mut times = StageTimes::default();
        std::mem::swap(&mut self.previous, &mut self.current);
        let equalized;
        let image = match self.config.features.equalize {
            Equalize::None => image,
            Equalize::Global => {
                equalized = monocle_features::equalize::equalize_histogram(image);
                &equalized
            }
            Equalize::Clahe => {
                equalized = monocle_features::equalize::clahe(image, 8, 8, 2.0);
                &equalized
            }
        };
        self.current
            .rebuild(image, self.config.tracking.levels as usize);
        times.pyramid = start.elapsed();
        let mut result = match std::mem::replace(&mut self.mode, Mode::Tracking) {
            Mode::Bootstrapping(mut b) => {
                let r = self.bootstrap_step(&mut b, index, image, &mut times);
                if r.status != FrameStatus::Initialised {
                    self.mode = Mode::Bootstrapping(b);
                }
                r
            }
            Mode::Tracking => self.tracking_step(index, image, &mut times),
        };
        times.total = start.elapsed();
        result.times = times;
        Ok(result)
    }

    /// Every frame's pose so far (camera-to-world, world = first camera), including the
    /// refinements of bundle adjustment after the frame was reported.
    pub fn trajectory(&self) -> &[WorldFromCamera] {
        &self.poses
    }

    /// Every landmark triangulated so far that bundle adjustment did not reject.
    pub fn landmarks(&self) -> impl Iterator<Item = &MapPoint> {
        self.map.points.iter().filter(|p| !p.bad)
    }

    /// The current tracks, for display: pixel, pixel in the previous frame, and the
    /// landmark for keypoints (`None` for candidates).
    pub fn tracks(&self) -> impl Iterator<Item = TrackView> + '_ {
        (0..self.tracks.len()).map(move |i| {
            let p = self.tracks.px[i];
            let f = self.tracks.flow[i];
            let l = self.tracks.landmark[i];
            TrackView {
                pixel: pixel(p),
                previous: pixel([p[0] - f[0], p[1] - f[1]]),
                landmark: (l != crate::tracks::CANDIDATE)
                    .then(|| self.map.points[l as usize].position),
            }
        })
    }

    /// How many times tracking was lost and the map re-initialised.
    pub fn reinitialisations(&self) -> usize {
        self.reinitialisations
    }

    /// The configuration in use.
    pub fn config(&self) -> &PipelineConfig {
        &self.config
    }

    /// The unit bearing of a track's pixel, if the camera model covers it.
    pub(crate) fn bearing(&self, px: [f32; 2]) -> Option<Vector3<f64>> {
        self.bearing_at(&pixel(px))
    }

    /// The unit bearing of a pixel, if the camera model covers it.
    pub(crate) fn bearing_at(&self, px: &Point2<f64>) -> Option<Vector3<f64>> {
        self.camera.unproject(px).map(|b| b.into_inner())
    }

    pub(crate) fn new_id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id - 1
    }

    /// Constant-velocity prediction of frame `index` from the two before it.
    pub(crate) fn predict(&self, index: usize) -> WorldFromCamera {
        match index {
            0 => Pose::identity(),
            1 => self.poses[0],
            _ => {
                let (a, b) = (self.poses[index - 2], self.poses[index - 1]);
                // world_from_b · (a_from_b): the last motion applied once more.
                b * (a.inverse() * b)
            }
        }
    }

    /// Speed (translation per frame) over the last frames, if there are two.
    pub(crate) fn recent_speed(&self, index: usize) -> Option<f64> {
        (index >= 2).then(|| {
            (self.poses[index - 1].translation() - self.poses[index - 2].translation()).norm()
        })
    }

    pub(crate) fn ransac(&self, threshold: f64, max_iterations: usize) -> RansacParams {
        RansacParams {
            threshold,
            confidence: 0.999,
            max_iterations,
            min_iterations: 20,
            local_optimisation: true,
        }
    }

    /// Pushes this frame's observations of every track into the window: a keyframe.
    pub(crate) fn record_frame(&mut self, index: usize) {
        self.keyframe_keypoints = self.tracks.count_landmarks();
        let observations = self
            .tracks
            .id
            .iter()
            .zip(&self.tracks.px)
            .map(|(&id, &p)| (id, pixel(p)))
            .collect();
        self.window.push(FrameRecord {
            index,
            observations,
        });
    }

    /// One KLT step of every track from the previous pyramid to the current one, seeded by
    /// `guesses` (one per track); lost tracks are removed.
    pub(crate) fn track_all(&mut self) -> usize {
        let points = std::mem::take(&mut self.tracks.px);
        let ok = monocle_tracking::track_into(
            &self.previous,
            &self.current,
            &points,
            Some(&self.guesses),
            &self.klt,
            &mut self.klt_out,
        )
        .is_ok();
        self.tracks.px = points;
        if !ok {
            self.tracks.clear();
            return 0;
        }
        let mut keep = vec![false; self.tracks.len()];
        for (i, t) in self.klt_out.iter().enumerate() {
            if t.status == monocle_tracking::TrackStatus::Tracked
                && self.bearing(t.position).is_some()
            {
                let old = self.tracks.px[i];
                self.tracks.flow[i] = [t.position[0] - old[0], t.position[1] - old[1]];
                self.tracks.px[i] = t.position;
                self.tracks.age[i] += 1;
                keep[i] = true;
            }
        }
        self.tracks.retain(&keep);
        self.tracks.len()
    }

    /// Detects new candidates away from the tracked points (up to the candidate cap).
    pub(crate) fn detect_candidates(&mut self, index: usize, image: &GrayImage) -> usize {
        let budget = self
            .config
            .mapping
            .max_candidates
            .saturating_sub(self.tracks.len() - self.tracks.count_landmarks());
        if budget == 0 {
            return 0;
        }
        let mut corners = Vec::new();
        if monocle_features::detect::detect_grid_into(
            image,
            None,
            &self.tracks.px,
            &self.grid,
            &mut self.detect_ws,
            &mut corners,
        )
        .is_err()
        {
            return 0;
        }
        // Strongest first across cells, so that a tight budget keeps the best corners.
        corners.sort_by(|a, b| b.score.total_cmp(&a.score));
        let mut added = 0;
        for c in corners {
            if added == budget {
                break;
            }
            let px = [c.x, c.y];
            if let Some(f) = self.bearing(px) {
                let id = self.new_id();
                self.tracks.push(id, px, index, f, crate::tracks::CANDIDATE);
                added += 1;
            }
        }
        added
    }

    /// Median depth of `points` in `pose` (0 when empty).
    pub(crate) fn median_depth_of<'a>(
        pose: &CameraFromWorld,
        points: impl Iterator<Item = &'a Point3<f64>>,
    ) -> f64 {
        let mut d: Vec<f64> = points
            .map(|p| pose.transform_point(p).z)
            .filter(|z| *z > 0.0)
            .collect();
        upper_median(&mut d).unwrap_or(0.0)
    }
}
