use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use monocle_optim::bal::read_bal;
use monocle_optim::{bundle_adjust_cameras, BaOptions, LinearSolver, RobustLoss};

/// Robust losses on the command line.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Loss {
    /// Plain least squares.
    Squared,
    /// Huber with --scale.
    Huber,
    /// Cauchy with --scale.
    Cauchy,
}

/// Arguments of `monocle ba`.
#[derive(Debug, Args)]
pub struct BaArgs {
    /// A problem in the BAL text format ("Bundle Adjustment in the Large").
    file: PathBuf,
    /// Iteration cap.
    #[arg(long, default_value_t = 50)]
    iterations: usize,
    /// Robust loss.
    #[arg(long, value_enum, default_value = "huber")]
    loss: Loss,
    /// Scale of the robust loss, in the problem's pixel units.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Hold the first N cameras fixed (the gauge).
    #[arg(long, default_value_t = 1)]
    fix: usize,
}

pub fn run(args: &BaArgs) -> Result<(), Box<dyn std::error::Error>> {
    let t0 = Instant::now();
    let bal = read_bal(&args.file)?;
    let read = t0.elapsed();
    let mut problem = bal.problem;
    problem.fixed_cameras = (0..problem.cameras.len()).map(|i| i < args.fix).collect();
    let loss = match args.loss {
        Loss::Squared => RobustLoss::Squared,
        Loss::Huber => RobustLoss::Huber(args.scale),
        Loss::Cauchy => RobustLoss::Cauchy(args.scale),
    };
    let options = BaOptions {
        loss,
        max_iterations: args.iterations,
        outlier_threshold: 3.0 * args.scale,
        solver: LinearSolver::Auto,
        ..BaOptions::default()
    };
    let s = bundle_adjust_cameras(&mut problem, &bal.intrinsics, &options)?;
    println!(
        "{}: {} cameras, {} points, {} observations (read in {:.3} s)",
        args.file.display(),
        problem.cameras.len(),
        problem.points.len(),
        problem.observations.len(),
        read.as_secs_f64()
    );
    println!(
        "initial cost {:.6e}, RMS {:.4} px",
        s.initial_cost, s.initial_rms
    );
    println!(
        "final cost   {:.6e}, RMS {:.4} px over {} inliers",
        s.final_cost,
        s.final_rms,
        problem.observations.len() - s.num_outliers
    );
    println!(
        "{} iterations ({} accepted steps) in {:.3} s; intrinsics held fixed",
        s.iterations,
        s.accepted_steps,
        s.elapsed.as_secs_f64()
    );
    Ok(())
}
