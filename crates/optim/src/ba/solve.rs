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
    bundle_adjust_cameras_in(problem, projectors, options, &mut BaWorkspace::default())
}

/// The buffers of an adjustment, kept for the next one: a window's per-observation
/// linearisation and normal-equation blocks take tens of megabytes, which fresh allocations
/// pay for in page faults at every call. Every entry is written before it is read, so a
/// workspace carries nothing from one problem to the next but its capacity.
#[derive(Debug, Default)]
pub struct BaWorkspace {
    lin: Vec<Linearised>,
    normal: Normal,
    wv: Vec<Matrix6x3>,
    cost_terms: Vec<(f64, f64, usize)>,
}

/// Sizes `v` to `len` without clearing it: what it held is overwritten before it is read.
fn size_to<T: Clone>(v: &mut Vec<T>, len: usize, fill: T) {
    v.truncate(len);
    v.resize(len, fill);
}

/// [`bundle_adjust`] with the buffers of `workspace` (the same result).
pub fn bundle_adjust_in<P: CameraModel + Sync>(
    problem: &mut BundleProblem,
    projector: &P,
    options: &BaOptions,
    workspace: &mut BaWorkspace,
) -> Result<BaSummary, OptimError> {
    bundle_adjust_cameras_in(problem, std::slice::from_ref(projector), options, workspace)
}

/// [`bundle_adjust_cameras`] with the buffers of `workspace` (the same result).
pub fn bundle_adjust_cameras_in<P: CameraModel + Sync>(
    problem: &mut BundleProblem,
    projectors: &[P],
    options: &BaOptions,
    workspace: &mut BaWorkspace,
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
    let BaWorkspace {
        lin,
        normal,
        wv,
        cost_terms,
    } = workspace;
    let (initial_cost, initial_sq, initial_n) =
        cost(problem, projectors, &options.loss, cost_terms);
    let (cameras, points, observations) = (
        problem.cameras.len(),
        problem.points.len(),
        problem.observations.len(),
    );
    size_to(lin, observations, Linearised::default());
    size_to(&mut normal.u, cameras, Matrix6::zeros());
    size_to(&mut normal.gc, cameras, Vector6::zeros());
    size_to(&mut normal.v, points, Matrix3::zeros());
    size_to(&mut normal.gp, points, Vector3::zeros());
    size_to(&mut normal.wk, observations, Matrix6x3::zeros());
    let mut current = initial_cost;
    let mut lambda = options.initial_lambda;
    let (mut iterations, mut accepted) = (0, 0);
    while iterations < options.max_iterations && !problem.observations.is_empty() {
        iterations += 1;
        linearise(problem, projectors, &options.loss, lin);
        accumulate(problem, &structure, lin, normal);
        let mut stepped = false;
        for _ in 0..options.max_step_attempts {
            let Some((dc, dp)) =
                schur_step(problem, &structure, normal, lambda, options.solver, wv)
            else {
                lambda *= options.lambda_increase_singular;
                continue;
            };
            let backup = (problem.cameras.clone(), problem.points.clone());
            apply(problem, &structure, &dc, &dp);
            let (c, _, _) = cost(problem, projectors, &options.loss, cost_terms);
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
