//! `monocle run --odometry`: the VO's trajectory fused with wheel odometry into metric poses
//! (`monocle-fusion`), and what is written about it: `trajectory_vision.tum`,
//! `trajectory_odometry.tum`, `scale.png` and the `fusion` block of `stats.json`.

use std::path::{Path, PathBuf};

use monocle_datasets::Dataset;
use monocle_eval::{absolute_trajectory_error, Alignment};
use monocle_fusion::{
    camera_poses_of_vehicle, check_consistency, fuse, Consistency, Fused, FusionConfig, GapBridge,
    OdometryGap, OdometryKind, OdometryLog, StepSource, VisualFrame,
};
use monocle_pipeline::{FrameStatus, WorldFromCamera};
use monocle_run::RunOutput;
use plotters::style::RGBColor;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// An odometry log to fuse, and how.
#[derive(Debug, Clone)]
pub struct OdometryInput {
    /// The file.
    pub path: PathBuf,
    /// Its samples.
    pub log: OdometryLog,
    /// The `[odometry]` section of the config.
    pub config: FusionConfig,
}

impl OdometryInput {
    /// Reads `path` with `config`.
    pub fn read(path: &Path, config: FusionConfig) -> Res<Self> {
        config.validate()?;
        Ok(Self {
            path: path.to_path_buf(),
            log: OdometryLog::read(path)?,
            config,
        })
    }
}

/// A fused run.
#[derive(Debug, Clone)]
pub struct FusionRun {
    /// The filter's output (metric poses, scale).
    pub fused: Fused,
    /// Dead reckoning on the odometry alone, where the log has poses and covers the frame.
    pub dead_reckoning: Option<Vec<Option<WorldFromCamera>>>,
    /// The gaps of the log between the frames, bridged by its relative pose across each.
    pub gaps: Vec<OdometryGap>,
    /// The log and config it used.
    pub input: OdometryInput,
    /// Whether vision and odometry describe the same motion.
    pub consistency: Consistency,
}

/// What each frame's VO pose is worth to the filter. Bootstrap frames before the first map
/// are real poses when the backfill posed them (their positions differ), placeholders
/// otherwise; frames after a loss are placeholders until the map is re-initialised, which
/// starts a new scale.
fn visual_frames(output: &RunOutput, poses: &[WorldFromCamera]) -> Vec<VisualFrame> {
    let mut out = Vec::with_capacity(poses.len());
    let mut lost = false;
    for (k, f) in output.frames.iter().enumerate() {
        let moved = k > 0 && poses[k].translation() != poses[k - 1].translation();
        let previous = out.last().copied();
        let frame = match f.status {
            FrameStatus::Tracked if !lost => VisualFrame::Posed,
            FrameStatus::Initialised => {
                let continues = !lost && previous == Some(VisualFrame::Posed);
                lost = false;
                if continues {
                    VisualFrame::Posed
                } else {
                    VisualFrame::NewScale
                }
            }
            FrameStatus::Bootstrapping if !lost && moved => VisualFrame::Posed,
            FrameStatus::Lost => {
                lost = true;
                VisualFrame::Placeholder
            }
            _ => VisualFrame::Placeholder,
        };
        out.push(frame);
    }
    out
}

/// Fuses a finished run with the odometry.
pub fn fuse_run(ds: &dyn Dataset, output: &RunOutput, input: &OdometryInput) -> Res<FusionRun> {
    let poses = output.poses();
    let times = crate::odometry::frame_times(ds)[output.range.clone()].to_vec();
    let steps = input.log.steps(&times, input.config.max_gap)?;
    let gaps = input.log.gaps(&times, input.config.max_gap);
    let frames = visual_frames(output, &poses);
    let fused = fuse(&poses, &frames, &steps, &gaps, &input.config)?;
    let consistency = check_consistency(&poses, &frames, &steps, &input.config);
    for problem in &consistency.problems {
        tracing::warn!(
            "{}: {problem}; the fused trajectory is not to be trusted",
            input.path.display()
        );
    }
    let dead_reckoning = input
        .log
        .poses_at(&times)
        .map(|v| camera_poses_of_vehicle(&v, &input.config));
    let covered = steps.iter().filter(|s| s.is_some()).count();
    if covered < steps.len() {
        let bridged = fused
            .gaps
            .iter()
            .filter(|g| matches!(g, GapBridge::Applied(_)))
            .count();
        tracing::warn!(
            "{}: the odometry covers {covered} of {} frame steps; the rest coast on vision ({bridged} of {} gaps bridged by the log's relative pose across them)",
            input.path.display(),
            steps.len(),
            gaps.len()
        );
    }
    Ok(FusionRun {
        fused,
        dead_reckoning,
        gaps,
        input: input.clone(),
        consistency,
    })
}

/// The SE(3)-aligned ATE of `est` against the ground truth at the same frames (`None` where
/// the estimate has no pose, or without ground truth).
fn se3_ate(est: &[Option<WorldFromCamera>], gt: &[WorldFromCamera]) -> Option<f64> {
    let (e, g): (Vec<_>, Vec<_>) = est
        .iter()
        .zip(gt)
        .filter_map(|(e, g)| e.map(|e| (e, *g)))
        .unzip();
    (e.len() >= 3)
        .then(|| absolute_trajectory_error(&e, &g, Alignment::Se3).ok())
        .flatten()
        .map(|a| a.translation.rmse)
}

impl FusionRun {
    /// The `fusion` block of `stats.json`: the final scale, the sources of the steps, and with
    /// ground truth the metric checks (fused and dead reckoning SE(3)-aligned, vision and
    /// fused Sim(3)-aligned, and the fused trajectory's Sim(3) scale).
    pub fn json(&self, output: &RunOutput, gt: Option<&[WorldFromCamera]>) -> serde_json::Value {
        let count = |s: StepSource| self.fused.sources.iter().filter(|x| **x == s).count();
        let last = self.fused.scale.iter().rev().flatten().next();
        let mut json = serde_json::json!({
            "odometry": self.input.path.display().to_string(),
            "kind": match self.input.log.kind() { OdometryKind::Pose => "pose", OdometryKind::Speed => "speed" },
            "final_scale": last.map(|s| s.0),
            "final_log_scale_sigma": last.map(|s| s.1),
            "steps": { "fused": count(StepSource::Fused), "vision_only": count(StepSource::Vision),
                       "odometry_only": count(StepSource::Odometry), "held": count(StepSource::Held) },
            "gaps": self.gaps.iter().zip(&self.fused.gaps).map(|(g, b)| {
                let (bridged, chi2) = match b {
                    GapBridge::Applied(c) => ("applied", Some(*c)),
                    GapBridge::Rejected(c) => ("rejected", Some(*c)),
                    GapBridge::Unavailable => ("unavailable", None),
                };
                serde_json::json!({ "from_frame": g.from + output.range.start, "to_frame": g.to + output.range.start,
                                    "bridge": bridged, "chi2": chi2 })
            }).collect::<Vec<_>>(),
            "config": &self.input.config,
            "consistency": &self.consistency,
            "consistent": self.consistency.is_consistent(),
        });
        if let Some(gt) = gt {
            let fused: Vec<_> = self.fused.poses.iter().map(|p| Some(*p)).collect();
            let sim3 =
                |e: &[WorldFromCamera]| absolute_trajectory_error(e, gt, Alignment::Sim3).ok();
            let vision = sim3(&output.poses());
            let fused_sim3 = sim3(&self.fused.poses);
            json["accuracy"] = serde_json::json!({
                "fused_ate_se3": se3_ate(&fused, gt),
                "dead_reckoning_ate_se3": self.dead_reckoning.as_ref().and_then(|d| se3_ate(d, gt)),
                "vision_ate_sim3": vision.map(|a| a.translation.rmse),
                "fused_ate_sim3": fused_sim3.as_ref().map(|a| a.translation.rmse),
                "fused_sim3_scale": fused_sim3.map(|a| a.alignment.scale),
            });
        }
        json
    }

    /// The summary line's addition, from the run's `fusion` block ([`Self::json`]): the scale,
    /// the SE(3) errors when there is ground truth, and what is inconsistent between the two
    /// sources (said even under `--quiet`: the summary is always printed).
    pub fn summary(j: &serde_json::Value) -> String {
        let mut s = match j["final_scale"].as_f64() {
            Some(v) => format!("fused with odometry (scale {v:.4} m per unit)"),
            None => "fused with odometry (scale never estimated)".to_string(),
        };

        if let Some(a) = j.get("accuracy") {
            if let Some(f) = a["fused_ate_se3"].as_f64() {
                s += &format!(", metric ATE {f:.4} m (SE(3)-aligned)");
            }
            if let Some(d) = a["dead_reckoning_ate_se3"].as_f64() {
                s += &format!(", dead reckoning {d:.4} m");
            }
        }
        let problems = j["consistency"]["problems"].as_array().cloned();
        for p in problems
            .unwrap_or_default()
            .iter()
            .filter_map(|p| p.as_str())
        {
            s += &format!("; WARNING: {p}; the fused trajectory is not to be trusted");
        }
        s
    }

    /// `scale.png`: the scale over the frames with its one-sigma band.
    pub fn plot_scale(&self, path: &Path) -> Res<()> {
        let pick = |f: fn((f64, f64)) -> f64| -> Vec<f64> {
            self.fused
                .scale
                .iter()
                .map(|s| s.map_or(f64::NAN, f))
                .collect()
        };
        monocle_plot::series(
            path,
            "visual scale (metres per VO unit) estimated from the odometry",
            "scale",
            &[
                ("scale", RGBColor(200, 30, 30), pick(|(s, _)| s)),
                (
                    "+1 sigma",
                    RGBColor(240, 160, 160),
                    pick(|(s, l)| s * l.exp()),
                ),
                (
                    "-1 sigma",
                    RGBColor(240, 160, 160),
                    pick(|(s, l)| s * (-l).exp()),
                ),
            ],
        )
    }
}
