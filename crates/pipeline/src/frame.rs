//! What the pipeline reports for each frame.

use std::time::Duration;

use monocle_geometry::WorldFromCamera;

/// How a frame's pose was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameStatus {
    /// Waiting for enough parallax to initialise: the pose is the rotation tracked from the
    /// reference frame at the reference's position (or, re-initialising after a loss, moving
    /// on at the speed of before the loss), refined later if initialisation succeeds.
    Bootstrapping,
    /// The map was (re-)initialised on this frame.
    Initialised,
    /// Localised against the map.
    Tracked,
    /// Tracking was lost on this frame: the pose is extrapolated and the pipeline
    /// re-bootstraps from here.
    Lost,
}

impl FrameStatus {
    /// A short lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            FrameStatus::Bootstrapping => "bootstrapping",
            FrameStatus::Initialised => "initialised",
            FrameStatus::Tracked => "tracked",
            FrameStatus::Lost => "lost",
        }
    }
}

/// Wall time per stage of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimes {
    /// Image pyramid.
    pub pyramid: Duration,
    /// KLT tracking.
    pub tracking: Duration,
    /// P3P RANSAC and refinement (or two-view geometry while bootstrapping).
    pub localisation: Duration,
    /// Candidate promotion, thinning and detection.
    pub mapping: Duration,
    /// Windowed bundle adjustment.
    pub ba: Duration,
    /// Place recognition, loop verification and the pose graph (keyframes only).
    pub loop_closure: Duration,
    /// The whole frame.
    pub total: Duration,
}

impl StageTimes {
    /// Every stage's time by its name (`pyramid`, `tracking`, `localisation`, `mapping`, `ba`,
    /// `loop_closure`), then the whole frame's (`total`): the one list every report of the
    /// stages walks.
    pub fn named(&self) -> [(&'static str, Duration); 7] {
        [
            ("pyramid", self.pyramid),
            ("tracking", self.tracking),
            ("localisation", self.localisation),
            ("mapping", self.mapping),
            ("ba", self.ba),
            ("loop_closure", self.loop_closure),
            ("total", self.total),
        ]
    }
}

/// A stage of the pipeline, as named in [`StageFailure`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// KLT tracking.
    Tracking,
    /// Corner detection.
    Detection,
    /// Pose refinement after the P3P RANSAC.
    Localisation,
    /// Bundle adjustment (of the bootstrap or of the window).
    BundleAdjustment,
}

/// A stage that failed on a frame; the frame went on without its result (tracking lost every
/// track, detection added no corner, localisation kept the RANSAC pose, bundle adjustment
/// left the window as it was). Each one is also logged as a warning.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StageFailure {
    /// The stage.
    pub stage: Stage,
    /// The error it returned.
    pub message: String,
}

/// The pipeline's output for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameResult {
    /// Index of the frame in the input.
    pub index: usize,
    /// Camera-to-world pose (world = first camera) as estimated now, with the loop closures
    /// found so far applied; later bundle adjustment and loop closures may refine it (see
    /// [`crate::VisualOdometry::corrected_trajectory`]).
    pub pose: WorldFromCamera,
    /// How the pose was obtained.
    pub status: FrameStatus,
    /// Points tracked into this frame by KLT (keypoints and candidates).
    pub tracked: usize,
    /// Localisation inliers (0 unless tracked).
    pub inliers: usize,
    /// Keypoints with a landmark after this frame.
    pub keypoints: usize,
    /// Candidates after this frame.
    pub candidates: usize,
    /// Landmarks triangulated on this frame.
    pub new_landmarks: usize,
    /// Whether this frame ran as a keyframe: its observations entered the window, and it paid
    /// for mapping (and, every `ba.period` keyframes, bundle adjustment), which the frames
    /// between keyframes do not. The bootstrap's earlier frames, which the window takes in
    /// when the map is initialised, are not flagged.
    pub keyframe: bool,
    /// The loop this keyframe closed, and the pose-graph optimisation it started, if any.
    pub loop_closure: Option<monocle_map::LoopEvent>,
    /// Stages that failed on this frame (empty on a normal frame).
    pub failures: Vec<StageFailure>,
    /// Time per stage.
    pub times: StageTimes,
}

impl FrameResult {
    /// A result with every counter at zero.
    pub fn new(index: usize, pose: WorldFromCamera, status: FrameStatus) -> Self {
        Self {
            index,
            pose,
            status,
            tracked: 0,
            inliers: 0,
            keypoints: 0,
            candidates: 0,
            new_landmarks: 0,
            keyframe: false,
            loop_closure: None,
            failures: Vec::new(),
            times: StageTimes::default(),
        }
    }

    /// Records a failed stage and logs it.
    pub(crate) fn fail(&mut self, stage: Stage, error: &dyn std::fmt::Display) {
        tracing::warn!(frame = self.index, ?stage, %error, "stage failed");
        self.failures.push(StageFailure {
            stage,
            message: error.to_string(),
        });
    }
}
