//! The Levenberg–Marquardt loop, and motion-only adjustment on top of it.

use super::*;

/// Minimises the robust reprojection error of `problem` through `projector` (one camera
/// model for all views), in place.
pub fn bundle_adjust<P: CameraModel + Sync>(
    problem: &mut BundleProblem,
    projector: &P,
    options: &BaOptions,
) -> Result<BaSummary, OptimError> {
    bundle_adjust_cameras(problem, std::slice::from_ref(projector), options)
}

/// As [`bundle_adjust`] with one projector per camera (e.g. per-camera intrinsics, as in BAL
/// problems); the intrinsics stay fixed.
pub fn bundle_adjust_cameras<P: CameraModel + Sync>(
    problem: &mut BundleProblem,
    projectors: &[P],
    options: &BaOptions,
) -> Result<BaSummary, OptimError> {
    if projectors.len() != 1 && projectors.len() != problem.cameras.len() {
        return Err(OptimError::InvalidProblem(format!(
            "{} projectors for {} cameras",
            projectors.len(),
            problem.cameras.len()
        )));
    }
    validate(problem, options)?;
    let start = Instant::now();
    let structure = Structure::new(problem);
    let (initial_cost, initial_sq, initial_n) = cost(problem, projectors, &options.loss);
    let mut lin = vec![Linearised::default(); problem.observations.len()];
    let mut normal = Normal {
        u: vec![Matrix6::zeros(); problem.cameras.len()],
        gc: vec![Vector6::zeros(); problem.cameras.len()],
        v: vec![Matrix3::zeros(); problem.points.len()],
        gp: vec![Vector3::zeros(); problem.points.len()],
        wk: vec![Matrix6x3::zeros(); problem.observations.len()],
    };
    let mut wv = Vec::new();
    let mut current = initial_cost;
    let mut lambda = options.initial_lambda;
    let (mut iterations, mut accepted) = (0, 0);
    while iterations < options.max_iterations && !problem.observations.is_empty() {
        iterations += 1;
        linearise(problem, projectors, &options.loss, &mut lin);
        accumulate(problem, &structure, &lin, &mut normal);
        let mut stepped = false;
        for _ in 0..options.max_step_attempts {
            let Some((dc, dp)) = schur_step(
                problem,
                &structure,
                &normal,
                lambda,
                options.solver,
                &mut wv,
            ) else {
                lambda *= options.lambda_increase_singular;
                continue;
            };
            let backup = (problem.cameras.clone(), problem.points.clone());
            apply(problem, &structure, &dc, &dp);
            let (c, _, _) = cost(problem, projectors, &options.loss);
            if c < current {
                let decrease = (current - c) / current.max(1e-300);
                current = c;
                lambda = (lambda / options.lambda_decrease).max(options.min_lambda);
                accepted += 1;
                stepped = decrease > options.function_tolerance;
                break;
            }
            problem.cameras = backup.0;
            problem.points = backup.1;
            lambda *= options.lambda_increase;
        }
        if !stepped {
            break;
        }
    }
    // Final classification.
    let t2 = options.outlier_threshold * options.outlier_threshold;
    let mut outliers = Vec::with_capacity(problem.observations.len());
    let (mut sq, mut count) = (0.0, 0usize);
    for ob in &problem.observations {
        let x = problem.cameras[ob.camera].transform_point(&problem.points[ob.point]);
        match projector_of(projectors, ob.camera).project_with_jacobian(&x) {
            Some((px, _)) => {
                let s = (px - ob.pixel).norm_squared();
                let out = s > t2;
                if !out {
                    sq += s;
                    count += 1;
                }
                outliers.push(out);
            }
            None => outliers.push(true),
        }
    }
    let num_outliers = outliers.iter().filter(|&&o| o).count();
    Ok(BaSummary {
        initial_cost,
        final_cost: current,
        initial_rms: (initial_sq / initial_n.max(1) as f64).sqrt(),
        final_rms: (sq / count.max(1) as f64).sqrt(),
        iterations,
        accepted_steps: accepted,
        outliers,
        num_outliers,
        elapsed: start.elapsed(),
    })
}

/// Motion-only bundle adjustment: refines one pose against fixed world points seen at
/// `pixels`, with the same loss and solver as [`bundle_adjust`].
pub fn motion_only<P: CameraModel + Sync>(
    projector: &P,
    pose: &CameraFromWorld,
    points: &[Point3<f64>],
    pixels: &[Point2<f64>],
    options: &BaOptions,
) -> Result<(CameraFromWorld, BaSummary), OptimError> {
    if points.len() != pixels.len() {
        return Err(OptimError::InvalidProblem(format!(
            "{} points for {} pixels",
            points.len(),
            pixels.len()
        )));
    }
    let mut problem = BundleProblem {
        cameras: vec![*pose],
        points: points.to_vec(),
        observations: pixels
            .iter()
            .enumerate()
            .map(|(j, px)| Observation {
                camera: 0,
                point: j,
                pixel: *px,
            })
            .collect(),
        fixed_cameras: vec![false],
        fixed_points: vec![true; points.len()],
        prior: None,
    };
    let summary = bundle_adjust(&mut problem, projector, options)?;
    Ok((problem.cameras[0], summary))
}
