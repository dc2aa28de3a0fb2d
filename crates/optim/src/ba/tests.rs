use monocle_geometry::lie::so3_exp;
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;

use crate::synthetic::{perturb, window, window_with_tracks, K};

#[test]
fn converges_to_the_noise_level_and_keeps_fixed_poses() {
    let (mut p, _, _) = window(1, 10, 300, 0.5);
    perturb(&mut p, 2);
    let fixed_before = (p.cameras[0], p.cameras[1]);
    let s = bundle_adjust(
        &mut p,
        &K,
        &BaOptions {
            loss: RobustLoss::Squared,
            ..BaOptions::default()
        },
    )
    .unwrap();
    assert!(
        s.initial_rms > 5.0,
        "perturbation too small: {}",
        s.initial_rms
    );
    // The RMS of the 2-D error norm at the optimum: √(2σ² (1 − unknowns / residuals)).
    let unknowns = 6 * p.fixed_cameras.iter().filter(|f| !**f).count() + 3 * p.points.len();
    let expected =
        (2.0 * 0.25 * (1.0 - unknowns as f64 / (2 * p.observations.len()) as f64)).sqrt();
    assert!(
        (s.final_rms / expected - 1.0).abs() < 0.05,
        "final RMS {} px, noise level {expected} px",
        s.final_rms
    );
    assert_eq!((p.cameras[0], p.cameras[1]), fixed_before);
    assert_eq!(s.num_outliers, 0);
}

#[test]
fn dense_and_sparse_solvers_agree() {
    let (mut a, _, _) = window(3, 8, 200, 0.5);
    perturb(&mut a, 4);
    let mut b = a.clone();
    let o = BaOptions {
        loss: RobustLoss::Huber(2.0),
        max_iterations: 5,
        ..BaOptions::default()
    };
    bundle_adjust(
        &mut a,
        &K,
        &BaOptions {
            solver: LinearSolver::Dense,
            ..o
        },
    )
    .unwrap();
    bundle_adjust(
        &mut b,
        &K,
        &BaOptions {
            solver: LinearSolver::Sparse,
            ..o
        },
    )
    .unwrap();
    for (x, y) in a.points.iter().zip(&b.points) {
        assert!((x - y).norm() < 1e-8, "{x} vs {y}");
    }
}

/// `p` linearised through `K` and its normal equations.
fn normal_equations(
    p: &BundleProblem,
    s: &Structure,
    loss: &RobustLoss,
) -> (Vec<Linearised>, Normal) {
    let mut lin = vec![Linearised::default(); p.observations.len()];
    linearise(p, &[K], loss, &mut lin);
    let mut n = Normal {
        u: vec![Matrix6::zeros(); p.cameras.len()],
        gc: vec![Vector6::zeros(); p.cameras.len()],
        v: vec![Matrix3::zeros(); p.points.len()],
        gp: vec![Vector3::zeros(); p.points.len()],
        wk: vec![Matrix6x3::zeros(); p.observations.len()],
    };
    accumulate(p, s, &lin, &mut n);
    (lin, n)
}

/// The reduced system formed block by block in parallel and point by point give the same
/// bits: short tracks, a fixed camera and a fixed point.
#[test]
fn the_blocks_formed_in_parallel_have_the_bits_of_the_sweep() {
    let (mut p, _, _) = window_with_tracks(3, 8, 400, 0.5, 4);
    p.fixed_cameras = (0..p.cameras.len()).map(|i| i < 2).collect();
    p.fixed_points = (0..p.points.len()).map(|j| j % 17 == 0).collect();
    perturb(&mut p, 4);
    let mut sweep = Structure::new(&p);
    sweep.by_block = None;
    let mut parallel = Structure::new(&p);
    parallel.by_block = Some(group_by_block(parallel.pairs.len(), &parallel.contrib));
    let (_, n) = normal_equations(&p, &sweep, &RobustLoss::Huber(1.0));
    for solver in [LinearSolver::Dense, LinearSolver::Sparse] {
        let a = schur_step(&p, &sweep, &n, 1e-3, solver, &mut Vec::new()).unwrap();
        let b = schur_step(&p, &parallel, &n, 1e-3, solver, &mut Vec::new()).unwrap();
        assert!(!a.0.is_empty() && a.0.iter().any(|d| d.norm() > 0.0));
        assert_eq!(a, b, "{solver:?}");
    }
}

#[test]
fn the_schur_step_equals_the_dense_step() {
    let (mut p, _, _) = window(5, 6, 80, 0.5);
    perturb(&mut p, 6);
    let s = Structure::new(&p);
    let (lin, n) = normal_equations(&p, &s, &RobustLoss::Huber(1.0));
    let lambda = 1e-3;
    let (dc, dp) = schur_step(&p, &s, &n, lambda, LinearSolver::Dense, &mut Vec::new()).unwrap();
    // The full damped system over [free cameras | points].
    let (nc, np) = (s.num_free, p.points.len());
    let dim = 6 * nc + 3 * np;
    let mut h = DMatrix::<f64>::zeros(dim, dim);
    let mut g = DVector::<f64>::zeros(dim);
    for (ob, l) in p.observations.iter().zip(&lin) {
        if !l.valid {
            continue;
        }
        let mut j = DMatrix::<f64>::zeros(2, dim);
        if let Some(a) = s.free[ob.camera] {
            j.view_mut((0, 6 * a), (2, 6)).copy_from(&l.jc);
        }
        j.view_mut((0, 6 * nc + 3 * ob.point), (2, 3))
            .copy_from(&l.jp);
        h += j.transpose() * &j * l.w;
        g += j.transpose() * DVector::from_column_slice(l.r.as_slice()) * l.w;
    }
    for i in 0..dim {
        h[(i, i)] += lambda * h[(i, i)].max(1e-6) + 1e-12;
    }
    let x = h.cholesky().unwrap().solve(&(-g));
    let mut err: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for (a, d) in dc.iter().enumerate() {
        for k in 0..6 {
            err = err.max((d[k] - x[6 * a + k]).abs());
            scale = scale.max(d[k].abs());
        }
    }
    for (j, d) in dp.iter().enumerate() {
        for k in 0..3 {
            err = err.max((d[k] - x[6 * nc + 3 * j + k]).abs());
            scale = scale.max(d[k].abs());
        }
    }
    assert!(
        err <= 1e-9 * scale.max(1.0),
        "max difference {err} (step scale {scale})"
    );
}

#[test]
fn robust_loss_flags_gross_outliers() {
    let (mut p, _, _) = window(7, 10, 300, 0.5);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut injected = vec![false; p.observations.len()];
    for (k, ob) in p.observations.iter_mut().enumerate() {
        if k % 33 == 0 {
            ob.pixel.x += 30.0 * if rng.random::<bool>() { 1.0 } else { -1.0 };
            injected[k] = true;
        }
    }
    perturb(&mut p, 9);
    let s = bundle_adjust(
        &mut p,
        &K,
        &BaOptions {
            loss: RobustLoss::Huber(1.0),
            max_iterations: 30,
            ..BaOptions::default()
        },
    )
    .unwrap();
    let caught = injected
        .iter()
        .zip(&s.outliers)
        .filter(|(i, o)| **i && **o)
        .count();
    let total = injected.iter().filter(|&&i| i).count();
    let false_alarms = injected
        .iter()
        .zip(&s.outliers)
        .filter(|(i, o)| !**i && **o)
        .count();
    assert!(caught == total, "{caught} of {total} outliers flagged");
    assert!(
        false_alarms * 100 < p.observations.len(),
        "{false_alarms} false alarms"
    );
    // √2 σ is the noise level of the error norm.
    assert!(
        s.final_rms < 0.5 * std::f64::consts::SQRT_2,
        "inlier RMS {}",
        s.final_rms
    );
}

#[test]
fn motion_only_recovers_a_pose() {
    let (p, cams, pts) = window(10, 4, 150, 0.0);
    let truth = cams[3];
    let seen: Vec<&Observation> = p.observations.iter().filter(|o| o.camera == 3).collect();
    let points: Vec<Point3<f64>> = seen.iter().map(|o| pts[o.point]).collect();
    let pixels: Vec<Point2<f64>> = seen.iter().map(|o| o.pixel).collect();
    let start = CameraFromWorld::from_parts(
        so3_exp(&Vector3::new(0.01, -0.02, 0.01)) * truth.rotation(),
        truth.translation() + Vector3::new(0.1, 0.0, -0.1),
    );
    let (pose, s) = motion_only(
        &K,
        &start,
        &points,
        &pixels,
        &BaOptions {
            loss: RobustLoss::Cauchy(2.0),
            ..BaOptions::default()
        },
    )
    .unwrap();
    assert!(
        (pose.centre() - truth.centre()).norm() < 1e-8,
        "centre error {}",
        (pose.centre() - truth.centre()).norm()
    );
    assert!(s.final_rms < 1e-6);
}

#[test]
fn bad_problems_are_errors() {
    let (p, _, _) = window(11, 3, 20, 0.0);
    let mut bad = p.clone();
    bad.observations[0].camera = 99;
    assert!(matches!(
        bundle_adjust(&mut bad, &K, &BaOptions::default()),
        Err(OptimError::InvalidProblem(_))
    ));
    let mut bad = p.clone();
    bad.points[0].x = f64::NAN;
    assert!(bundle_adjust(&mut bad, &K, &BaOptions::default()).is_err());
    let mut bad = p.clone();
    bad.fixed_cameras = vec![true];
    assert!(bundle_adjust(&mut bad, &K, &BaOptions::default()).is_err());
    let mut ok = p.clone();
    assert!(bundle_adjust(
        &mut ok,
        &K,
        &BaOptions {
            loss: RobustLoss::Huber(-1.0),
            ..BaOptions::default()
        }
    )
    .is_err());
    for options in [
        BaOptions {
            lambda_increase: 1.0,
            ..BaOptions::default()
        },
        BaOptions {
            lambda_decrease: f64::NAN,
            ..BaOptions::default()
        },
        BaOptions {
            max_step_attempts: 0,
            ..BaOptions::default()
        },
    ] {
        assert!(matches!(
            bundle_adjust(&mut ok, &K, &options),
            Err(OptimError::InvalidOption(_))
        ));
    }
    let mut empty = BundleProblem::default();
    assert_eq!(
        bundle_adjust(&mut empty, &K, &BaOptions::default())
            .unwrap()
            .iterations,
        0
    );
}

/// Marginalising a camera and its points at the optimum leaves a prior under which the rest of
/// the problem keeps that optimum: perturbed and re-solved, the other cameras return to where
/// the full problem put them. Without the prior they do not (the information of the camera
/// and its points is lost).
#[test]
fn a_marginalised_camera_leaves_the_optimum_in_place() {
    let (mut full, _, _) = crate::synthetic::window_with_tracks(5, 8, 400, 1.0, 4);
    // Cameras 1 and 2 hold the gauge (seven degrees: pose and scale), in both problems; camera
    // 0 is free, so that the full optimum is stationary in it too.
    full.fixed_cameras = (0..full.cameras.len()).map(|c| c == 1 || c == 2).collect();
    let options = BaOptions {
        loss: RobustLoss::Squared,
        max_iterations: 100,
        function_tolerance: 1e-15,
        ..BaOptions::default()
    };
    bundle_adjust(&mut full, &K, &options).unwrap();
    // Camera 0 and every point it sees go.
    let seen: Vec<bool> = (0..full.points.len())
        .map(|j| {
            full.observations
                .iter()
                .any(|o| o.point == j && o.camera == 0)
        })
        .collect();
    let gone: Vec<usize> = (0..full.points.len()).filter(|&j| seen[j]).collect();
    let prior = marginalise(&full, &K, &RobustLoss::Squared, 0, &gone)
        .unwrap()
        .expect("a prior");
    assert!(!prior.cameras.contains(&0));
    let mut point_index = vec![usize::MAX; full.points.len()];
    let mut points = Vec::new();
    for j in (0..full.points.len()).filter(|&j| !seen[j]) {
        point_index[j] = points.len();
        points.push(full.points[j]);
    }
    let observations = full
        .observations
        .iter()
        .filter(|o| !seen[o.point])
        .map(|o| Observation {
            camera: o.camera - 1,
            point: point_index[o.point],
            pixel: o.pixel,
        })
        .collect();
    let mut fixed = vec![false; full.cameras.len() - 1];
    fixed[0] = true;
    fixed[1] = true;
    let optimum = full.cameras[1..].to_vec();
    let reduced = BundleProblem {
        cameras: optimum.clone(),
        points,
        observations,
        fixed_cameras: fixed,
        fixed_points: vec![],
        prior: Some(PosePrior {
            cameras: prior.cameras.iter().map(|c| c - 1).collect(),
            ..prior
        }),
    };
    let distance = |cams: &[CameraFromWorld]| {
        cams.iter()
            .zip(&optimum)
            .map(|(a, b)| (a.translation() - b.translation()).norm())
            .fold(0.0, f64::max)
    };
    let mut with_prior = reduced.clone();
    perturb(&mut with_prior, 9);
    let mut without = with_prior.clone();
    without.prior = None;
    bundle_adjust(&mut with_prior, &K, &options).unwrap();
    bundle_adjust(&mut without, &K, &options).unwrap();
    let (d_with, d_without) = (distance(&with_prior.cameras), distance(&without.cameras));
    // Measured: 1.8e-10 with the prior, 8.4e-3 without.
    assert!(d_with < 1e-5, "with the prior the cameras moved {d_with}");
    assert!(
        d_without > 10.0 * d_with.max(1e-7),
        "without the prior {d_without}, with {d_with}"
    );
}

#[test]
fn a_bad_prior_is_an_error_not_a_panic() {
    let (mut p, _, _) = window(3, 4, 50, 0.5);
    p.prior = Some(PosePrior {
        cameras: vec![1, 1],
        means: vec![p.cameras[1]; 2],
        information: DMatrix::zeros(12, 12),
        gradient: DVector::zeros(12),
    });
    assert!(bundle_adjust(&mut p, &K, &BaOptions::default()).is_err());
    p.prior = Some(PosePrior {
        cameras: vec![1],
        means: vec![p.cameras[1]],
        information: DMatrix::zeros(6, 5),
        gradient: DVector::zeros(6),
    });
    assert!(bundle_adjust(&mut p, &K, &BaOptions::default()).is_err());
    assert!(marginalise(&p, &K, &RobustLoss::Squared, 9, &[]).is_err());
}

/// A workspace kept from one adjustment to the next (a larger problem, then a smaller one,
/// then the first again) gives every problem the bits a fresh adjustment gives it.
#[test]
fn a_reused_workspace_changes_no_bit_of_any_adjustment() {
    let problems: Vec<BundleProblem> = [(1, 12, 400), (2, 6, 150), (1, 12, 400)]
        .iter()
        .map(|&(seed, cams, points)| {
            let (mut p, _, _) = crate::synthetic::window_with_tracks(seed, cams, points, 0.5, 5);
            perturb(&mut p, seed + 10);
            p
        })
        .collect();
    let options = BaOptions {
        loss: RobustLoss::Huber(1.0),
        max_iterations: 6,
        ..BaOptions::default()
    };
    let mut workspace = BaWorkspace::default();
    for start in &problems {
        let (mut fresh, mut reused) = (start.clone(), start.clone());
        let a = bundle_adjust(&mut fresh, &K, &options).unwrap();
        let b = bundle_adjust_in(&mut reused, &K, &options, &mut workspace).unwrap();
        assert_eq!(a.final_cost.to_bits(), b.final_cost.to_bits());
        assert_eq!(a.outliers, b.outliers);
        assert_same_bits(&fresh, &reused);
    }
}

/// Every point and every camera's translation of `a` and `b`, bit for bit.
fn assert_same_bits(a: &BundleProblem, b: &BundleProblem) {
    for (x, y) in a.points.iter().zip(&b.points) {
        assert_eq!(x.coords.map(f64::to_bits), y.coords.map(f64::to_bits));
    }
    for (x, y) in a.cameras.iter().zip(&b.cameras) {
        assert_eq!(
            x.translation().map(f64::to_bits),
            y.translation().map(f64::to_bits)
        );
    }
}

/// Iterations spread over calls (`BaRun`), with other work between them, give the bits of
/// one call; a run ended after k iterations is the call with `max_iterations = k`.
#[test]
fn a_run_spread_over_calls_gives_the_bits_of_one_call() {
    let (mut start, _, _) = crate::synthetic::window_with_tracks(3, 10, 300, 0.5, 5);
    perturb(&mut start, 13);
    let options = BaOptions {
        loss: RobustLoss::Huber(1.0),
        max_iterations: 4,
        ..BaOptions::default()
    };
    for stop_after in [1, 2, 4] {
        let mut whole = start.clone();
        let capped = BaOptions {
            max_iterations: stop_after,
            ..options
        };
        let expected = bundle_adjust(&mut whole, &K, &capped).unwrap();
        let mut spread = start.clone();
        let mut ws = BaWorkspace::default();
        let projectors = std::slice::from_ref(&K);
        let mut run = BaRun::start(&spread, projectors, &options, &mut ws).unwrap();
        for i in 0..stop_after {
            // Another problem solved between two iterations, in a workspace of its own.
            let mut other = start.clone();
            bundle_adjust(&mut other, &K, &options).unwrap();
            let left = run.iterate(&mut spread, projectors, &options, &mut ws);
            assert_eq!(left, i + 1 < options.max_iterations, "iteration {i}");
        }
        let got = run.finish(&spread, projectors, &options);
        assert_same_bits(&whole, &spread);
        assert_eq!(got.final_cost.to_bits(), expected.final_cost.to_bits());
        assert_eq!(
            (got.iterations, got.outliers),
            (stop_after, expected.outliers)
        );
    }
}
