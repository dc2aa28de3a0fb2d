//! [`VisualOdometry`]: the streaming pipeline, one call per frame. It owns the frontend, the
//! backend and the state machine, and hands each frame to the current state's step.

use std::time::Instant;

use image::GrayImage;
use monocle_camera::Camera;
use nalgebra::{Point2, Point3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::backend::{Backend, MapPoint};
use crate::config::PipelineConfig;
use crate::context::Step;
use crate::error::PipelineError;
use crate::frame::{FrameResult, StageTimes};
use crate::frontend::{binary_mask, Frontend, CANDIDATE};
use crate::memory::Memory;
use crate::relocalise::bootstrap_or_resume;
use crate::state::State;
use crate::support::pixel;
use crate::WorldFromCamera;

/// Images smaller than this on either side leave no room for the tracker's pyramid and window.
const MIN_IMAGE_SIDE: u32 = 64;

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
    config: PipelineConfig,
    camera: Camera,
    rng: ChaCha8Rng,
    frontend: Frontend,
    backend: Backend,
    state: State,
    reinitialisations: usize,
    /// Loop closure (`[loop_closure] enabled`).
    memory: Option<Memory>,
}

impl VisualOdometry {
    /// A pipeline for `camera` with `config` (validated here).
    pub fn new(camera: Camera, config: PipelineConfig) -> Result<Self, PipelineError> {
        Self::with_mask(camera, config, None)
    }

    /// A pipeline whose corners and tracks stay on the white pixels of `mask` (what the camera
    /// sees of the robot carrying it, a watermark, a windscreen's edge are black): black
    /// pixels (below 128) never yield a corner, and a track that moves onto one is dropped.
    /// The mask is the camera's size; one that keeps less than a hundredth of the image is an
    /// error. The camera model's own valid region applies on top of it, as without a mask.
    pub fn with_mask(
        camera: Camera,
        config: PipelineConfig,
        mask: Option<&GrayImage>,
    ) -> Result<Self, PipelineError> {
        config.validate()?;
        if camera.width() < MIN_IMAGE_SIDE || camera.height() < MIN_IMAGE_SIDE {
            return Err(PipelineError::ImageTooSmall(
                camera.width(),
                camera.height(),
            ));
        }
        config.validate_for_image(camera.width(), camera.height())?;
        let mask = mask.map(|m| binary_mask(&camera, m)).transpose()?;
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            frontend: Frontend::new(&camera, &config, mask),
            backend: Backend::new(&camera, &config),
            state: State::start(),
            reinitialisations: 0,
            memory: Memory::new(&config, None),
            config,
            camera,
        })
    }

    /// Processes the next frame: its pose (world = first camera) and the state's counters.
    /// Errors only for a frame of the wrong size; a frame that cannot be localised is reported
    /// as [`crate::FrameStatus::Lost`] and the pipeline re-initialises by itself.
    ///
    /// The frame runs on a thread of rayon's pool (the caller waits), so that its parallel
    /// stages split their work from inside the pool: called from outside, each of them would
    /// wait for a sleeping worker to wake, which on a 2-core VM cost more than the stage
    /// itself (parking's median frame 5.6–6.8 ms from the caller's thread, 3.5–3.9 on a worker).
    pub fn process(&mut self, image: &GrayImage) -> Result<FrameResult, PipelineError> {
        // Timed from here to the return: the hand-overs to the pool and back are part of the
        // frame's time.
        let start = Instant::now();
        if rayon::current_thread_index().is_some() {
            return self.process_on_worker(image, start);
        }
        let mut result = rayon::scope(|_| self.process_on_worker(image, start))?;
        result.times.total = start.elapsed();
        Ok(result)
    }

    fn process_on_worker(
        &mut self,
        image: &GrayImage,
        start: Instant,
    ) -> Result<FrameResult, PipelineError> {
        let index = self.backend.frames();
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
        // The last keyframe's adjustment (`ba.schedule = "next-frame"` or `"split"`) lands
        // before this frame reads the map, and the keyframe's place is looked up then: the
        // same computations, in the same order, as on the keyframe.
        let mut landed = Ok(());
        if self.backend.ba_deferred() {
            let t = Instant::now();
            landed = self
                .backend
                .finish_ba(index - 1, self.frontend.tracks())
                .map(|changes| self.frontend.apply(&changes));
            self.sync_camera();
            times.ba = t.elapsed();
        }
        let t = Instant::now();
        let looked_up = self
            .memory
            .as_mut()
            .and_then(|memory| memory.take_deferred(&self.frontend, &self.backend));
        times.loop_closure = t.elapsed();
        let prepared = self.frontend.prepare(image);
        times.pyramid = start.elapsed() - times.ba - times.loop_closure;
        let mut step = Step {
            config: &self.config,
            frontend: &mut self.frontend,
            backend: &mut self.backend,
            rng: &mut self.rng,
            index,
            image: &prepared,
            times: &mut times,
        };
        let (mut result, event) = match &mut self.state {
            State::Bootstrapping(bootstrap) => {
                bootstrap_or_resume(bootstrap, None, &mut step, self.memory.as_mut())
            }
            State::Reinitialising { bootstrap, speed } => {
                bootstrap_or_resume(bootstrap, Some(*speed), &mut step, self.memory.as_mut())
            }
            State::Tracking => crate::tracking::step(&mut step),
        };
        if let Err(e) = &landed {
            result.fail(crate::frame::Stage::BundleAdjustment, e);
        }
        result.status = event.status();
        if result.status == crate::FrameStatus::Lost {
            self.reinitialisations += 1;
        }
        self.state.advance(event, index);
        self.sync_camera();
        if let Some(memory) = &mut self.memory {
            match result.status {
                crate::FrameStatus::Lost => memory.closer.tracking_lost(index),
                crate::FrameStatus::Initialised => {
                    memory.closer.map_begins(self.backend.map_start())
                }
                _ => {}
            }
            if result.keyframe && self.backend.ba_deferred() {
                memory.defer(index, &prepared, &self.frontend);
            } else if result.keyframe {
                let t = Instant::now();
                result.loop_closure =
                    memory.keyframe(index, &prepared, &self.frontend, &self.backend);
                times.loop_closure += t.elapsed();
            }
            result.loop_closure = result.loop_closure.take().or(looked_up);
            result.pose = memory.closer.corrected_online(&result.pose);
        }
        times.total = start.elapsed();
        result.times = times;
        Ok(result)
    }

    /// Hands the backend's self-calibrated camera to the frontend when it changed.
    fn sync_camera(&mut self) {
        if self.frontend.camera() != self.backend.camera() {
            self.frontend.set_camera(self.backend.camera().clone());
        }
    }

    /// The camera as the pipeline models it now: the one it was given, or with the radial k1
    /// that self-calibration (`ba.self_calibrate`) estimated.
    pub fn camera(&self) -> &Camera {
        self.backend.camera()
    }

    /// Applies the bundle adjustment still pending (`ba.schedule = "next-frame"` or
    /// `"background"`), if any: call it after the last frame, before reading the final
    /// [`Self::trajectory`] and [`Self::landmarks`]. (With `"keyframe"` there is never one
    /// pending; an adjustment that fails leaves the poses as they were, as in
    /// [`Self::process`].)
    pub fn finish(&mut self) {
        let current = self.backend.frames().saturating_sub(1);
        if let Ok(changes) = self.backend.finish_ba(current, self.frontend.tracks()) {
            self.frontend.apply(&changes);
        }
        self.sync_camera();
        if let Some(memory) = &mut self.memory {
            memory.take_deferred(&self.frontend, &self.backend);
        }
    }

    /// Every frame's pose so far as the odometry has it (camera-to-world, world = first
    /// camera), including the refinements of bundle adjustment after the frame was reported
    /// (with a `ba.schedule` other than `"keyframe"`, those applied so far: see
    /// [`Self::finish`]), before loop closure's correction.
    pub fn trajectory(&self) -> &[WorldFromCamera] {
        self.backend.poses()
    }

    /// Every frame's pose with the loops closed: the pose graph optimised once more over
    /// the odometry's current poses ([`Self::trajectory`]), each frame moved with the
    /// keyframe at or before it. Without a loop (or with loop closure off), the odometry's
    /// poses as they are. Cheap enough to call after every frame; for the run's final
    /// trajectory, call [`Self::final_trajectory`] after [`Self::finish`].
    pub fn corrected_trajectory(&mut self) -> Vec<WorldFromCamera> {
        match &mut self.memory {
            Some(memory) => memory.closer.corrected_trajectory(self.backend.poses()),
            None => self.backend.poses().to_vec(),
        }
    }

    /// [`Self::corrected_trajectory`], refined (with `[loop_closure] global_adjustment`,
    /// once a loop was closed) by one bundle adjustment of every keyframe and landmark, the
    /// landmarks the loops matched fused (`docs/map.md`). It takes seconds on a long drive:
    /// call it once, after [`Self::finish`].
    pub fn final_trajectory(&mut self) -> Vec<WorldFromCamera> {
        match &mut self.memory {
            Some(memory) => {
                let landmarks: Vec<_> = (self.backend.landmarks().iter())
                    .map(|l| (!l.bad).then_some(l.position))
                    .collect();
                let (poses, camera) = (self.backend.poses(), self.backend.camera());
                memory.closer.adjusted_trajectory(poses, &landmarks, camera)
            }
            None => self.backend.poses().to_vec(),
        }
    }

    /// Starts from a saved map (before the first frame): its keyframes are places to
    /// relocalise into, held at their saved poses, and once a loop links the run to them
    /// every pose comes out in the map's frame. Refused for a camera other than the map's,
    /// with loop closure off, or after the first frame.
    pub fn load_map(&mut self, map: &monocle_map::SavedMap) -> Result<(), PipelineError> {
        let refuse = |why: String| Err(PipelineError::MapRefused(why));
        map.check_camera(&self.camera.identity()).or_else(refuse)?;
        if self.memory.is_none() || self.backend.frames() > 0 {
            return refuse("it needs [loop_closure] enabled, before the first frame".into());
        }
        self.memory = Memory::new(&self.config, Some(map));
        Ok(())
    }

    /// The run's keyframes as a map to save, posed by `corrected` (the final trajectory:
    /// [`Self::final_trajectory`]); `None` with loop closure off. `scope` says whether a
    /// map loaded with [`Self::load_map`] is in it (extended by the run's keyframes).
    pub fn saved_map(
        &self,
        corrected: &[WorldFromCamera],
        scope: monocle_map::MapScope,
    ) -> Option<monocle_map::SavedMap> {
        let (camera, config) = (self.camera.identity(), self.config.to_toml_string());
        Some(
            self.memory
                .as_ref()?
                .closer
                .saved_map(corrected, camera, config, scope),
        )
    }

    /// What loop closure has cost so far, per stage (`None` with it off).
    pub fn loop_closure_cost(&self) -> Option<monocle_map::LoopClosureCost> {
        self.memory.as_ref().map(|m| m.closer.cost())
    }

    /// The loops closed so far.
    pub fn loops(&self) -> &[monocle_map::LoopEdge] {
        self.memory.as_ref().map_or(&[], |m| m.closer.loops())
    }

    /// The maps the run's keyframes form: one, plus one per loss of tracking that no loop
    /// has relocalised into an earlier map since (with loop closure off, one plus every
    /// loss).
    pub fn maps(&self) -> usize {
        self.memory
            .as_ref()
            .map_or(1 + self.reinitialisations, |m| m.closer.maps())
    }

    /// Every landmark triangulated so far that bundle adjustment did not reject.
    pub fn landmarks(&self) -> impl Iterator<Item = &MapPoint> {
        self.backend.landmarks().iter().filter(|p| !p.bad)
    }

    /// The current tracks, for display: pixel, pixel in the previous frame, and the
    /// landmark for keypoints (`None` for candidates).
    pub fn tracks(&self) -> impl Iterator<Item = TrackView> + '_ {
        let t = self.frontend.tracks();
        (0..t.len()).map(move |i| {
            let (p, f, l) = (t.px[i], t.flow[i], t.landmark[i]);
            TrackView {
                pixel: pixel(p),
                previous: pixel([p[0] - f[0], p[1] - f[1]]),
                landmark: (l != CANDIDATE).then(|| self.backend.landmarks()[l as usize].position),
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
}
