//! Levenberg–Marquardt bundle adjustment with the Schur complement on the points.
//!
//! Poses are `CameraFromWorld`, perturbed on the left, `T ← exp(δ^) T` with `δ = (ω, v)`, so
//! for `p = R X + t`: `∂p/∂δ = [−[p]× | I]` and `∂p/∂X = R` (Barfoot, eq. 7.185). With
//! `J_c = J_π [−[p]× | I]` and `J_p = J_π R` per observation, the damped normal equations
//! `[U W; Wᵀ V] [δc; δp] = −[g_c; g_p]` reduce to `(U − W V⁻¹ Wᵀ) δc = −g_c + W V⁻¹ g_p`
//! (Triggs et al. 2000, §6.1), and `δp = V⁻¹ (−g_p − Wᵀ δc)`.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use monocle_camera::CameraModel;
use monocle_geometry::lie::{se3_exp, skew};
use monocle_geometry::CameraFromWorld;
use nalgebra::{Matrix2x3, Matrix3, Matrix6, Point2, Point3, SMatrix, Vector2, Vector3, Vector6};
use rayon::prelude::*;

use crate::loss::RobustLoss;

type Matrix2x6 = SMatrix<f64, 2, 6>;
type Matrix6x3 = SMatrix<f64, 6, 3>;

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
            solver: LinearSolver::Auto,
        }
    }
}

/// What a solve did.
#[derive(Debug, Clone, PartialEq)]
pub struct BaSummary {
    /// Robust cost before (Σ ρ(|r|²), pixels²).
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

fn validate(p: &BundleProblem, o: &BaOptions) -> Result<(), OptimError> {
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
    Ok(())
}

/// One observation linearised at the current estimate.
#[derive(Debug, Clone, Copy, Default)]
struct Linearised {
    r: Vector2<f64>,
    jc: Matrix2x6,
    jp: Matrix2x3<f64>,
    /// IRLS weight; 0 when the point is outside the camera's domain.
    w: f64,
    valid: bool,
}

/// Precomputed structure: free-camera numbering, observations per point, camera pairs.
struct Structure {
    /// Position of each camera in the reduced system (`None` if fixed).
    free: Vec<Option<usize>>,
    num_free: usize,
    /// Observations of each point (CSR).
    point_start: Vec<usize>,
    point_obs: Vec<usize>,
    /// Blocks `(a, b)`, `a ≤ b`, of the reduced camera system that can be non-zero.
    pairs: Vec<(usize, usize)>,
    /// Index in `pairs` of each free camera's diagonal block.
    diag: Vec<usize>,
    /// Per point (CSR): `(observation k1, observation k2, block)` for each pair of its
    /// observations from free cameras whose block is `(cam(k1), cam(k2))`.
    contrib_start: Vec<usize>,
    contrib: Vec<(u32, u32, u32)>,
    /// The sparse pattern and its symbolic Cholesky factorisation, made at the first sparse
    /// solve and reused by every later one.
    sparse: std::sync::OnceLock<Option<SparsePattern>>,
}

/// The scalar sparsity of the reduced camera system, and its symbolic factorisation.
struct SparsePattern {
    symbolic: faer::sparse::SymbolicSparseColMat<usize>,
    argsort: faer::sparse::Argsort<usize>,
    llt: faer::sparse::linalg::solvers::SymbolicLlt<usize>,
}

impl Structure {
    fn new(p: &BundleProblem) -> Self {
        let mut free = Vec::with_capacity(p.cameras.len());
        let mut num_free = 0;
        for i in 0..p.cameras.len() {
            if p.fixed_cameras.get(i).copied().unwrap_or(false) {
                free.push(None);
            } else {
                free.push(Some(num_free));
                num_free += 1;
            }
        }
        let mut counts = vec![0usize; p.points.len() + 1];
        for ob in &p.observations {
            counts[ob.point + 1] += 1;
        }
        for j in 0..p.points.len() {
            counts[j + 1] += counts[j];
        }
        let mut fill = counts.clone();
        let mut point_obs = vec![0usize; p.observations.len()];
        for (k, ob) in p.observations.iter().enumerate() {
            point_obs[fill[ob.point]] = k;
            fill[ob.point] += 1;
        }
        let mut this = Self {
            free,
            num_free,
            point_start: counts,
            point_obs,
            pairs: Vec::new(),
            diag: Vec::new(),
            contrib_start: vec![0],
            contrib: Vec::new(),
            sparse: std::sync::OnceLock::new(),
        };
        this.build_pattern(p);
        this
    }

    /// The block pattern, once per problem.
    fn build_pattern(&mut self, p: &BundleProblem) {
        let mut index: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        for a in 0..self.num_free {
            index.insert((a, a), a);
            self.pairs.push((a, a));
            self.diag.push(a);
        }
        let fixed_point = |j: usize| p.fixed_points.get(j).copied().unwrap_or(false);
        for j in 0..p.points.len() {
            if !fixed_point(j) {
                let obs = &self.point_obs[self.point_start[j]..self.point_start[j + 1]];
                for &k1 in obs {
                    let Some(a) = self.free[p.observations[k1].camera] else {
                        continue;
                    };
                    for &k2 in obs {
                        let Some(b) = self.free[p.observations[k2].camera] else {
                            continue;
                        };
                        if b < a {
                            continue;
                        }
                        let next = self.pairs.len();
                        let block = *index.entry((a, b)).or_insert(next);
                        if block == next {
                            self.pairs.push((a, b));
                        }
                        self.contrib.push((k1 as u32, k2 as u32, block as u32));
                    }
                }
            }
            self.contrib_start.push(self.contrib.len());
        }
    }

    /// Scalar (row, column) entries of the reduced system, in block order: the 36 of each
    /// block, then the 36 mirrored ones of each off-diagonal block.
    fn scalar_entries(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        let upper = self
            .pairs
            .iter()
            .flat_map(|&(a, c)| (0..36).map(move |e| (6 * a + e / 6, 6 * c + e % 6)));
        let lower = self
            .pairs
            .iter()
            .filter(|(a, c)| a != c)
            .flat_map(|&(a, c)| (0..36).map(move |e| (6 * c + e % 6, 6 * a + e / 6)));
        upper.chain(lower)
    }

    fn sparse_pattern(&self) -> Option<&SparsePattern> {
        self.sparse
            .get_or_init(|| {
                let size = 6 * self.num_free;
                let idx: Vec<faer::sparse::Pair<usize, usize>> = self
                    .scalar_entries()
                    .map(|(r, c)| faer::sparse::Pair::new(r, c))
                    .collect();
                let (symbolic, argsort) =
                    faer::sparse::SymbolicSparseColMat::try_new_from_indices(size, size, &idx)
                        .ok()?;
                let llt = faer::sparse::linalg::solvers::SymbolicLlt::try_new(
                    symbolic.as_ref(),
                    Side::Lower,
                )
                .ok()?;
                Some(SparsePattern {
                    symbolic,
                    argsort,
                    llt,
                })
            })
            .as_ref()
    }

    fn observations_of(&self, j: usize) -> &[usize] {
        &self.point_obs[self.point_start[j]..self.point_start[j + 1]]
    }
}

/// Robust cost of the current state, and the number of observations in the domain.
/// The projector of camera `i`: one shared by all, or one per camera.
#[inline]
fn projector_of<P: CameraModel>(projectors: &[P], i: usize) -> &P {
    if projectors.len() == 1 {
        &projectors[0]
    } else {
        &projectors[i]
    }
}

fn cost<P: CameraModel + Sync>(
    p: &BundleProblem,
    projectors: &[P],
    loss: &RobustLoss,
) -> (f64, f64, usize) {
    let per: Vec<(f64, f64, usize)> = p
        .observations
        .par_iter()
        .with_min_len(256)
        .map(|ob| {
            let x = p.cameras[ob.camera].transform_point(&p.points[ob.point]);
            match projector_of(projectors, ob.camera).project_with_jacobian(&x) {
                Some((px, _)) => {
                    let s = (px - ob.pixel).norm_squared();
                    (loss.evaluate(s).0, s, 1)
                }
                // Outside the domain: the cost of a gross outlier, so that the total stays
                // comparable between steps.
                None => (loss.evaluate(1e6).0, 0.0, 0),
            }
        })
        .collect();
    per.iter()
        .fold((0.0, 0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2))
}

fn linearise<P: CameraModel + Sync>(
    p: &BundleProblem,
    projectors: &[P],
    loss: &RobustLoss,
    out: &mut [Linearised],
) {
    out.par_iter_mut()
        .with_min_len(256)
        .zip(p.observations.par_iter())
        .for_each(|(l, ob)| {
            let cam = &p.cameras[ob.camera];
            let x = cam.transform_point(&p.points[ob.point]);
            *l = match projector_of(projectors, ob.camera).project_with_jacobian(&x) {
                Some((px, jpi)) => {
                    let r = px - ob.pixel;
                    let (_, w) = loss.evaluate(r.norm_squared());
                    let mut dp = SMatrix::<f64, 3, 6>::zeros();
                    dp.fixed_view_mut::<3, 3>(0, 0)
                        .copy_from(&(-skew(&x.coords)));
                    dp.fixed_view_mut::<3, 3>(0, 3)
                        .copy_from(&Matrix3::identity());
                    Linearised {
                        r,
                        jc: jpi * dp,
                        jp: jpi * cam.rotation().matrix(),
                        w,
                        valid: true,
                    }
                }
                None => Linearised::default(),
            };
        });
}

/// The accumulated (undamped) normal equations.
struct Normal {
    u: Vec<Matrix6<f64>>,
    gc: Vec<Vector6<f64>>,
    v: Vec<Matrix3<f64>>,
    gp: Vec<Vector3<f64>>,
    /// `w J_cᵀ J_p` per observation (zero for fixed cameras).
    wk: Vec<Matrix6x3>,
}

fn accumulate(p: &BundleProblem, s: &Structure, lin: &[Linearised], n: &mut Normal) {
    n.u.iter_mut().for_each(|m| *m = Matrix6::zeros());
    n.gc.iter_mut().for_each(|m| *m = Vector6::zeros());
    n.v.iter_mut().for_each(|m| *m = Matrix3::zeros());
    n.gp.iter_mut().for_each(|m| *m = Vector3::zeros());
    let fixed_point = |j: usize| p.fixed_points.get(j).copied().unwrap_or(false);
    for (k, (ob, l)) in p.observations.iter().zip(lin).enumerate() {
        n.wk[k] = Matrix6x3::zeros();
        if !l.valid {
            continue;
        }
        let wjc = l.jc.transpose() * l.w;
        if s.free[ob.camera].is_some() {
            n.u[ob.camera] += wjc * l.jc;
            n.gc[ob.camera] += wjc * l.r;
            if !fixed_point(ob.point) {
                n.wk[k] = wjc * l.jp;
            }
        }
        if !fixed_point(ob.point) {
            let wjp = l.jp.transpose() * l.w;
            n.v[ob.point] += wjp * l.jp;
            n.gp[ob.point] += wjp * l.r;
        }
    }
}

/// Damping added to a diagonal block: Marquardt's `λ diag`, with a floor so that an
/// unobserved direction stays invertible.
fn damp<const D: usize>(m: &SMatrix<f64, D, D>, lambda: f64) -> SMatrix<f64, D, D> {
    let mut d = *m;
    for i in 0..D {
        d[(i, i)] += lambda * m[(i, i)].max(1e-6) + 1e-12;
    }
    d
}

/// Camera steps (free cameras, in order) and point steps.
type Step = (Vec<Vector6<f64>>, Vec<Vector3<f64>>);

/// Solves the damped system by the Schur complement; returns the camera and point steps.
fn schur_step(
    p: &BundleProblem,
    s: &Structure,
    n: &Normal,
    lambda: f64,
    solver: LinearSolver,
) -> Option<Step> {
    let nf = s.num_free;
    let fixed_point = |j: usize| p.fixed_points.get(j).copied().unwrap_or(false);
    let vinv: Vec<Matrix3<f64>> =
        n.v.iter()
            .map(|v| damp(v, lambda).try_inverse().unwrap_or_else(Matrix3::zeros))
            .collect();
    // Reduced camera system, block by block, on the pattern built once per problem.
    let mut blocks = vec![Matrix6::<f64>::zeros(); s.pairs.len()];
    let mut rhs = vec![Vector6::zeros(); nf];
    for (i, a) in s.free.iter().enumerate() {
        if let Some(a) = *a {
            blocks[s.diag[a]] += damp(&n.u[i], lambda);
            rhs[a] -= n.gc[i];
        }
    }
    for (j, vinv_j) in vinv.iter().enumerate() {
        if fixed_point(j) {
            continue;
        }
        for &k in s.observations_of(j) {
            if let Some(a) = s.free[p.observations[k].camera] {
                rhs[a] += n.wk[k] * vinv_j * n.gp[j];
            }
        }
        for &(k1, k2, block) in &s.contrib[s.contrib_start[j]..s.contrib_start[j + 1]] {
            blocks[block as usize] -= n.wk[k1 as usize] * vinv_j * n.wk[k2 as usize].transpose();
        }
    }
    let dense = match solver {
        LinearSolver::Dense => true,
        LinearSolver::Sparse => false,
        LinearSolver::Auto => nf <= 150,
    };
    let size = 6 * nf;
    let mut b = Mat::<f64>::zeros(size, 1);
    for (a, r) in rhs.iter().enumerate() {
        for k in 0..6 {
            b[(6 * a + k, 0)] = r[k];
        }
    }
    let x: Mat<f64> = if size == 0 {
        b
    } else if dense {
        let mut m = Mat::<f64>::zeros(size, size);
        for (&(a, c), blk) in s.pairs.iter().zip(&blocks) {
            for r in 0..6 {
                for q in 0..6 {
                    m[(6 * a + r, 6 * c + q)] = blk[(r, q)];
                    m[(6 * c + q, 6 * a + r)] = blk[(r, q)];
                }
            }
        }
        m.llt(Side::Lower).ok()?.solve(&b)
    } else {
        let pattern = s.sparse_pattern()?;
        // Values in the order of `scalar_entries`.
        let mut values = Vec::with_capacity(72 * blocks.len());
        values.extend(
            blocks
                .iter()
                .flat_map(|blk| (0..36).map(move |e| blk[(e / 6, e % 6)])),
        );
        values.extend(
            s.pairs
                .iter()
                .zip(&blocks)
                .filter(|((a, c), _)| a != c)
                .flat_map(|(_, blk)| (0..36).map(move |e| blk[(e / 6, e % 6)])),
        );
        let m = faer::sparse::SparseColMat::<usize, f64>::new_from_argsort(
            pattern.symbolic.clone(),
            &pattern.argsort,
            &values,
        )
        .ok()?;
        faer::sparse::linalg::solvers::Llt::try_new_with_symbolic(
            pattern.llt.clone(),
            m.as_ref(),
            Side::Lower,
        )
        .ok()?
        .solve(&b)
    };
    let dc: Vec<Vector6<f64>> = (0..nf)
        .map(|a| Vector6::from_fn(|k, _| x[(6 * a + k, 0)]))
        .collect();
    if !dc.iter().all(|d| d.iter().all(|v| v.is_finite())) {
        return None;
    }
    // Back-substitution: δp_j = V_j⁻¹ (−g_p − Σ W_kᵀ δc).
    let dp: Vec<Vector3<f64>> = (0..p.points.len())
        .map(|j| {
            if fixed_point(j) {
                return Vector3::zeros();
            }
            let mut r = -n.gp[j];
            for &k in s.observations_of(j) {
                if let Some(a) = s.free[p.observations[k].camera] {
                    r -= n.wk[k].transpose() * dc[a];
                }
            }
            vinv[j] * r
        })
        .collect();
    Some((dc, dp))
}

fn apply(p: &mut BundleProblem, s: &Structure, dc: &[Vector6<f64>], dp: &[Vector3<f64>]) {
    for (i, cam) in p.cameras.iter_mut().enumerate() {
        if let Some(a) = s.free[i] {
            let (dr, dt) = se3_exp(&dc[a]);
            *cam = CameraFromWorld::from_parts(dr * cam.rotation(), dr * cam.translation() + dt);
        }
    }
    for (x, d) in p.points.iter_mut().zip(dp) {
        *x += d;
    }
}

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
    let mut current = initial_cost;
    let mut lambda = options.initial_lambda;
    let (mut iterations, mut accepted) = (0, 0);
    while iterations < options.max_iterations && !problem.observations.is_empty() {
        iterations += 1;
        linearise(problem, projectors, &options.loss, &mut lin);
        accumulate(problem, &structure, &lin, &mut normal);
        let mut stepped = false;
        for _ in 0..10 {
            let Some((dc, dp)) = schur_step(problem, &structure, &normal, lambda, options.solver)
            else {
                lambda *= 10.0;
                continue;
            };
            let backup = (problem.cameras.clone(), problem.points.clone());
            apply(problem, &structure, &dc, &dp);
            let (c, _, _) = cost(problem, projectors, &options.loss);
            if c < current {
                let decrease = (current - c) / current.max(1e-300);
                current = c;
                lambda = (lambda / 3.0).max(1e-12);
                accepted += 1;
                stepped = decrease > options.function_tolerance;
                break;
            }
            problem.cameras = backup.0;
            problem.points = backup.1;
            lambda *= 4.0;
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
    };
    let summary = bundle_adjust(&mut problem, projector, options)?;
    Ok((problem.cameras[0], summary))
}

#[cfg(test)]
pub(crate) mod tests;
