//! One section per stage of the pipeline; each section holds every number its stage uses.
//! Ranges in the comments are those that work on the VAMR mini-project's datasets (parking,
//! KITTI, Malaga) unless said otherwise.

use monocle_geometry::ransac::RansacParams;
use monocle_tracking::KltParams;
use serde::{Deserialize, Serialize};

/// Histogram equalisation before detection and tracking.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Equalize {
    /// None.
    None,
    /// Global histogram equalisation.
    Global,
    /// Contrast-limited adaptive histogram equalisation (CLAHE), on a grid of tiles.
    Clahe,
}

/// Which tracks are re-aligned at keyframes against the patch they were born with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Realign {
    /// None: frame-to-frame KLT only.
    Off,
    /// Candidates, whose observations their landmarks are triangulated from.
    Candidates,
    /// Candidates and keypoints; a keypoint moves only toward its landmark's projection.
    All,
}

/// When a keyframe's windowed bundle adjustment runs and lands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BaSchedule {
    /// On the keyframe, after its mapping, applied at once.
    Keyframe,
    /// At the start of the frame after the keyframe, before that frame reads the map: the
    /// same computation in the same order as `Keyframe`, so the same output bit for bit,
    /// but the keyframe carries its mapping and the next frame the adjustment.
    NextFrame,
    /// Its first half of the Levenberg–Marquardt iterations on the keyframe, after its
    /// mapping, the rest at the start of the next frame, before that frame reads the map:
    /// the same output bit for bit as `Keyframe`, with each of the two frames carrying half.
    Split,
    /// On a thread of its own while the next frames are tracked against the map as it was,
    /// applied at the next keyframe (or at `finish`).
    Background,
}

/// Image preparation and corner detection (grid-localised Harris): the frontend's detector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeatureConfig {
    /// Grid rows (3–5).
    pub rows: u32,
    /// Grid columns (3–5).
    pub cols: u32,
    /// Corners per cell (30–45).
    pub per_cell: u32,
    /// Non-maxima suppression radius, pixels (4–10).
    pub nms_radius: f32,
    /// Minimum response relative to the cell's best (0.01).
    pub min_quality: f32,
    /// Minimum distance of new candidates to tracked points, pixels (2–5).
    pub min_distance: f32,
    /// Harris κ.
    pub kappa: f32,
    /// σ of the Gaussian the (equalised) image is smoothed with before the corner response,
    /// pixels: the detector's derivative scale (0 = none, 1–2 usual, at most 10). Only
    /// detection sees the smoothing; tracking runs on the image as it is.
    pub smoothing: f32,
    /// Equalisation before detection and tracking.
    pub equalize: Equalize,
    /// CLAHE: tiles along each axis.
    pub clahe_tiles: u32,
    /// CLAHE: clip limit, in multiples of the mean histogram bin (2–4 is usual; higher
    /// amplifies noise in flat regions).
    pub clahe_clip_limit: f32,
    /// The pyramid level corners are detected on: 0 the full image, 1 the half-size level
    /// (a quarter of the pixels to score; below `tracking.levels`). Radii and `smoothing`
    /// stay in full-image pixels: the level's own blur counts toward `smoothing`.
    /// Tracking always runs from the full image.
    pub detection_level: u32,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        Self {
            rows: 8,
            cols: 10,
            per_cell: 12,
            nms_radius: 7.0,
            min_quality: 0.01,
            min_distance: 5.0,
            kappa: 0.04,
            smoothing: 1.4,
            equalize: Equalize::Clahe,
            clahe_tiles: 8,
            clahe_clip_limit: 2.0,
            detection_level: 0,
        }
    }
}

/// KLT tracking: the frontend's tracker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingConfig {
    /// Window side, pixels, odd (25–35 in the mini-project reports; 21 is OpenCV's default).
    pub window: u32,
    /// Pyramid levels.
    pub levels: u32,
    /// Iterations per level.
    pub max_iterations: u32,
    /// Convergence threshold on the update at the finest level, pixels (ε·2^level on the
    /// coarser ones). 0.05: of 0.03, 0.05, 0.07 and 0.1 the most accurate on parking
    /// and kitti06_first51, and the cheapest of the three best (docs/pipeline.md).
    pub epsilon: f32,
    /// Forward–backward rejection threshold, pixels.
    pub max_forward_backward: f32,
    /// Pyramid levels of the forward–backward check's backward pass (0 = all; it starts at
    /// the original point, so one level suffices for a good track).
    pub backward_levels: u32,
    /// Re-align tracks at each keyframe against the template patch each had when it was born
    /// (an affine warp, intensities normalised), so that their frame-to-frame errors do not
    /// add up along them: `off`, `candidates` or `all` (docs/pipeline.md compares them).
    pub realign: Realign,
    /// A re-alignment that lands farther than this (pixels) from the frame-to-frame position
    /// is not applied: the track takes a new template where it is.
    pub realign_max_shift: f32,
    /// Nor is one whose normalised cross-correlation with the template is below this.
    pub realign_min_correlation: f32,
    /// The re-alignment has converged when its update moves the window's centre and corners
    /// by less than this, pixels (0.1: of 0.01, 0.03, 0.1 and 0.3 the most accurate on the
    /// KITTI clips; a stricter one leaves a third of the tracks unconverged, and they take
    /// new templates).
    pub realign_epsilon: f32,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            window: 21,
            levels: 3,
            max_iterations: 15,
            epsilon: 0.05,
            max_forward_backward: 0.5,
            backward_levels: 1,
            realign: Realign::Candidates,
            realign_max_shift: 1.0,
            realign_min_correlation: 0.8,
            realign_epsilon: 0.1,
        }
    }
}

impl TrackingConfig {
    /// The KLT parameters of this section.
    pub fn klt(&self) -> KltParams {
        KltParams {
            window: self.window,
            levels: self.levels,
            max_iterations: self.max_iterations,
            epsilon: self.epsilon,
            max_forward_backward: Some(self.max_forward_backward),
            backward_levels: self.backward_levels,
            ..KltParams::default()
        }
    }
}

/// Bootstrap with automatic keyframe selection: two-view initialisation of the map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BootstrapConfig {
    /// Accept the second keyframe when baseline / median depth exceeds this (0.05–0.1),
    /// once the reference has lost its corners down to `patient_fraction`.
    pub min_baseline_ratio: f64,
    /// While the reference still has more than `patient_fraction` of its corners, wait for
    /// this baseline / median depth instead (the VAMR mini-project's rule of thumb, 0.1): a
    /// wider baseline makes a better first map, but waiting costs corners.
    pub baseline_ratio: f64,
    /// The fraction of the reference's corners still tracked below which the bootstrap
    /// stops waiting for `baseline_ratio` and takes `min_baseline_ratio`.
    pub patient_fraction: f64,
    /// Try the two-view geometry only once the median rotation-compensated parallax
    /// (radians) exceeds this fraction of `min_baseline_ratio`: parallax ≤ baseline / depth,
    /// so below a fraction of the ratio the pair cannot qualify and the RANSAC is wasted.
    pub min_parallax_fraction: f64,
    /// Minimum essential-matrix inliers and well-triangulated points.
    pub min_inliers: usize,
    /// Essential RANSAC threshold, pixels.
    pub ransac_threshold: f64,
    /// Essential RANSAC iteration cap.
    pub ransac_iterations: usize,
    /// RANSAC confidence of having drawn one all-inlier sample (essential, rotation and PnP).
    pub ransac_confidence: f64,
    /// RANSAC iterations run whatever the inlier ratio.
    pub ransac_min_iterations: usize,
    /// Initial points deeper than this × their median depth are dropped (5–10).
    pub max_depth_over_median: f64,
    /// Initial points reprojecting farther than this, pixels, are dropped, and so are those
    /// the bootstrap's bundle adjustment leaves farther than this.
    pub max_reprojection: f64,
    /// PnP RANSAC threshold (pixels) that poses the frames between the two keyframes.
    pub pnp_ransac_threshold: f64,
    /// PnP RANSAC iteration cap for those frames.
    pub pnp_ransac_iterations: usize,
    /// Give up on a reference frame after this many frames and take a later one.
    pub max_frames: usize,
    /// Once the map exists, the frames before the reference (posed by rotation only until
    /// then) are localised against it, tracking its points back through them; this many of
    /// the latest such frames are kept for that (their equalised images), 0 for none.
    pub backfill_frames: usize,
}

impl BootstrapConfig {
    /// The baseline / median depth a two-view pair needs when `kept` of the reference's
    /// corners are still tracked: `baseline_ratio` while the reference is patient, then
    /// `min_baseline_ratio` (never below it).
    pub fn required_baseline_ratio(&self, kept: f64) -> f64 {
        if kept > self.patient_fraction {
            self.baseline_ratio.max(self.min_baseline_ratio)
        } else {
            self.min_baseline_ratio
        }
    }
}

impl Default for BootstrapConfig {
    fn default() -> Self {
        Self {
            min_baseline_ratio: 0.05,
            baseline_ratio: 0.1,
            patient_fraction: 0.5,
            min_parallax_fraction: 0.2,
            min_inliers: 50,
            ransac_threshold: 1.0,
            ransac_iterations: 2000,
            ransac_confidence: 0.999,
            ransac_min_iterations: 20,
            max_depth_over_median: 7.0,
            max_reprojection: 2.0,
            pnp_ransac_threshold: 2.0,
            pnp_ransac_iterations: 1000,
            max_frames: 200,
            backfill_frames: 120,
        }
    }
}

impl BootstrapConfig {
    /// The RANSAC of the essential matrix and of the rotation-only poses.
    pub fn ransac(&self) -> RansacParams {
        ransac(
            self.ransac_threshold,
            self.ransac_iterations,
            self.ransac_confidence,
            self.ransac_min_iterations,
        )
    }

    /// The PnP RANSAC of the frames between the two keyframes.
    pub fn pnp_ransac(&self) -> RansacParams {
        ransac(
            self.pnp_ransac_threshold,
            self.pnp_ransac_iterations,
            self.ransac_confidence,
            self.ransac_min_iterations,
        )
    }
}

/// Localisation: P3P RANSAC and motion-only refinement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocalisationConfig {
    /// Inlier threshold, pixels (2–10).
    pub ransac_threshold: f64,
    /// Iteration cap (1000–3000).
    pub ransac_iterations: usize,
    /// RANSAC confidence of having drawn one all-inlier sample.
    pub ransac_confidence: f64,
    /// RANSAC iterations run whatever the inlier ratio.
    pub ransac_min_iterations: usize,
    /// Below this many inliers, tracking is lost and the pipeline re-bootstraps.
    pub min_inliers: usize,
    /// Huber threshold of the motion-only refinement, pixels.
    pub huber: f64,
    /// Levenberg–Marquardt iterations of the motion-only refinement.
    pub refine_iterations: usize,
}

impl Default for LocalisationConfig {
    fn default() -> Self {
        Self {
            ransac_threshold: 2.0,
            ransac_iterations: 1000,
            ransac_confidence: 0.999,
            ransac_min_iterations: 20,
            min_inliers: 20,
            huber: 1.0,
            refine_iterations: 10,
        }
    }
}

impl LocalisationConfig {
    /// The P3P RANSAC.
    pub fn ransac(&self) -> RansacParams {
        ransac(
            self.ransac_threshold,
            self.ransac_iterations,
            self.ransac_confidence,
            self.ransac_min_iterations,
        )
    }
}

fn ransac(
    threshold: f64,
    max_iterations: usize,
    confidence: f64,
    min_iterations: usize,
) -> RansacParams {
    RansacParams {
        threshold,
        confidence,
        max_iterations,
        min_iterations,
        local_optimisation: true,
    }
}

/// Mapping: candidate promotion and landmark management.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MappingConfig {
    /// Promote a candidate when its bearing angle exceeds this, degrees (1.5–5).
    pub min_bearing_angle_deg: f64,
    /// Or when it has been tracked for this many frames (8–10) …
    pub promote_age: usize,
    /// … and moved this many pixels (about 35): the rule that keeps a map under pure
    /// rotation, where the bearing angle stays small.
    pub promote_pixels: f64,
    /// Reject new landmarks with a larger reprojection error in any view, pixels.
    pub max_reprojection: f64,
    /// Reject new landmarks deeper than this × the median depth of the landmarks the frame
    /// localised against.
    pub max_depth_over_map_median: f64,
    /// Landmark cap; above it, landmarks are thinned by radius (500–1000).
    pub max_landmarks: usize,
    /// Thinning radius, pixels.
    pub thinning_radius: f32,
    /// Candidate cap.
    pub max_candidates: usize,
}

impl Default for MappingConfig {
    fn default() -> Self {
        Self {
            min_bearing_angle_deg: 2.0,
            promote_age: 8,
            promote_pixels: 35.0,
            max_reprojection: 2.0,
            max_depth_over_map_median: 20.0,
            max_landmarks: 1500,
            thinning_radius: 8.0,
            max_candidates: 1500,
        }
    }
}

/// Keyframe selection: the frames that enter the bundle-adjustment window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KeyframeConfig {
    /// A frame becomes a keyframe when the median parallax of its landmarks since the last
    /// keyframe exceeds this, degrees …
    pub parallax_deg: f64,
    /// … or when fewer than this fraction of the last keyframe's keypoints are still tracked …
    pub min_tracked_fraction: f64,
    /// … or after this many frames.
    pub max_interval: usize,
}

impl Default for KeyframeConfig {
    fn default() -> Self {
        Self {
            parallax_deg: 5.0,
            min_tracked_fraction: 0.8,
            max_interval: 20,
        }
    }
}

/// Windowed bundle adjustment over keyframes (and the bootstrap's adjustment).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaConfig {
    /// Run windowed BA at all.
    pub enabled: bool,
    /// Every this many keyframes.
    pub period: usize,
    /// Over the last this many keyframes (12–25).
    pub window: usize,
    /// The oldest this many poses of the window stay fixed: they hold the gauge and the
    /// scale (at least 2).
    pub fixed: usize,
    /// Levenberg–Marquardt iterations per adjustment (1–20). Consecutive windows share all
    /// but one keyframe, so each adjustment starts where the last one left off: the
    /// iterations add up across keyframes, and 2 per window are as accurate as 5.
    pub max_iterations: usize,
    /// Huber threshold, pixels.
    pub huber: f64,
    /// Observations left farther than this (pixels) after the adjustment are outliers: they
    /// detach their keypoint, and a landmark with a majority of them is rejected.
    pub outlier_threshold: f64,
    /// Marginalise the keyframes that leave the window into a prior on the others (they are
    /// otherwise forgotten).
    pub marginalise: bool,
    /// When the keyframe's adjustment runs: at once, on the frame after it, half on each,
    /// or on a thread of its own. Every schedule lands at a fixed frame, so the output never depends on
    /// thread timing.
    pub schedule: BaSchedule,
    /// Re-estimate the lens's radial coefficient k1 from the window (pinhole and
    /// radial-tangential cameras) when the window spans a turn, where k1 is observable apart
    /// from the trajectory; a calibration off by a pixel at the image's edge otherwise bends
    /// the scale through every turn (docs/pipeline.md, "Self-calibration").
    pub self_calibrate: bool,
    /// … only when the window's orientations span at least this many degrees …
    pub self_calibration_min_rotation_deg: f64,
    /// … and the estimate moves the image's farthest corner by more than this many pixels
    /// from where the calibration puts it (smaller departures are within what a calibration
    /// leaves, and the window's estimate scatters by about that much).
    pub self_calibration_min_correction_px: f64,
}

impl Default for BaConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            period: 1,
            window: 30,
            fixed: 10,
            max_iterations: 2,
            huber: 3.0,
            outlier_threshold: 3.0,
            marginalise: true,
            schedule: BaSchedule::Keyframe,
            self_calibrate: true,
            self_calibration_min_rotation_deg: 15.0,
            self_calibration_min_correction_px: 1.5,
        }
    }
}
