//! One damped step: the Schur complement on the points, factorised dense or sparse.

use super::*;

/// Damping added to a diagonal block: Marquardt's `λ diag`, with a floor so that an
/// unobserved direction stays invertible.
pub(crate) fn damp<const D: usize>(m: &SMatrix<f64, D, D>, lambda: f64) -> SMatrix<f64, D, D> {
    let mut d = *m;
    for i in 0..D {
        d[(i, i)] += lambda * m[(i, i)].max(1e-6) + 1e-12;
    }
    d
}

/// `m −= a bᵀ`, column by column (`(a bᵀ)_c = Σ_k a_k b_ck`, the sum in `k`'s order, as
/// nalgebra's product forms it): no transposed copy of `b`, and each column's six rows in
/// one vector loop.
#[inline(always)]
fn sub_a_bt(m: &mut Matrix6<f64>, a: &Matrix6x3, b: &Matrix6x3) {
    let (a, b) = (a.as_slice(), b.as_slice());
    for (c, col) in m.as_mut_slice().chunks_exact_mut(6).enumerate() {
        let (b0, b1, b2) = (b[c], b[6 + c], b[12 + c]);
        for r in 0..6 {
            col[r] -= a[r] * b0 + a[6 + r] * b1 + a[12 + r] * b2;
        }
    }
}

/// The points' part of the reduced camera system, `S −= W V⁻¹ Wᵀ` and `r += W V⁻¹ g_p`,
/// point by point: the step's hot loop, run by pulp inside a function compiled for the CPU's
/// SIMD (its body inlined there). The sums' order is the same at every width, so the bits are.
struct EliminatePoints<'a> {
    p: &'a BundleProblem,
    s: &'a Structure,
    n: &'a Normal,
    vinv: &'a [Matrix3<f64>],
    wv: &'a mut [Matrix6x3],
    blocks: &'a mut [Matrix6<f64>],
    rhs: &'a mut [Vector6<f64>],
}

impl pulp::WithSimd for EliminatePoints<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            p,
            s,
            n,
            vinv,
            wv,
            blocks,
            rhs,
        } = self;
        for (j, vinv_j) in vinv.iter().enumerate() {
            if p.fixed_points.get(j).copied().unwrap_or(false) {
                continue;
            }
            for &k in s.observations_of(j) {
                wv[k] = n.wk[k] * vinv_j;
                if let Some(a) = s.free[p.observations[k].camera] {
                    rhs[a] += wv[k] * n.gp[j];
                }
            }
            for &(k1, k2, block) in &s.contrib[s.contrib_start[j]..s.contrib_start[j + 1]] {
                sub_a_bt(
                    &mut blocks[block as usize],
                    &wv[k1 as usize],
                    &n.wk[k2 as usize],
                );
            }
        }
    }
}

/// One block of the reduced camera system, `S_ab −= Σ W_k1 V⁻¹ W_k2ᵀ` over its terms in
/// their order (the points'), compiled by pulp as [`EliminatePoints`] is: the same bits.
struct EliminateBlock<'a> {
    block: &'a mut Matrix6<f64>,
    terms: &'a [(u32, u32)],
    wv: &'a [Matrix6x3],
    wk: &'a [Matrix6x3],
}

impl pulp::WithSimd for EliminateBlock<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        for &(k1, k2) in self.terms {
            sub_a_bt(self.block, &self.wv[k1 as usize], &self.wk[k2 as usize]);
        }
    }
}

/// Camera steps (free cameras, in order) and point steps.
pub(crate) type Step = (Vec<Vector6<f64>>, Vec<Vector3<f64>>);

/// Solves the damped system by the Schur complement; returns the camera and point steps.
/// `wv` is scratch: one `W_k V_j⁻¹` per observation, each formed once and used in every
/// block its point contributes to.
pub(crate) fn schur_step(
    p: &BundleProblem,
    s: &Structure,
    n: &Normal,
    lambda: f64,
    solver: LinearSolver,
    wv: &mut Vec<Matrix6x3>,
) -> Option<Step> {
    let nf = s.num_free;
    let fixed_point = |j: usize| p.fixed_points.get(j).copied().unwrap_or(false);
    let vinv: Vec<Matrix3<f64>> =
        n.v.par_iter()
            .with_min_len(256)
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
    wv.resize(n.wk.len(), Matrix6x3::zeros());
    match &s.by_block {
        None => pulp::Arch::new().dispatch(EliminatePoints {
            p,
            s,
            n,
            vinv: &vinv,
            wv,
            blocks: &mut blocks,
            rhs: &mut rhs,
        }),
        // The same sums, each block from its own terms in parallel.
        Some(by_block) => {
            wv.par_iter_mut()
                .with_min_len(256)
                .zip(p.observations.par_iter().zip(n.wk.par_iter()))
                .for_each(|(w, (ob, wk))| {
                    if !fixed_point(ob.point) {
                        *w = wk * vinv[ob.point];
                    }
                });
            for j in (0..p.points.len()).filter(|&j| !fixed_point(j)) {
                for &k in s.observations_of(j) {
                    if let Some(a) = s.free[p.observations[k].camera] {
                        rhs[a] += wv[k] * n.gp[j];
                    }
                }
            }
            let wv = &wv[..];
            blocks.par_iter_mut().enumerate().for_each(|(b, block)| {
                pulp::Arch::new().dispatch(EliminateBlock {
                    block,
                    terms: by_block.of(b),
                    wv,
                    wk: &n.wk,
                })
            });
        }
    }
    if let Some(prior) = &p.prior {
        for &(k, l, block) in &s.prior_blocks {
            blocks[block] += prior.block(k, l);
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
        .into_par_iter()
        .with_min_len(256)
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

pub(crate) fn apply(
    p: &mut BundleProblem,
    s: &Structure,
    dc: &[Vector6<f64>],
    dp: &[Vector3<f64>],
) {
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
