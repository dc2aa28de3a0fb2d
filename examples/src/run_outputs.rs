//! What a run writes into its output folder (trajectories, map, frames.csv, stats.json, the
//! report, the recordings), for a dataset's run and a live one alike.

use std::path::Path;

use monocle_camera::Distortion;
use monocle_datasets::Dataset;
use monocle_eval::Alignment;
use monocle_io::{atomic, ply, trajectory};
use monocle_pipeline::{PipelineConfig, WorldFromCamera};
use monocle_run::{AccuracyStats, RunOutput, RunStats};

use crate::eval::evaluate;
use crate::fusion::OdometryInput;
use crate::run_args::RunArgs;

#[cfg(feature = "rerun")]
pub(crate) use monocle_rerun::{ground_truth_in_estimate, RerunLog};

/// Without the `rerun` feature no recording is ever started: the type stands in for it.
#[cfg(not(feature = "rerun"))]
pub(crate) enum RerunLog {}

#[cfg(not(feature = "rerun"))]
impl RerunLog {
    pub fn frame(
        &mut self,
        _: &monocle_pipeline::FrameResult,
        _: &monocle_pipeline::VisualOdometry,
        _: &image::GrayImage,
    ) -> Result<(), Box<dyn std::error::Error>> {
        match *self {}
    }

    pub fn finish(
        self,
        _: &[WorldFromCamera],
        _: &[nalgebra::Point3<f64>],
        _: Option<Vec<nalgebra::Point3<f64>>>,
    ) -> Result<String, Box<dyn std::error::Error>> {
        match self {}
    }
}

#[cfg(not(feature = "rerun"))]
fn ground_truth_in_estimate(
    _: &[WorldFromCamera],
    _: &monocle_eval::Similarity,
) -> Vec<nalgebra::Point3<f64>> {
    Vec::new()
}

/// Frames localised against a map below which a run reports no trajectory error.
const MIN_FRAMES_FOR_ATE: usize = 3;

/// What [`write_outputs`] writes from, and where.
pub(crate) struct Outputs<'a> {
    pub ds: &'a dyn Dataset,
    pub output: &'a RunOutput,
    pub config: &'a PipelineConfig,
    /// How the report names the dataset.
    pub label: &'a str,
    /// The claimed output folder, put in place at the end.
    pub folder: crate::output::OutputDir,
    /// How messages name it (`--out` as given).
    pub shown: &'a Path,
    pub odometry: Option<&'a OdometryInput>,
    pub record: Option<crate::record::Recorder>,
    pub rerun: Option<RerunLog>,
    /// The run's wall time, seconds.
    pub wall: f64,
    /// A live run's counts, for stats.json's `live` and the summary.
    pub live: Option<serde_json::Value>,
}

/// Writes a run's files into its output folder and puts them in place; returns the summary
/// line.
pub(crate) fn write_outputs(o: Outputs) -> Result<String, Box<dyn std::error::Error>> {
    let Outputs {
        ds,
        output,
        config,
        label,
        folder,
        shown,
        odometry,
        record,
        rerun,
        wall,
        live,
    } = o;
    let out = folder.path();
    let fusion = odometry
        .as_ref()
        .map(|o| crate::fusion::fuse_run(ds, output, o))
        .transpose()?;
    // With odometry, the outputs are the fused metric poses; the VO's go beside them.
    let poses = fusion
        .as_ref()
        .map_or_else(|| output.poses(), |f| f.fused.poses.clone());
    let stamped = |poses: &[WorldFromCamera]| -> Vec<trajectory::StampedPose> {
        output
            .trajectory
            .iter()
            .zip(poses)
            .map(|(s, p)| trajectory::StampedPose {
                timestamp: s.timestamp.clone(),
                pose: *p,
            })
            .collect()
    };
    trajectory::write_tum(&out.join("trajectory.tum"), &stamped(&poses))?;
    // Each frame's pose as it was reported at that frame (before later refinements and loop
    // closures).
    let online: Vec<WorldFromCamera> = output.frames.iter().map(|f| f.pose).collect();
    trajectory::write_tum(&out.join("trajectory_online.tum"), &stamped(&online))?;
    trajectory::write_kitti(&out.join("trajectory.kitti"), &poses)?;
    if let Some(f) = &fusion {
        trajectory::write_tum(&out.join("trajectory_vision.tum"), &output.trajectory)?;
        if let Some(dr) = &f.dead_reckoning {
            let covered: Vec<_> = output
                .trajectory
                .iter()
                .zip(dr)
                .filter_map(|(s, p)| {
                    p.map(|pose| trajectory::StampedPose {
                        timestamp: s.timestamp.clone(),
                        pose,
                    })
                })
                .collect();
            trajectory::write_tum(&out.join("trajectory_odometry.tum"), &covered)?;
        }
        f.plot_scale(&out.join("scale.png"))?;
    }
    ply::write_ply(&out.join("map.ply"), &output.landmarks, None)?;
    let mut csv = String::from(
        "index,status,tracked,inliers,keypoints,candidates,new_landmarks,ms,keyframe,pyramid_ms,tracking_ms,localisation_ms,mapping_ms,ba_ms,loop_closure_ms\n",
    );
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    for f in &output.frames {
        let t = &f.times;
        csv += &format!(
            "{},{},{},{},{},{},{},{:.3},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}\n",
            output.range.start + f.index,
            f.status.name(),
            f.tracked,
            f.inliers,
            f.keypoints,
            f.candidates,
            f.new_landmarks,
            ms(t.total),
            u8::from(f.keyframe),
            ms(t.pyramid),
            ms(t.tracking),
            ms(t.localisation),
            ms(t.mapping),
            ms(t.ba),
            ms(t.loop_closure),
        );
    }
    atomic::write_atomic(&out.join("frames.csv"), csv.as_bytes())?;
    // An ATE needs an estimate: fewer than three frames localised against a map (a sequence
    // that never initialised) have none worth aligning.
    let evaluable = output.frames_tracked() >= MIN_FRAMES_FOR_ATE;
    if output.frames_tracked() == 0 {
        tracing::warn!(
            "no map was ever initialised: all {} frames stayed bootstrapping, so the trajectory is a placeholder; the frames may lack texture (blank, saturated or noise) or the camera did not move enough",
            output.frames.len()
        );
    }
    if ds.ground_truth().is_some() && !evaluable {
        tracing::warn!(
            tracked = output.frames_tracked(),
            "fewer than {MIN_FRAMES_FOR_ATE} frames were localised: no trajectory error"
        );
    }
    // The outputs are worth keeping when the ground truth cannot be aligned to (one that
    // never moves): say why there is no error figure instead of failing the run.
    let evaluation = ds.ground_truth().filter(|_| evaluable).and_then(|gt| {
        match evaluate(&poses, &gt[output.range.clone()], Alignment::Sim3) {
            Ok(e) => Some(e),
            Err(e) => {
                tracing::warn!("no trajectory error: {e}");
                None
            }
        }
    });
    let ate = evaluation.as_ref().map(|e| &e.ate);
    let accuracy = ate.map(|a| AccuracyStats {
        rmse: a.translation.rmse,
        rotation_rmse_rad: a.rotation.rmse,
    });
    let stats = RunStats::of(output, accuracy);
    let gt = ds.ground_truth().map(|g| &g[output.range.clone()]);
    let mut stats_json = serde_json::to_value(&stats)?;
    let fusion_json = fusion.as_ref().map(|f| f.json(output, gt));
    if let Some(j) = &fusion_json {
        stats_json["fusion"] = j.clone();
    }
    if let Some(j) = &live {
        stats_json["live"] = j.clone();
    }
    atomic::write_atomic(
        &out.join("stats.json"),
        (serde_json::to_string_pretty(&stats_json)? + "\n").as_bytes(),
    )?;
    crate::report::write_all(&crate::report::Run {
        out,
        dataset_path: label,
        ds,
        output,
        config,
        stats: &stats,
        evaluation: evaluation.as_ref(),
        poses: &poses,
        fusion: fusion.as_ref(),
    })?;
    let total = output.stage(|t| t.total);
    let mut line = format!(
        "{} frames ({} tracked, {} re-initialisations), {} landmarks, {:.2} ms/frame median ({:.2} p90), {:.1} s",
        output.frames.len(),
        output.frames_tracked(),
        output.reinitialisations,
        output.landmarks.len(),
        total.median_ms,
        total.p90_ms,
        wall
    );
    if let Some(a) = ate {
        line += &format!(", ATE {:.4} m (Sim(3)-aligned RMSE)", a.translation.rmse);
        // Said when the ground truth's own noise is a fair part of the error.
        let noise = a.reference_noise.map(|n| n.sigma);
        if let Some(n) = noise.filter(|n| *n > 0.5 * a.translation.rmse) {
            line += &format!(" (the ground truth's own noise alone scores about {n:.4} m)");
        }
    }
    if let Some(j) = &fusion_json {
        line += &format!(", {}", crate::fusion::FusionRun::summary(j));
    }
    if let Some(Distortion::RadialTangential { k1, .. }) =
        output.self_calibrated.as_ref().map(|c| c.distortion())
    {
        line += &format!(", lens self-calibrated to k1 {k1:.4}");
    }
    folder.commit()?;
    line += &format!(" -> {}", shown.display());
    if let Some(rec) = record {
        line += &format!("\nrecord: {}", rec.finish(&poses, &output.landmarks)?);
    }
    if let Some(rr) = rerun {
        let gt = ds
            .ground_truth()
            .zip(ate)
            .map(|(g, a)| ground_truth_in_estimate(&g[output.range.clone()], &a.alignment));
        line += &format!("\nrerun: {}", rr.finish(&poses, &output.landmarks, gt)?);
    }
    Ok(line)
}

/// The Rerun recording the flags ask for, started; `None` when none does. Without the
/// `rerun` feature the flags are refused, saying how to build it.
pub(crate) fn rerun_log(
    args: &RunArgs,
    camera: &monocle_camera::Camera,
    inputs: &[&Path],
    start: usize,
) -> Result<Option<RerunLog>, Box<dyn std::error::Error>> {
    let wanted = args.rerun.is_some() || args.rerun_spawn || args.rerun_connect.is_some();
    if !wanted {
        return Ok(None);
    }
    #[cfg(feature = "rerun")]
    {
        use monocle_rerun::RerunTarget;
        let target = if let Some(path) = &args.rerun {
            crate::output::check_single_file(
                path,
                "--rerun",
                crate::output::SingleFile::RerunRecording,
                inputs,
                args.force,
            )?;
            RerunTarget::File(path.clone())
        } else if args.rerun_spawn {
            RerunTarget::Spawn
        } else {
            let url = args.rerun_connect.clone().unwrap_or_default();
            RerunTarget::Connect((!url.is_empty()).then_some(url))
        };
        Ok(Some(RerunLog::create(&target, camera, start)?))
    }
    #[cfg(not(feature = "rerun"))]
    {
        let _ = (camera, inputs, start);
        Err("--rerun, --rerun-spawn and --rerun-connect need a monocle built with Rerun: `cargo install --path examples --features rerun` (or `cargo run --release -p monocle --features rerun -- run ...`)".into())
    }
}
