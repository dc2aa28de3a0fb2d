//! The figures `monocle eval` reports for one trajectory: the ATE (with its alignment), the
//! RPE over one frame and over a tenth of the trajectory, and KITTI-devkit segment errors.

use monocle_geometry::WorldFromCamera;
use serde::Serialize;

use crate::{
    absolute_trajectory_error, path_length, relative_pose_error, segment_errors, Alignment,
    EvalError, TrajectoryError,
};

/// The ATE figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AteFigures {
    /// Root mean square of the per-pose translation errors.
    pub rmse: f64,
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// Largest.
    pub max: f64,
    /// RMSE of the rotation errors relative to the first pose, degrees.
    pub rotation_rmse_deg: f64,
}

/// One frame's relative pose error.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RpeFigures {
    /// RMSE of the relative translation errors (after the alignment's scale).
    pub translation_rmse: f64,
    /// RMSE of the relative rotation errors, degrees.
    pub rotation_rmse_deg: f64,
}

/// The relative pose error over a window of frames.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RpeWindowFigures {
    /// The window, in frames.
    pub frames: usize,
    /// RMSE of the relative translation errors.
    pub translation_rmse: f64,
    /// RMSE of the relative rotation errors, degrees.
    pub rotation_rmse_deg: f64,
}

/// The errors over segments of one length.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentFigures {
    /// Segment length (reference units).
    pub length: f64,
    /// Number of segments.
    pub count: usize,
    /// Mean translation error, percent of the length.
    pub t_rel_percent: f64,
    /// Mean rotation error, degrees per 100 units.
    pub r_rel_deg_per_100: f64,
}

/// Every figure of one evaluation (the fields of `eval.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Matched poses.
    pub poses: usize,
    /// Length of the reference path.
    pub path_length: f64,
    /// The alignment's scale.
    pub scale: f64,
    /// Absolute trajectory error.
    pub ate: AteFigures,
    /// Relative pose error from one frame to the next.
    pub rpe_1_frame: RpeFigures,
    /// Relative pose error over a tenth of the trajectory.
    pub rpe_window: RpeWindowFigures,
    /// KITTI-devkit segments: 100..800 m when the path is 200 m or longer, else tenths of it.
    pub segments: Vec<SegmentFigures>,
    /// Mean of the segments' `t_rel_percent`.
    pub t_rel_percent: f64,
    /// Mean of the segments' `r_rel_deg_per_100`.
    pub r_rel_deg_per_100: f64,
    /// The reference's own white position noise, estimated through the estimate (see
    /// [`crate::reference_noise`]): about the ATE a perfect estimate would score. 0 with fewer than
    /// three poses.
    pub reference_noise: f64,
    /// The translation error of every pose.
    pub per_pose_error: Vec<f64>,
}

/// Evaluates matched pose lists (same length, pose `i` ↔ pose `i`), returning the figures and
/// the absolute trajectory error behind them.
pub fn evaluate(
    estimate: &[WorldFromCamera],
    reference: &[WorldFromCamera],
    align: Alignment,
) -> Result<(Report, TrajectoryError), EvalError> {
    let ate = absolute_trajectory_error(estimate, reference, align)?;
    let scale = ate.alignment.scale;
    let length = path_length(reference);
    let rpe1 = relative_pose_error(estimate, reference, 1, scale)?;
    let lengths: Vec<f64> = if length >= 200.0 {
        (1..=8).map(|k| 100.0 * k as f64).collect()
    } else {
        (1..=5)
            .map(|k| length * k as f64 / 10.0)
            .filter(|l| *l > 0.0)
            .collect()
    };
    let segments = segment_errors(
        estimate,
        reference,
        &lengths,
        10.min(reference.len().max(1)),
        scale,
    )?;
    let window = (reference.len() / 10).max(1);
    let rpe_w = relative_pose_error(estimate, reference, window, scale)?;
    let mean = |f: fn(&crate::SegmentError) -> f64| {
        if segments.is_empty() {
            0.0
        } else {
            segments.iter().map(f).sum::<f64>() / segments.len() as f64
        }
    };
    let t = &ate.translation;
    let report = Report {
        poses: reference.len(),
        path_length: length,
        scale,
        ate: AteFigures {
            rmse: t.rmse,
            mean: t.mean,
            median: t.median,
            max: t.max,
            rotation_rmse_deg: ate.rotation.rmse.to_degrees(),
        },
        rpe_1_frame: RpeFigures {
            translation_rmse: rpe1.translation.rmse,
            rotation_rmse_deg: rpe1.rotation.rmse.to_degrees(),
        },
        rpe_window: RpeWindowFigures {
            frames: window,
            translation_rmse: rpe_w.translation.rmse,
            rotation_rmse_deg: rpe_w.rotation.rmse.to_degrees(),
        },
        segments: segments
            .iter()
            .map(|s| SegmentFigures {
                length: s.length,
                count: s.count,
                t_rel_percent: s.translation_percent,
                r_rel_deg_per_100: s.rotation_deg_per_100,
            })
            .collect(),
        t_rel_percent: mean(|s| s.translation_percent),
        r_rel_deg_per_100: mean(|s| s.rotation_deg_per_100),
        reference_noise: ate.reference_noise.map_or(0.0, |n| n.sigma),
        per_pose_error: ate.per_pose.clone(),
    };
    Ok((report, ate))
}

impl Report {
    /// The figures as `monocle eval` prints them.
    pub fn text(&self) -> String {
        let a = &self.ate;
        let mut text = format!(
            "poses {}   path length {:.3}   alignment scale {:.6}\n\
             ATE   rmse {:.6}  mean {:.6}  median {:.6}  max {:.6}\n\
             ATE rotation (relative to the first pose) rmse {:.4} deg\n\
             RPE 1 frame        translation rmse {:.6}  rotation rmse {:.4} deg\n\
             RPE {} frames   translation rmse {:.6}  rotation rmse {:.4} deg\n\
             reference noise {:.6} (white, from second differences: about the ATE of a perfect estimate)\n",
            self.poses,
            self.path_length,
            self.scale,
            a.rmse,
            a.mean,
            a.median,
            a.max,
            a.rotation_rmse_deg,
            self.rpe_1_frame.translation_rmse,
            self.rpe_1_frame.rotation_rmse_deg,
            self.rpe_window.frames,
            self.rpe_window.translation_rmse,
            self.rpe_window.rotation_rmse_deg,
            self.reference_noise,
        );
        for s in &self.segments {
            text += &format!(
                "segment {:8.2}: t_rel {:7.3} %   r_rel {:8.4} deg/100   ({} segments)\n",
                s.length, s.t_rel_percent, s.r_rel_deg_per_100, s.count
            );
        }
        if !self.segments.is_empty() {
            text += &format!(
                "segments mean: t_rel {:.3} %   r_rel {:.4} deg/100\n",
                self.t_rel_percent, self.r_rel_deg_per_100
            );
        }
        text
    }
}
