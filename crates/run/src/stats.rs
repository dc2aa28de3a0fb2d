//! What a run reports in `stats.json`: counts and time per stage, typed.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use monocle_pipeline::StageTimes;

use crate::run::RunOutput;
use crate::time_stats::TimeStats;

/// Time per frame of every stage.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct StageStats {
    /// Equalisation and image pyramid.
    pub pyramid: TimeStats,
    /// KLT tracking.
    pub tracking: TimeStats,
    /// Localisation (or two-view geometry while bootstrapping).
    pub localisation: TimeStats,
    /// Promotion, thinning and detection.
    pub mapping: TimeStats,
    /// Bundle adjustment.
    pub ba: TimeStats,
    /// Loop closure: descriptors, retrieval, verification and the pose graph (keyframes).
    #[serde(default)]
    pub loop_closure: TimeStats,
    /// The rest of the frame.
    pub other: TimeStats,
}

/// Sim(3)-aligned accuracy against ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AccuracyStats {
    /// Translation RMSE after alignment, in the ground truth's unit.
    pub rmse: f64,
    /// Rotation RMSE, radians.
    pub rotation_rmse_rad: f64,
}

/// The summary of a run, as `monocle run` writes it to `stats.json`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RunStats {
    /// Frames processed.
    pub frames: usize,
    /// The dataset indices of the frames processed, `[first, end)`.
    #[serde(default)]
    pub frame_range: [usize; 2],
    /// Whether the run was stopped (by a signal) before the end of its frames: the outputs
    /// then cover `frame_range` only.
    #[serde(default)]
    pub interrupted: bool,
    /// Frames localised against a map (tracked or initialised).
    pub frames_tracked: usize,
    /// Times tracking was lost and the map re-initialised.
    pub reinitialisations: usize,
    /// The maps the trajectory is made of: one, plus one per re-initialisation that no loop
    /// relocalised into an earlier map (each such map has its own frame and scale).
    #[serde(default)]
    pub maps: usize,
    /// Stage failures over the run (see `FrameResult::failures`).
    pub stage_failures: usize,
    /// Landmarks in the final map.
    pub landmarks: usize,
    /// Whole-frame time.
    pub ms_per_frame: TimeStats,
    /// Time per stage.
    pub stages: StageStats,
    /// Frames that ran as keyframes (mapping and, with `ba.period` 1, bundle adjustment).
    #[serde(default)]
    pub keyframes: usize,
    /// Whole-frame time of the keyframes.
    #[serde(default)]
    pub ms_per_keyframe: TimeStats,
    /// Whole-frame time of the tracked frames between keyframes: pyramid, tracking and
    /// localisation only.
    #[serde(default)]
    pub ms_between_keyframes: TimeStats,
    /// The loops closed, in the order found.
    #[serde(default)]
    pub loops: Vec<LoopStats>,
    /// The pose graph's last optimisation, after the last frame, ms (0 without a loop).
    #[serde(default)]
    pub loop_closure_final_ms: f64,
    /// Loop closure's time over the run, per stage (absent with loop closure off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_closure_cost: Option<LoopClosureCostStats>,
    /// Accuracy, when the dataset has ground truth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ate_sim3: Option<AccuracyStats>,
    /// The camera at the end of the run, when self-calibration changed the dataset's radial
    /// k1 (`ba.self_calibrate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_calibrated_camera: Option<String>,
}

/// Loop closure's time over a run, per stage, summed over its keyframes (ms).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LoopClosureCostStats {
    /// Keyframes looked up.
    pub keyframes: usize,
    /// Descriptors at the keyframes' tracks: the loop-closure stage's time less the others.
    pub describe_ms: f64,
    /// Querying the place index and adding each keyframe to it.
    pub retrieve_ms: f64,
    /// The gates and the geometric verification of the candidates.
    pub verify_ms: f64,
    /// The pose-graph optimisations the loops started (the last one, after the last frame,
    /// is `loop_closure_final_ms`).
    pub optimise_ms: f64,
}

/// One loop closed.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LoopStats {
    /// The keyframe that found it.
    pub frame: usize,
    /// The keyframe it found.
    pub match_frame: usize,
    /// Descriptor matches with landmarks on both sides.
    pub matches: usize,
    /// Inliers of the similarity between the two.
    pub inliers: usize,
    /// Retrieval similarity of the matched place.
    pub similarity: f64,
    /// The similarity's scale (the scale drift between the visits).
    pub scale: f64,
    /// Its rotation, degrees, and translation, in the map's units.
    pub rotation_deg: f64,
    /// Its translation's length.
    pub translation: f64,
    /// Whether it relocalised a map begun after a loss of tracking, or a run started from a
    /// saved map, into an earlier one.
    #[serde(default)]
    pub relocalises: bool,
    /// Whether the keyframe it found is a saved map's (`--map`): `match_frame` is then a
    /// frame of the run that saved the map.
    #[serde(default)]
    pub match_saved: bool,
    /// The keyframe's loop-closure time, ms (with the optimisation, if one ran).
    pub ms: f64,
    /// The pose-graph optimisation it started, if one ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimisation: Option<OptimisationStats>,
}

/// One pose-graph optimisation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct OptimisationStats {
    /// Keyframes in the graph.
    pub keyframes: usize,
    /// Loop edges in it.
    pub loops: usize,
    /// Levenberg–Marquardt iterations.
    pub iterations: usize,
    /// Weighted squared error before.
    pub initial_cost: f64,
    /// After.
    pub final_cost: f64,
    /// How far the correction moved the newest keyframe, in the map's units.
    pub shift: f64,
    /// The scale it applied there.
    pub scale: f64,
}

impl LoopStats {
    fn of(frame: &monocle_pipeline::FrameResult, event: &monocle_pipeline::LoopEvent) -> Self {
        let e = &event.edge;
        let s = &e.match_from_query;
        Self {
            frame: e.query_frame,
            match_frame: e.match_frame,
            matches: e.matches,
            inliers: e.inliers,
            similarity: e.similarity as f64,
            scale: s.scale,
            rotation_deg: s.rotation.angle().to_degrees(),
            translation: s.translation.norm(),
            relocalises: e.relocalises,
            match_saved: e.match_saved,
            ms: frame.times.loop_closure.as_secs_f64() * 1e3,
            optimisation: event.optimisation.map(|o| OptimisationStats {
                keyframes: o.keyframes,
                loops: o.loops,
                iterations: o.iterations,
                initial_cost: o.initial_cost,
                final_cost: o.final_cost,
                shift: o.shift,
                scale: o.scale,
            }),
        }
    }
}

impl RunStats {
    /// The statistics of a run, with its accuracy when known.
    pub fn of(output: &RunOutput, ate_sim3: Option<AccuracyStats>) -> Self {
        let stage = |f: fn(&StageTimes) -> Duration| output.stage(f);
        let split = output.keyframe_times();
        Self {
            keyframes: split.keyframes,
            ms_per_keyframe: split.keyframe,
            ms_between_keyframes: split.between,
            frames: output.frames.len(),
            frame_range: [output.range.start, output.range.end],
            interrupted: output.stopped,
            frames_tracked: output.frames_tracked(),
            reinitialisations: output.reinitialisations,
            maps: output.maps,
            stage_failures: output.frames.iter().map(|f| f.failures.len()).sum(),
            landmarks: output.landmarks.len(),
            self_calibrated_camera: output.self_calibrated.as_ref().map(|c| c.describe()),
            ms_per_frame: stage(|t| t.total),
            stages: StageStats {
                pyramid: stage(|t| t.pyramid),
                tracking: stage(|t| t.tracking),
                localisation: stage(|t| t.localisation),
                mapping: stage(|t| t.mapping),
                ba: stage(|t| t.ba),
                loop_closure: stage(|t| t.loop_closure),
                other: stage(|t| {
                    t.total.saturating_sub(
                        t.pyramid + t.tracking + t.localisation + t.mapping + t.ba + t.loop_closure,
                    )
                }),
            },
            loops: output
                .frames
                .iter()
                .filter_map(|f| f.loop_closure.as_ref().map(|e| LoopStats::of(f, e)))
                .collect(),
            loop_closure_final_ms: output.final_loop_closure.as_secs_f64() * 1e3,
            loop_closure_cost: output.loop_closure_cost.map(|c| {
                let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
                let parts = ms(c.retrieve) + ms(c.verify) + ms(c.optimise);
                let stage: f64 = output.frames.iter().map(|f| ms(f.times.loop_closure)).sum();
                LoopClosureCostStats {
                    keyframes: c.keyframes,
                    describe_ms: (stage - parts).max(0.0),
                    retrieve_ms: ms(c.retrieve),
                    verify_ms: ms(c.verify),
                    optimise_ms: ms(c.optimise),
                }
            }),
            ate_sim3,
        }
    }
}
