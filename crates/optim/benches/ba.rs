//! Bundle adjustment on synthetic problems: a sliding window (10 frames, 1000 landmarks, seen
//! by every frame, and the same with tracks of 5 frames: ~5000 observations) and a larger
//! BAL-sized problem (60 cameras, 6000 points) on the sparse path;
//! and two BAL problems rendered by the sim crate (forward motion) through the BAL reader: a
//! window of 10 frames x 1000 points (~5000 observations) and 30 frames x 3000 points. Each
//! iteration solves from the same perturbed start. The rendered problems' starts are written to
//! `target/bench-data/optim/*.bal`, so that `scripts/bench_ceres_ba.py` solves the same
//! problems with Ceres in the same run.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use monocle_optim::bal::{bal_string, parse_bal};
use monocle_optim::synthetic::{perturb, window_with_tracks, K};
use monocle_optim::{
    bundle_adjust, bundle_adjust_cameras, BaOptions, BaSummary, BundleProblem, LinearSolver,
    RobustLoss,
};

/// Prints the size of a problem and what a solve did to it.
fn report(name: &str, p: &BundleProblem, s: &BaSummary) {
    eprintln!(
        "{name}: {} cameras, {} points, {} observations; RMS {:.3} -> {:.3} px in {} iterations",
        p.cameras.len(),
        p.points.len(),
        p.observations.len(),
        s.initial_rms,
        s.final_rms,
        s.iterations
    );
}

fn benches(c: &mut Criterion) {
    for (name, cams, points, track, solver) in [
        (
            "ba_window_10x1000",
            10,
            1000,
            usize::MAX,
            LinearSolver::Dense,
        ),
        (
            "ba_window_10x1000_tracks5",
            10,
            1000,
            5,
            LinearSolver::Dense,
        ),
        (
            "ba_large_60x6000_sparse",
            60,
            6000,
            usize::MAX,
            LinearSolver::Sparse,
        ),
    ] {
        let (mut start, _, _) = window_with_tracks(1, cams, points, 0.5, track);
        perturb(&mut start, 2);
        let options = BaOptions {
            loss: RobustLoss::Huber(1.0),
            max_iterations: 10,
            solver,
            ..BaOptions::default()
        };
        let mut check = start.clone();
        let s = bundle_adjust(&mut check, &K, &options).unwrap();
        report(name, &start, &s);
        c.bench_function(name, |b| {
            b.iter_batched(
                || start.clone(),
                |mut p| bundle_adjust(&mut p, &K, &options).unwrap(),
                criterion::BatchSize::LargeInput,
            )
        });
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-data/optim");
    let _ = std::fs::create_dir_all(&dir);
    for (name, frames, points) in [
        ("ba_rendered_window_10x1000", 10, 1000),
        ("ba_rendered_bal_30x3000", 30, 3000),
    ] {
        let seq = monocle_sim::SimSequence::new(&monocle_sim::SimConfig {
            frames,
            ..Default::default()
        })
        .unwrap();
        let mut bal = parse_bal("rendered", &seq.bal_text(points, 0.5, 1).unwrap()).unwrap();
        bal.problem.fixed_cameras = (0..bal.problem.cameras.len()).map(|i| i < 2).collect();
        perturb(&mut bal.problem, 3);
        let _ = std::fs::write(dir.join(format!("{name}.bal")), bal_string(&bal));
        let options = BaOptions {
            loss: RobustLoss::Huber(1.0),
            max_iterations: 10,
            ..BaOptions::default()
        };
        let mut check = bal.problem.clone();
        let s = bundle_adjust_cameras(&mut check, &bal.intrinsics, &options).unwrap();
        report(name, &check, &s);
        eprintln!("{name}: cost {:.6} -> {:.6}", s.initial_cost, s.final_cost);
        c.bench_function(name, |b| {
            b.iter_batched(
                || bal.problem.clone(),
                |mut p| bundle_adjust_cameras(&mut p, &bal.intrinsics, &options).unwrap(),
                criterion::BatchSize::LargeInput,
            )
        });
    }
}

criterion_group! {
    name = ba;
    config = Criterion::default().sample_size(10).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(4));
    targets = benches
}
criterion_main!(ba);
