use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use monocle_eval::{associate, Alignment};
use monocle_io::trajectory::read_trajectory;
use monocle_pipeline::WorldFromCamera;

use crate::output::{check_single_file, SingleFile};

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
    /// Also write the figures as JSON (never over an input, nor over a file monocle did not
    /// write, unless --force).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// With --json: replace a file monocle did not write.
    #[arg(long)]
    pub force: bool,
}

/// The figures of one evaluation, as text and JSON.
pub(crate) struct Evaluation {
    pub text: String,
    pub json: serde_json::Value,
    /// The absolute trajectory error (with the alignment) behind the figures.
    pub ate: monocle_eval::TrajectoryError,
}

/// Evaluates matched pose lists (same length, pose i ↔ pose i): the figures of
/// [`monocle_eval::evaluate`], as text and JSON.
pub(crate) fn evaluate(
    est: &[WorldFromCamera],
    gt: &[WorldFromCamera],
    align: Alignment,
) -> Result<Evaluation, Box<dyn std::error::Error>> {
    let (report, ate) = monocle_eval::evaluate(est, gt, align)?;
    Ok(Evaluation {
        text: report.text(),
        json: serde_json::to_value(&report)?,
        ate,
    })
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
    if let Some(path) = &args.json {
        check_single_file(
            path,
            "--json",
            SingleFile::EvalJson,
            &[&args.estimate, &args.reference],
            args.force,
        )?;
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
        let mut figures = ev.json;
        figures["written_by"] = crate::output::EVAL_WRITTEN_BY.into();
        let json = serde_json::to_string_pretty(&figures)? + "\n";
        monocle_io::atomic::write_atomic(path, json.as_bytes())?;
    }
    Ok(())
}
