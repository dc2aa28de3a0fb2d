//! Driving the pipeline over a whole dataset: every frame in order, and what a run reports
//! (poses, landmarks, counters, time per stage).

use std::ops::{ControlFlow, Range};
use std::sync::Arc;
use std::time::Duration;

use monocle_datasets::{prefetch, Dataset};
use monocle_io::trajectory::StampedPose;
use monocle_io::{IoError, Timestamp};
use nalgebra::Point3;

use monocle_pipeline::{
    FrameResult, FrameStatus, MapScope, PipelineConfig, PipelineError, SavedMap, StageTimes,
    VisualOdometry, WorldFromCamera,
};

use crate::time_stats::TimeStats;

/// What stops a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Reading the dataset failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The pipeline refused the configuration or a frame.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// The frame range selects nothing.
    #[error("frame range {start}..{end} selects no frame of a {len}-frame dataset")]
    EmptyRange {
        /// Range start.
        start: usize,
        /// Range end.
        end: usize,
        /// Frames in the dataset.
        len: usize,
    },
}

/// The outcome of a run.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The dataset frames that were processed (up to the stop, if the run was stopped).
    pub range: Range<usize>,
    /// Whether the run was stopped before the end of the requested range.
    pub stopped: bool,
    /// Per processed frame, as reported when it was processed.
    pub frames: Vec<FrameResult>,
    /// Final poses (after every refinement), one per processed frame, with the dataset's
    /// timestamps (or the frame index when it has none).
    pub trajectory: Vec<StampedPose>,
    /// Landmarks.
    pub landmarks: Vec<Point3<f64>>,
    /// Re-initialisations after tracking was lost.
    pub reinitialisations: usize,
    /// The maps the trajectory is made of: one, plus one per re-initialisation that no loop
    /// relocalised into an earlier map.
    pub maps: usize,
    /// The camera as the pipeline modelled it at the end, when self-calibration
    /// (`ba.self_calibrate`) changed the dataset's.
    pub self_calibrated: Option<monocle_camera::Camera>,
    /// The run's map, when [`MapUse::save`] asked for it (and loop closure is on).
    pub saved_map: Option<SavedMap>,
    /// The pose graph's last optimisation, after the last frame (zero without a loop).
    pub final_loop_closure: std::time::Duration,
    /// What loop closure cost over the run, per stage (`None` with it off).
    pub loop_closure_cost: Option<monocle_pipeline::LoopClosureCost>,
    /// Wall time from the first frame's processing to the end of the last one's work
    /// (background work included; preloading, when the frames are preloaded, excluded).
    pub wall: std::time::Duration,
}

impl RunOutput {
    /// The run's wall time over its frames, ms: the mean frame with background work in it.
    pub fn wall_ms_per_frame(&self) -> f64 {
        self.wall.as_secs_f64() * 1e3 / self.frames.len().max(1) as f64
    }

    /// The final poses without timestamps.
    pub fn poses(&self) -> Vec<WorldFromCamera> {
        self.trajectory.iter().map(|s| s.pose).collect()
    }

    /// Frames localised against the map (tracked or initialised).
    pub fn frames_tracked(&self) -> usize {
        self.frames
            .iter()
            .filter(|f| matches!(f.status, FrameStatus::Tracked | FrameStatus::Initialised))
            .count()
    }

    /// Time statistics of one stage.
    pub fn stage(&self, stage: impl Fn(&StageTimes) -> Duration) -> TimeStats {
        TimeStats::of(self.frames.iter().map(|f| stage(&f.times)))
    }

    /// Whole-frame times of the frames that ran as keyframes, and of the tracked frames
    /// between them (which carry no mapping and no bundle adjustment).
    pub fn keyframe_times(&self) -> KeyframeTimes {
        let of = |keyframe: bool| {
            self.frames
                .iter()
                .filter(move |f| f.keyframe == keyframe)
                .filter(move |f| keyframe || f.status == FrameStatus::Tracked)
        };
        KeyframeTimes {
            keyframes: of(true).count(),
            keyframe: TimeStats::of(of(true).map(|f| f.times.total)),
            between_frames: of(false).count(),
            between: TimeStats::of(of(false).map(|f| f.times.total)),
        }
    }
}

/// How a run's time splits between its keyframes and the frames between them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KeyframeTimes {
    /// Frames that ran as keyframes.
    pub keyframes: usize,
    /// Their whole-frame times.
    pub keyframe: TimeStats,
    /// Tracked frames between keyframes.
    pub between_frames: usize,
    /// Whole-frame times of the tracked frames between keyframes.
    pub between: TimeStats,
}

/// The run's final poses, with the loops closed (one last pose-graph optimisation over the
/// odometry's final poses), and the time that optimisation took (zero without a loop).
pub(crate) fn final_trajectory(vo: &mut VisualOdometry) -> (Vec<WorldFromCamera>, Duration) {
    let t = std::time::Instant::now();
    let corrected = vo.final_trajectory();
    let took = if vo.loops().is_empty() {
        Duration::ZERO
    } else {
        t.elapsed()
    };
    (corrected, took)
}

/// How frames reach the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameSource {
    /// Decoded a few frames ahead on a background thread, concurrently with the pipeline (the
    /// fastest wall time; the decoder competes with the pipeline for the cores).
    Prefetch,
    /// All decoded first, then processed: the per-frame times cover the pipeline alone, as a
    /// benchmark wants them.
    Preload,
}

/// Runs a fresh pipeline over `range` of `dataset` (clamped to its length), calling
/// `on_frame` after each frame with its result, the pipeline and the image (for progress and
/// display).
pub fn run_dataset(
    dataset: Arc<dyn Dataset>,
    range: Range<usize>,
    config: &PipelineConfig,
    mut on_frame: impl FnMut(&FrameResult, &VisualOdometry, &image::GrayImage),
) -> Result<RunOutput, RunError> {
    run_dataset_from(
        dataset,
        range,
        config,
        FrameSource::Prefetch,
        |r, vo, image| {
            on_frame(r, vo, image);
            ControlFlow::Continue(())
        },
    )
}

/// [`run_dataset`] with a choice of how frames are read, and a way to stop: when `on_frame`
/// breaks, the run ends after that frame, and its output covers the frames processed so far
/// (with `stopped` set).
pub fn run_dataset_from(
    dataset: Arc<dyn Dataset>,
    range: Range<usize>,
    config: &PipelineConfig,
    source: FrameSource,
    on_frame: impl FnMut(&FrameResult, &VisualOdometry, &image::GrayImage) -> ControlFlow<()>,
) -> Result<RunOutput, RunError> {
    run_dataset_with(dataset, range, config, source, &MapUse::default(), on_frame)
}

/// A saved map to start from ([`VisualOdometry::load_map`]), and whether to keep the run's
/// map in its output ([`RunOutput::saved_map`]).
#[derive(Debug, Clone, Default)]
pub struct MapUse {
    /// The map the run starts from.
    pub load: Option<SavedMap>,
    /// Keep the run's map, with these keyframes.
    pub save: Option<MapScope>,
}

/// [`run_dataset_from`] with a saved map to start from, or the run's map to keep.
pub fn run_dataset_with(
    dataset: Arc<dyn Dataset>,
    range: Range<usize>,
    config: &PipelineConfig,
    source: FrameSource,
    map: &MapUse,
    mut on_frame: impl FnMut(&FrameResult, &VisualOdometry, &image::GrayImage) -> ControlFlow<()>,
) -> Result<RunOutput, RunError> {
    let end = range.end.min(dataset.len());
    if range.start >= end {
        return Err(RunError::EmptyRange {
            start: range.start,
            end: range.end,
            len: dataset.len(),
        });
    }
    let range = range.start..end;
    let mut vo =
        VisualOdometry::with_mask(dataset.camera().clone(), config.clone(), dataset.mask())?;
    if let Some(saved) = &map.load {
        vo.load_map(saved)?;
    }
    let mut frames = Vec::with_capacity(range.len());
    let mut step = |image: &image::GrayImage| -> Result<ControlFlow<()>, RunError> {
        let result = vo.process(image)?;
        let flow = on_frame(&result, &vo, image);
        frames.push(result);
        Ok(flow)
    };
    let mut stopped = false;
    let mut started = std::time::Instant::now();
    match source {
        FrameSource::Prefetch => {
            for frame in prefetch(dataset.clone(), range.clone(), 4) {
                if step(&frame?.image)?.is_break() {
                    stopped = true;
                    break;
                }
            }
        }
        FrameSource::Preload => {
            let images = range
                .clone()
                .map(|i| dataset.frame(i).map(|f| f.image))
                .collect::<Result<Vec<_>, _>>()?;
            started = std::time::Instant::now();
            for image in &images {
                if step(image)?.is_break() {
                    stopped = true;
                    break;
                }
            }
        }
    }
    // The adjustment still in the background, if any, is the last frame's work.
    let t = std::time::Instant::now();
    vo.finish();
    let waited = t.elapsed();
    let wall = started.elapsed();
    if let Some(last) = frames.last_mut() {
        last.times.ba += waited;
        last.times.total += waited;
    }
    let range = range.start..range.start + frames.len();
    let stamps = dataset.timestamps();
    let (corrected, final_loop_closure) = final_trajectory(&mut vo);
    let trajectory = corrected
        .iter()
        .enumerate()
        .map(|(k, pose)| {
            let i = range.start + k;
            StampedPose {
                timestamp: if dataset.has_timestamps() {
                    stamps[i].clone()
                } else {
                    Timestamp::from_index(i)
                },
                pose: *pose,
            }
        })
        .collect();
    Ok(RunOutput {
        range,
        stopped,
        frames,
        trajectory,
        landmarks: vo.landmarks().map(|p| p.position).collect(),
        reinitialisations: vo.reinitialisations(),
        maps: vo.maps(),
        self_calibrated: (vo.camera() != dataset.camera()).then(|| vo.camera().clone()),
        saved_map: map.save.and_then(|scope| vo.saved_map(&corrected, scope)),
        final_loop_closure,
        loop_closure_cost: vo.loop_closure_cost(),
        wall,
    })
}
