//! The problem, the options and the summary of a bundle adjustment, and their validation.

use super::*;

/// One measurement: camera `camera` sees point `point` at `pixel`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Index into [`BundleProblem::cameras`].
    pub camera: usize,
    /// Index into [`BundleProblem::points`].
    pub point: usize,
    /// The measured pixel.
    pub pixel: Point2<f64>,
}

/// Poses, points and observations. `fixed_cameras[i]` keeps pose `i` where it is (its
/// observations still constrain the points); `fixed_points[j]` keeps point `j`.
#[derive(Debug, Clone, Default)]
pub struct BundleProblem {
    /// World-to-camera poses.
    pub cameras: Vec<CameraFromWorld>,
    /// World points.
    pub points: Vec<Point3<f64>>,
    /// Measurements.
    pub observations: Vec<Observation>,
    /// Per camera: held fixed (empty = none fixed).
    pub fixed_cameras: Vec<bool>,
    /// Per point: held fixed (empty = none fixed).
    pub fixed_points: Vec<bool>,
    /// A prior on some of the cameras (what marginalisation left), if any.
    pub prior: Option<PosePrior>,
}

impl BundleProblem {
    /// A problem with nothing held fixed.
    pub fn new(
        cameras: Vec<CameraFromWorld>,
        points: Vec<Point3<f64>>,
        observations: Vec<Observation>,
    ) -> Self {
        Self {
            cameras,
            points,
            observations,
            fixed_cameras: vec![],
            fixed_points: vec![],
            prior: None,
        }
    }
}

/// How the reduced camera system is factorised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearSolver {
    /// Dense Cholesky up to 150 free cameras, sparse above.
    Auto,
    /// Dense Cholesky (faer).
    Dense,
    /// Sparse Cholesky (faer).
    Sparse,
}

/// Settings of [`bundle_adjust`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaOptions {
    /// Robust loss on the reprojection error (pixels).
    pub loss: RobustLoss,
    /// Iteration cap (linearisations).
    pub max_iterations: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction.
    pub function_tolerance: f64,
    /// Observations whose final error exceeds this (pixels) are flagged as outliers.
    pub outlier_threshold: f64,
    /// Initial Levenberg–Marquardt damping.
    pub initial_lambda: f64,
    /// The damping is multiplied by this after a step that raised the cost (Nielsen's
    /// schedule uses 2–10; 4 retries few times on BA problems).
    pub lambda_increase: f64,
    /// The damping is divided by this after a step that lowered the cost.
    pub lambda_decrease: f64,
    /// The damping is multiplied by this when the damped system cannot be factorised.
    pub lambda_increase_singular: f64,
    /// The damping never falls below this.
    pub min_lambda: f64,
    /// Damped steps tried per linearisation before giving up.
    pub max_step_attempts: usize,
    /// Factorisation of the reduced camera system.
    pub solver: LinearSolver,
}

impl Default for BaOptions {
    fn default() -> Self {
        Self {
            loss: RobustLoss::Huber(1.0),
            max_iterations: 20,
            function_tolerance: 1e-8,
            outlier_threshold: 3.0,
            initial_lambda: 1e-4,
            lambda_increase: 4.0,
            lambda_decrease: 3.0,
            lambda_increase_singular: 10.0,
            min_lambda: 1e-12,
            max_step_attempts: 10,
            solver: LinearSolver::Auto,
        }
    }
}

/// What a solve did.
#[derive(Debug, Clone, PartialEq)]
pub struct BaSummary {
    /// Robust cost before (Σ ρ(|r|²), pixels², plus the prior's).
    pub initial_cost: f64,
    /// Robust cost after.
    pub final_cost: f64,
    /// RMS reprojection error before (pixels, over observations in the camera's domain).
    pub initial_rms: f64,
    /// RMS reprojection error after, over the observations not flagged as outliers.
    pub final_rms: f64,
    /// Linearisations.
    pub iterations: usize,
    /// Steps accepted.
    pub accepted_steps: usize,
    /// Per observation: the final error exceeds the outlier threshold, or the point left the
    /// camera's domain.
    pub outliers: Vec<bool>,
    /// Their number.
    pub num_outliers: usize,
    /// Wall time.
    pub elapsed: Duration,
}

/// Bad problems or options.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptimError {
    /// The problem is inconsistent (an index out of range, a NaN, …).
    #[error("invalid bundle-adjustment problem: {0}")]
    InvalidProblem(String),
    /// An option out of range.
    #[error("invalid bundle-adjustment option: {0}")]
    InvalidOption(String),
}

pub(crate) fn validate(p: &BundleProblem, o: &BaOptions) -> Result<(), OptimError> {
    let bad = |m: String| Err(OptimError::InvalidProblem(m));
    if !p.fixed_cameras.is_empty() && p.fixed_cameras.len() != p.cameras.len() {
        return bad(format!(
            "{} fixed-camera flags for {} cameras",
            p.fixed_cameras.len(),
            p.cameras.len()
        ));
    }
    if !p.fixed_points.is_empty() && p.fixed_points.len() != p.points.len() {
        return bad(format!(
            "{} fixed-point flags for {} points",
            p.fixed_points.len(),
            p.points.len()
        ));
    }
    if let Some(prior) = &p.prior {
        prior.validate(p.cameras.len())?;
    }
    for (k, ob) in p.observations.iter().enumerate() {
        if ob.camera >= p.cameras.len() || ob.point >= p.points.len() {
            return bad(format!(
                "observation {k} refers to camera {} / point {} of {} / {}",
                ob.camera,
                ob.point,
                p.cameras.len(),
                p.points.len()
            ));
        }
        if !(ob.pixel.x.is_finite() && ob.pixel.y.is_finite()) {
            return bad(format!("observation {k} has a non-finite pixel"));
        }
    }
    if let Some(j) = p
        .points
        .iter()
        .position(|x| !x.coords.iter().all(|v| v.is_finite()))
    {
        return bad(format!("point {j} is not finite"));
    }
    if let Some(i) = p
        .cameras
        .iter()
        .position(|c| !c.to_matrix3x4().iter().all(|v| v.is_finite()))
    {
        return bad(format!("camera {i} is not finite"));
    }
    if !o.loss.is_valid() {
        return Err(OptimError::InvalidOption(format!(
            "loss scale must be positive: {:?}",
            o.loss
        )));
    }
    if !(o.function_tolerance >= 0.0
        && o.outlier_threshold > 0.0
        && o.initial_lambda > 0.0
        && o.initial_lambda.is_finite())
    {
        return Err(OptimError::InvalidOption(
            "tolerances, outlier threshold and damping must be positive".into(),
        ));
    }
    let above_one = |v: f64| v.is_finite() && v > 1.0;
    if !(above_one(o.lambda_increase)
        && above_one(o.lambda_decrease)
        && above_one(o.lambda_increase_singular)
        && o.min_lambda >= 0.0
        && o.min_lambda.is_finite()
        && o.max_step_attempts >= 1)
    {
        return Err(OptimError::InvalidOption(format!(
            "damping factors must be finite and above 1, min_lambda finite and ≥ 0, \
             max_step_attempts ≥ 1: {} {} {} {} {}",
            o.lambda_increase,
            o.lambda_decrease,
            o.lambda_increase_singular,
            o.min_lambda,
            o.max_step_attempts
        )));
    }
    Ok(())
}
