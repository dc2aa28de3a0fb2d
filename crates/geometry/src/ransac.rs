//! One generic RANSAC: seeded by the caller's RNG (deterministic), MSAC scoring, an adaptive
//! iteration count from the inlier ratio and the confidence, and a final refit on the inliers.

use rand::RngExt;

use crate::error::GeometryError;

/// A model that RANSAC can estimate from minimal samples of `len()` data.
pub trait Estimator {
    /// The model.
    type Model: Clone;
    /// The minimal sample size.
    const MIN_SAMPLES: usize;
    /// Number of data.
    fn len(&self) -> usize;
    /// Whether there are no data.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Models that fit the sample exactly (there may be several, or none), appended to `out`.
    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Self::Model>);
    /// A model fitted to many data (least squares); `None` if it fails.
    fn fit_inliers(&self, inliers: &[usize], seed: &Self::Model) -> Option<Self::Model>;
    /// The residual of datum `i` under `model`, in the units of the threshold (pixels).
    fn residual(&self, model: &Self::Model, i: usize) -> f64;
}

/// RANSAC settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RansacParams {
    /// Inlier threshold on the residual (pixels).
    pub threshold: f64,
    /// Probability of drawing at least one all-inlier sample, for the adaptive stop.
    pub confidence: f64,
    /// Upper bound on iterations.
    pub max_iterations: usize,
    /// Lower bound on iterations.
    pub min_iterations: usize,
    /// Refit each new best model on its inliers during the search (LO-RANSAC). Worth it for
    /// noise-sensitive minimal solvers (5-point); a waste for stable ones (P3P) whose result
    /// is refined afterwards anyway.
    pub local_optimisation: bool,
}

impl Default for RansacParams {
    fn default() -> Self {
        Self {
            threshold: 1.0,
            confidence: 0.999,
            max_iterations: 1000,
            min_iterations: 10,
            local_optimisation: true,
        }
    }
}

impl RansacParams {
    fn validate(&self) -> Result<(), GeometryError> {
        if !(self.threshold.is_finite() && self.threshold > 0.0) {
            return Err(GeometryError::InvalidParameter(format!(
                "RANSAC threshold must be positive, got {}",
                self.threshold
            )));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(GeometryError::InvalidParameter(format!(
                "RANSAC confidence must be in (0, 1), got {}",
                self.confidence
            )));
        }
        if self.max_iterations == 0 {
            return Err(GeometryError::InvalidParameter(
                "RANSAC max_iterations must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// The outcome of RANSAC.
#[derive(Debug, Clone)]
pub struct RansacResult<M> {
    /// The model refitted on the inliers.
    pub model: M,
    /// Inlier flags, one per datum.
    pub inliers: Vec<bool>,
    /// Number of inliers.
    pub num_inliers: usize,
    /// Iterations run.
    pub iterations: usize,
}

/// At most this many local optimisations per run.
const LO_BUDGET: usize = 50;
/// Models whose MSAC cost is within this factor of the best are locally optimised too.
const LO_CANDIDATE_FACTOR: f64 = 1.5;

/// Iterations needed to draw one all-inlier sample of size `s` with probability `p` when a
/// fraction `w` of the data are inliers: `log(1 − p) / log(1 − wˢ)`.
pub fn required_iterations(w: f64, s: usize, p: f64) -> usize {
    let ws = w.powi(s as i32);
    if ws >= 1.0 {
        return 1;
    }
    if ws <= 0.0 {
        return usize::MAX;
    }
    let n = (1.0 - p).ln() / (1.0 - ws).ln();
    if n.is_finite() {
        n.ceil().max(1.0) as usize
    } else {
        usize::MAX
    }
}

/// Runs RANSAC. Samples are drawn from `rng`, so the same seed gives the same result.
pub fn ransac<E: Estimator, R: RngExt + ?Sized>(
    est: &E,
    params: &RansacParams,
    rng: &mut R,
) -> Result<RansacResult<E::Model>, GeometryError> {
    params.validate()?;
    let n = est.len();
    let s = E::MIN_SAMPLES;
    if n < s {
        return Err(GeometryError::NotEnoughPoints {
            solver: "RANSAC",
            needed: s,
            got: n,
        });
    }
    let t2 = params.threshold * params.threshold;
    let mut pool: Vec<usize> = (0..n).collect();
    let mut models = Vec::new();
    let mut inlier_buf = Vec::with_capacity(n);
    let mut lo_budget = LO_BUDGET;
    let mut best: Option<(E::Model, f64, usize)> = None;
    let mut needed = params.max_iterations;
    let mut iterations = 0;
    while iterations < needed.max(params.min_iterations).min(params.max_iterations) {
        iterations += 1;
        // Partial Fisher–Yates: the first s entries of the pool become the sample.
        for k in 0..s {
            let j = rng.random_range(k..n);
            pool.swap(k, j);
        }
        models.clear();
        est.fit_minimal(&pool[..s], &mut models);
        for m in &models {
            let best_cost = best.as_ref().map_or(f64::INFINITY, |b| b.1);
            // Candidates within 1.5x of the best are scored fully: a minimal model in the right
            // basin may score worse than a refined wrong one until it is refined itself.
            let lo_allowed = params.local_optimisation && lo_budget > 0;
            let bound = if lo_allowed {
                best_cost * LO_CANDIDATE_FACTOR
            } else {
                best_cost
            };
            let Some((cost, count)) = msac(est, m, t2, bound) else {
                continue;
            };
            let mut candidate = (m.clone(), cost, count);
            // Local optimisation (LO-RANSAC, Chum et al. 2003): refit on the inliers, which
            // repairs the noise sensitivity of minimal solvers.
            let best_count = best.as_ref().map_or(0, |b| b.2);
            if lo_allowed && count >= 2 * s && 10 * count >= 7 * best_count {
                lo_budget -= 1;
                local_optimisation(est, &mut candidate, t2, &mut inlier_buf);
            }
            if candidate.1 < best_cost {
                let w = candidate.2 as f64 / n as f64;
                needed = required_iterations(w, s, params.confidence);
                best = Some(candidate);
            }
        }
    }
    let mut best = best.ok_or(GeometryError::NoSolution("RANSAC found no model"))?;
    // A last local optimisation of the winner (a no-op if LO already converged on it).
    if params.local_optimisation {
        local_optimisation(est, &mut best, t2, &mut inlier_buf);
    }
    let model = best.0;
    let inliers = flags(est, &model, t2);
    let num_inliers = count(&inliers);
    if num_inliers < s {
        return Err(GeometryError::NoSolution(
            "fewer inliers than the minimal sample",
        ));
    }
    Ok(RansacResult {
        model,
        inliers,
        num_inliers,
        iterations,
    })
}

/// MSAC cost (inliers pay their squared residual, outliers the squared threshold) and inlier
/// count; `None` as soon as the cost reaches `bound`.
fn msac<E: Estimator>(est: &E, m: &E::Model, t2: f64, bound: f64) -> Option<(f64, usize)> {
    let (mut cost, mut count) = (0.0, 0usize);
    for i in 0..est.len() {
        let r = est.residual(m, i);
        let r2 = r * r;
        if r2 < t2 {
            cost += r2;
            count += 1;
        } else {
            cost += t2;
        }
        if cost >= bound {
            return None;
        }
    }
    Some((cost, count))
}

/// Iterated least squares on the inliers with a threshold shrinking from 3θ to θ (Lebeda,
/// Matas & Chum 2012, "Fixing the locally optimized RANSAC"): the wide first rounds let the
/// refit leave a wrong basin. A refit is kept only if it lowers the MSAC cost at θ.
fn local_optimisation<E: Estimator>(
    est: &E,
    best: &mut (E::Model, f64, usize),
    t2: f64,
    buf: &mut Vec<usize>,
) {
    const ROUNDS: usize = 4;
    let mut model = best.0.clone();
    for k in 0..ROUNDS {
        let m = 3.0 - 2.0 * k as f64 / (ROUNDS - 1) as f64;
        let wide = t2 * m * m;
        buf.clear();
        buf.extend((0..est.len()).filter(|&i| {
            let r = est.residual(&model, i);
            r * r < wide
        }));
        let Some(refit) = est.fit_inliers(buf, &model) else {
            return;
        };
        if let Some((cost, count)) = msac(est, &refit, t2, best.1) {
            *best = (refit.clone(), cost, count);
        }
        model = refit;
    }
}

fn flags<E: Estimator>(est: &E, model: &E::Model, t2: f64) -> Vec<bool> {
    (0..est.len())
        .map(|i| {
            let r = est.residual(model, i);
            r * r < t2
        })
        .collect()
}

fn count(f: &[bool]) -> usize {
    f.iter().filter(|&&b| b).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Fits a line y = a x + b.
    struct Line<'a>(&'a [(f64, f64)]);

    impl Estimator for Line<'_> {
        type Model = (f64, f64);
        const MIN_SAMPLES: usize = 2;
        fn len(&self) -> usize {
            self.0.len()
        }
        fn fit_minimal(&self, s: &[usize], out: &mut Vec<(f64, f64)>) {
            let (p, q) = (self.0[s[0]], self.0[s[1]]);
            if (q.0 - p.0).abs() > 1e-12 {
                let a = (q.1 - p.1) / (q.0 - p.0);
                out.push((a, p.1 - a * p.0));
            }
        }
        fn fit_inliers(&self, idx: &[usize], _: &(f64, f64)) -> Option<(f64, f64)> {
            let n = idx.len() as f64;
            let (sx, sy) = idx
                .iter()
                .fold((0.0, 0.0), |(a, b), &i| (a + self.0[i].0, b + self.0[i].1));
            let (mx, my) = (sx / n, sy / n);
            let (mut sxx, mut sxy) = (0.0, 0.0);
            for &i in idx {
                let (x, y) = self.0[i];
                sxx += (x - mx) * (x - mx);
                sxy += (x - mx) * (y - my);
            }
            let a = sxy / sxx;
            Some((a, my - a * mx))
        }
        fn residual(&self, m: &(f64, f64), i: usize) -> f64 {
            let (x, y) = self.0[i];
            (m.0 * x + m.1 - y).abs()
        }
    }

    #[test]
    fn finds_a_line_among_outliers_and_is_deterministic() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut data: Vec<(f64, f64)> =
            (0..100).map(|i| (i as f64, 2.0 * i as f64 + 1.0)).collect();
        for _ in 0..100 {
            data.push((
                rng.random_range(0.0..100.0),
                rng.random_range(-500.0..500.0),
            ));
        }
        let params = RansacParams {
            threshold: 0.5,
            ..Default::default()
        };
        let r1 = ransac(
            &Line(&data),
            &params,
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(9),
        )
        .unwrap();
        let r2 = ransac(
            &Line(&data),
            &params,
            &mut rand_chacha::ChaCha8Rng::seed_from_u64(9),
        )
        .unwrap();
        assert!((r1.model.0 - 2.0).abs() < 1e-9 && (r1.model.1 - 1.0).abs() < 1e-6);
        assert!(r1.num_inliers >= 100);
        assert_eq!(r1.model, r2.model);
        assert_eq!(r1.inliers, r2.inliers);
        assert!(
            r1.iterations < 200,
            "adaptive stop: {} iterations",
            r1.iterations
        );
    }

    #[test]
    fn bad_parameters_and_too_few_points_are_errors() {
        let data = [(0.0, 0.0)];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        assert!(ransac(&Line(&data), &RansacParams::default(), &mut rng).is_err());
        let two = [(0.0, 0.0), (1.0, 1.0)];
        let bad = RansacParams {
            threshold: f64::NAN,
            ..Default::default()
        };
        assert!(ransac(&Line(&two), &bad, &mut rng).is_err());
        assert_eq!(required_iterations(0.5, 2, 0.99), 17);
    }
}
