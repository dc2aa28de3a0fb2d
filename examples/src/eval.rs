use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use monocle_eval::{
    absolute_trajectory_error, associate, relative_pose_error, segment_errors, Alignment,
};
use monocle_io::trajectory::read_trajectory;
use monocle_pipeline::WorldFromCamera;

/// Alignment on the command line.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Align {
    /// Rotation, translation and scale (monocular; `evo_ape -as`).
    Sim3,
    /// Rotation and translation (`evo_ape -a`).
    Se3,
    /// None.
    None,
}

/// Arguments of `monocle eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Estimated trajectory (TUM, KITTI, or EuRoC .csv).
    pub estimate: PathBuf,
    /// Reference trajectory (TUM, KITTI, or EuRoC .csv).
    pub reference: PathBuf,
    /// Alignment before the errors are measured.
    #[arg(long, value_enum, default_value = "sim3")]
    pub align: Align,
    /// Largest timestamp difference when matching poses by time (seconds).
    #[arg(long, default_value_t = 0.01)]
    pub max_dt: f64,
    /// Also write the figures as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The figures of one evaluation, as text and JSON.
pub struct Evaluation {
    pub text: String,
    pub json: serde_json::Value,
    /// The absolute trajectory error (with the alignment) behind the figures.
    pub ate: monocle_eval::TrajectoryError,
}

/// Evaluates matched pose lists (same length, pose i ↔ pose i).
pub fn evaluate(
    est: &[WorldFromCamera],
    gt: &[WorldFromCamera],
    align: Alignment,
) -> Result<Evaluation, Box<dyn std::error::Error>> {
    let ate = absolute_trajectory_error(est, gt, align)?;
    let scale = ate.alignment.scale;
    let length = monocle_eval::path_length(gt);
    let rpe1 = relative_pose_error(est, gt, 1, scale)?;
    // KITTI devkit segments (100..800 m) when the path is long enough; otherwise tenths of it.
    let lengths: Vec<f64> = if length >= 200.0 {
        (1..=8).map(|k| 100.0 * k as f64).collect()
    } else {
        (1..=5)
            .map(|k| length * k as f64 / 10.0)
            .filter(|l| *l > 0.0)
            .collect()
    };
    let segments = segment_errors(est, gt, &lengths, 10.min(gt.len().max(1)), scale)?;
    let window = (gt.len() / 10).max(1);
    let rpe_w = relative_pose_error(est, gt, window, scale)?;
    let mean = |f: fn(&monocle_eval::SegmentError) -> f64| {
        if segments.is_empty() {
            0.0
        } else {
            segments.iter().map(f).sum::<f64>() / segments.len() as f64
        }
    };
    let (t_rel, r_rel) = (
        mean(|s| s.translation_percent),
        mean(|s| s.rotation_deg_per_100),
    );
    let t = &ate.translation;
    let mut text = format!(
        "poses {}   path length {length:.3}   alignment scale {scale:.6}\n\
         ATE   rmse {:.6}  mean {:.6}  median {:.6}  max {:.6}\n\
         ATE rotation (relative to the first pose) rmse {:.4} deg\n\
         RPE 1 frame        translation rmse {:.6}  rotation rmse {:.4} deg\n\
         RPE {window} frames   translation rmse {:.6}  rotation rmse {:.4} deg\n",
        gt.len(),
        t.rmse,
        t.mean,
        t.median,
        t.max,
        ate.rotation.rmse.to_degrees(),
        rpe1.translation.rmse,
        rpe1.rotation.rmse.to_degrees(),
        rpe_w.translation.rmse,
        rpe_w.rotation.rmse.to_degrees(),
    );
    for s in &segments {
        text += &format!(
            "segment {:8.2}: t_rel {:7.3} %   r_rel {:8.4} deg/100   ({} segments)\n",
            s.length, s.translation_percent, s.rotation_deg_per_100, s.count
        );
    }
    if !segments.is_empty() {
        text += &format!("segments mean: t_rel {t_rel:.3} %   r_rel {r_rel:.4} deg/100\n");
    }
    let json = serde_json::json!({
        "poses": gt.len(),
        "path_length": length,
        "scale": scale,
        "ate": { "rmse": t.rmse, "mean": t.mean, "median": t.median, "max": t.max,
                 "rotation_rmse_deg": ate.rotation.rmse.to_degrees() },
        "rpe_1_frame": { "translation_rmse": rpe1.translation.rmse, "rotation_rmse_deg": rpe1.rotation.rmse.to_degrees() },
        "rpe_window": { "frames": window, "translation_rmse": rpe_w.translation.rmse, "rotation_rmse_deg": rpe_w.rotation.rmse.to_degrees() },
        "segments": segments.iter().map(|s| serde_json::json!({
            "length": s.length, "count": s.count, "t_rel_percent": s.translation_percent, "r_rel_deg_per_100": s.rotation_deg_per_100,
        })).collect::<Vec<_>>(),
        "t_rel_percent": t_rel,
        "r_rel_deg_per_100": r_rel,
        "per_pose_error": ate.per_pose,
    });
    Ok(Evaluation { text, json, ate })
}

/// Orders stamped poses by time, stably: a file with swapped lines matches as its sorted
/// self, and poses sharing a timestamp keep their file order (evo's argmin takes the first).
fn sort_by_time(poses: &mut [monocle_io::trajectory::StampedPose]) {
    poses.sort_by(|a, b| a.timestamp.cmp(&b.timestamp));
}

/// Warns when timestamps repeat in a sorted trajectory: which pose such a stamp matches is
/// ambiguous. evo keeps them (its own EuRoC and TUM test files have some), and so do we, to
/// give its figures.
fn warn_on_repeated_timestamps(path: &Path, poses: &[monocle_io::trajectory::StampedPose]) {
    let repeats: Vec<_> = poses
        .windows(2)
        .filter(|w| w[0].timestamp == w[1].timestamp)
        .map(|w| &w[1].timestamp)
        .collect();
    if let Some(first) = repeats.first() {
        tracing::warn!(
            "{}: {} poses repeat the timestamp of the pose before them (first {first}): which of them a pose matches is ambiguous; they are kept, as evo keeps them",
            path.display(),
            repeats.len()
        );
    }
}

pub fn run(args: &EvalArgs) -> Result<(), Box<dyn std::error::Error>> {
    if !(args.max_dt.is_finite() && args.max_dt >= 0.0) {
        return Err(format!("--max-dt must be a finite number ≥ 0, got {}", args.max_dt).into());
    }
    let (mut est, est_stamped) = read_trajectory(&args.estimate)?;
    let (mut gt, gt_stamped) = read_trajectory(&args.reference)?;
    let pairs: Vec<(usize, usize)> = if est_stamped && gt_stamped {
        sort_by_time(&mut est);
        sort_by_time(&mut gt);
        warn_on_repeated_timestamps(&args.estimate, &est);
        warn_on_repeated_timestamps(&args.reference, &gt);
        let te: Vec<f64> = est.iter().map(|p| p.timestamp.value()).collect();
        let tg: Vec<f64> = gt.iter().map(|p| p.timestamp.value()).collect();
        associate(&te, &tg, args.max_dt)
    } else {
        if est.len() != gt.len() {
            return Err(format!(
                "{} has {} poses and {} has {}: without timestamps on both sides, poses are matched by index",
                args.estimate.display(),
                est.len(),
                args.reference.display(),
                gt.len()
            )
            .into());
        }
        (0..est.len()).map(|i| (i, i)).collect()
    };
    if pairs.len() < 2 {
        return Err(format!(
            "only {} poses could be matched (check --max-dt and the timestamps)",
            pairs.len()
        )
        .into());
    }
    let e: Vec<WorldFromCamera> = pairs.iter().map(|&(i, _)| est[i].pose).collect();
    let g: Vec<WorldFromCamera> = pairs.iter().map(|&(_, j)| gt[j].pose).collect();
    let align = match args.align {
        Align::Sim3 => Alignment::Sim3,
        Align::Se3 => Alignment::Se3,
        Align::None => Alignment::None,
    };
    let ev = evaluate(&e, &g, align)?;
    print!(
        "matched {} of {} estimated poses\n{}",
        pairs.len(),
        est.len(),
        ev.text
    );
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&ev.json)? + "\n";
        monocle_io::atomic::write_atomic(path, json.as_bytes())?;
    }
    Ok(())
}
