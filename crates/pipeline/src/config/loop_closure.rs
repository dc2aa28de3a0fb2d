//! The `[loop_closure]` section: recognising places and closing loops (`docs/map.md`).

use serde::{Deserialize, Serialize};

/// Loop closure: places recognised at keyframes, verified by a similarity between the two
/// keyframes' landmarks, and a Sim(3) pose graph that corrects the trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopClosureConfig {
    /// Look for loops at all; `false` gives the visual odometry alone.
    pub enabled: bool,
    /// A keyframe can close a loop with keyframes at least this many frames older.
    pub min_frames_apart: usize,
    /// Retrieved places verified per keyframe, best first.
    pub candidates: usize,
    /// A place is verified only if its retrieval similarity is at least this fraction of the
    /// previous keyframe's.
    pub min_similarity_ratio: f64,
    /// Consecutive keyframes that must find the same stretch of the map before a loop is
    /// accepted.
    pub consistent: usize,
    /// The largest Hamming distance (of 256 bits) of a descriptor match.
    pub max_hamming: u32,
    /// Landmarks that must agree with the similarity between the two keyframes.
    pub min_inliers: usize,
    /// The largest angle, degrees, at which either camera may see the other's landmark
    /// moved by the similarity, for it to agree.
    pub max_angle_deg: f64,
    /// After the first loop, the pose graph is optimised again when a loop is found at least
    /// this many keyframes after the last optimisation (and once at the end).
    pub optimise_every: usize,
    /// At the end of a run with a loop: the landmarks the loops matched fused, and every
    /// keyframe and landmark adjusted together, held near the pose graph's relative poses
    /// (seconds on a long drive; `false` keeps the pose graph's trajectory).
    pub global_adjustment: bool,
}

impl Default for LoopClosureConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            min_frames_apart: 100,
            candidates: 3,
            min_similarity_ratio: 0.25,
            consistent: 2,
            max_hamming: 64,
            min_inliers: 30,
            max_angle_deg: 0.6,
            optimise_every: 20,
            global_adjustment: true,
        }
    }
}

impl LoopClosureConfig {
    /// The loop closer's settings, for an odometry whose bundle-adjustment window spans
    /// `ba_window` keyframes: keyframes still in the window with a query are never its loop.
    pub fn params(&self, ba_window: usize) -> monocle_map::LoopClosureParams {
        let defaults = monocle_map::LoopClosureParams::default();
        monocle_map::LoopClosureParams {
            min_frames_apart: self.min_frames_apart,
            min_keyframes_apart: ba_window,
            candidates: self.candidates,
            min_similarity_ratio: self.min_similarity_ratio as f32,
            consistent: self.consistent,
            optimise_every: self.optimise_every,
            global_adjustment: self.global_adjustment,
            verify: monocle_map::VerifyParams {
                max_hamming: self.max_hamming,
                min_inliers: self.min_inliers,
                max_angle: self.max_angle_deg.to_radians(),
                ..defaults.verify
            },
            ..defaults
        }
    }
}
