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
    let mut run = BaRun::start(problem, projectors, options, workspace)?;
    while run.iterate(problem, projectors, options, workspace) {}
    Ok(run.finish(problem, projectors, options))
}

/// An adjustment in progress: the Levenberg–Marquardt state between two iterations, so that
/// a caller can spread one problem's iterations over a schedule of its own.
/// [`BaRun::start`], then [`BaRun::iterate`] until it returns `false`, then
/// [`BaRun::finish`] gives the same bits as [`bundle_adjust_cameras_in`]; stopping early
/// ends the run where it is. Between two calls the caller changes nothing in the problem
/// and uses the workspace for nothing else.
pub struct BaRun {
    structure: Structure,
    /// The initial cost, squared error and count of [`cost`].
    initial: (f64, f64, usize),
    current: f64,
    lambda: f64,
    iterations: usize,
    accepted: usize,
    /// The last iteration took no step, or one that decreased the cost by less than the
    /// tolerance.
    converged: bool,
    elapsed: Duration,
}

impl std::fmt::Debug for BaRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BaRun")
            .field("cost", &self.current)
            .field("lambda", &self.lambda)
            .field("iterations", &self.iterations)
            .field("converged", &self.converged)
            .finish_non_exhaustive()
    }
}

impl BaRun {
    /// Checks `problem` and evaluates its initial cost; no iteration yet.
    pub fn start<P: CameraModel + Sync>(
        problem: &BundleProblem,
        projectors: &[P],
        options: &BaOptions,
        workspace: &mut BaWorkspace,
    ) -> Result<Self, OptimError> {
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
        let initial = cost(
            problem,
            projectors,
            &options.loss,
            &mut workspace.cost_terms,
        );
        Ok(Self {
            structure,
            initial,
            current: initial.0,
            lambda: options.initial_lambda,
            iterations: 0,
            accepted: 0,
            converged: problem.observations.is_empty(),
            elapsed: start.elapsed(),
        })
    }

    /// Whether iterations are left: fewer than `options.max_iterations` ran, and the last
    /// one still decreased the cost by more than the tolerance.
    pub fn has_iterations_left(&self, options: &BaOptions) -> bool {
        !self.converged && self.iterations < options.max_iterations
    }

    /// One iteration (a linearisation, and up to `options.max_step_attempts` damped steps
    /// until one decreases the cost); returns whether iterations are left. Does nothing once
    /// none are.
    pub fn iterate<P: CameraModel + Sync>(
        &mut self,
        problem: &mut BundleProblem,
        projectors: &[P],
        options: &BaOptions,
        workspace: &mut BaWorkspace,
    ) -> bool {
        if !self.has_iterations_left(options) {
            return false;
        }
        let start = Instant::now();
        let BaWorkspace {
            lin,
            normal,
            wv,
            cost_terms,
        } = workspace;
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
        let structure = &self.structure;
        self.iterations += 1;
        linearise(problem, projectors, &options.loss, lin);
        accumulate(problem, structure, lin, normal);
        let mut stepped = false;
        for _ in 0..options.max_step_attempts {
            let Some((dc, dp)) =
                schur_step(problem, structure, normal, self.lambda, options.solver, wv)
            else {
                self.lambda *= options.lambda_increase_singular;
                continue;
            };
            let backup = (problem.cameras.clone(), problem.points.clone());
            apply(problem, structure, &dc, &dp);
            let (c, _, _) = cost(problem, projectors, &options.loss, cost_terms);
            if c < self.current {
                let decrease = (self.current - c) / self.current.max(1e-300);
                self.current = c;
                self.lambda = (self.lambda / options.lambda_decrease).max(options.min_lambda);
                self.accepted += 1;
                stepped = decrease > options.function_tolerance;
                break;
            }
            problem.cameras = backup.0;
            problem.points = backup.1;
            self.lambda *= options.lambda_increase;
        }
        self.converged = !stepped;
        self.elapsed += start.elapsed();
        self.has_iterations_left(options)
    }

    /// Ends the run where it is: the observations' final classification, and the summary.
    pub fn finish<P: CameraModel + Sync>(
        self,
        problem: &BundleProblem,
        projectors: &[P],
        options: &BaOptions,
    ) -> BaSummary {
        let start = Instant::now();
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
        let (initial_cost, initial_sq, initial_n) = self.initial;
        BaSummary {
            initial_cost,
            final_cost: self.current,
            initial_rms: (initial_sq / initial_n.max(1) as f64).sqrt(),
            final_rms: (sq / count.max(1) as f64).sqrt(),
            iterations: self.iterations,
            accepted_steps: self.accepted,
            outliers,
            num_outliers,
            elapsed: self.elapsed + start.elapsed(),
        }
    }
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
