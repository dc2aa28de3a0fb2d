//! What stays fixed over the iterations: the numbering of free cameras, the observations of
//! each point, and the sparsity of the reduced camera system.

use super::*;

/// One observation linearised at the current estimate.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Linearised {
    pub(crate) r: Vector2<f64>,
    pub(crate) jc: Matrix2x6,
    pub(crate) jp: Matrix2x3<f64>,
    /// IRLS weight; 0 when the point is outside the camera's domain.
    pub(crate) w: f64,
    pub(crate) valid: bool,
}

/// The most terms of the reduced camera system per point (pairs of a point's observations)
/// at which its blocks are formed in parallel, each from its own terms. A point's terms share
/// its few `W_k V_j⁻¹`, which the point-by-point sweep keeps in cache for all of them; where
/// points have few terms (a sliding window's short tracks: the pipeline's windows, 14–16
/// per point, formed twice as fast in parallel on 2 cores) there is little to keep, and where
/// they have many (every camera seeing every point: BAL problems, 55–230 per point, 1.2–1.8
/// times slower in parallel) the sweep wins.
const PARALLEL_BLOCKS_MAX_TERMS: usize = 24;

/// Precomputed structure: free-camera numbering, observations per point, camera pairs.
pub(crate) struct Structure {
    /// Position of each camera in the reduced system (`None` if fixed).
    pub(crate) free: Vec<Option<usize>>,
    pub(crate) num_free: usize,
    /// Observations of each point (CSR).
    pub(crate) point_start: Vec<usize>,
    pub(crate) point_obs: Vec<usize>,
    /// Blocks `(a, b)`, `a ≤ b`, of the reduced camera system that can be non-zero.
    pub(crate) pairs: Vec<(usize, usize)>,
    /// Index in `pairs` of each free camera's diagonal block.
    pub(crate) diag: Vec<usize>,
    /// Per point (CSR): `(observation k1, observation k2, block)` for each pair of its
    /// observations from free cameras whose block is `(cam(k1), cam(k2))`.
    pub(crate) contrib_start: Vec<usize>,
    pub(crate) contrib: Vec<(u32, u32, u32)>,
    /// `contrib` grouped by block (CSR: each block's `(k1, k2)` in the points' order), when
    /// the blocks are formed in parallel; `None` when they are formed point by point.
    pub(crate) by_block: Option<BlockTerms>,
    /// `(k, l, block)`: the prior's off-diagonal block `(k, l)` (of free cameras, `k` the
    /// first of the pair in the reduced system) adds to that block.
    pub(crate) prior_blocks: Vec<(usize, usize, usize)>,
    /// The sparse pattern and its symbolic Cholesky factorisation, made at the first sparse
    /// solve and reused by every later one.
    pub(crate) sparse: std::sync::OnceLock<Option<SparsePattern>>,
}

/// The scalar sparsity of the reduced camera system, and its symbolic factorisation.
pub(crate) struct SparsePattern {
    pub(crate) symbolic: faer::sparse::SymbolicSparseColMat<usize>,
    pub(crate) argsort: faer::sparse::Argsort<usize>,
    pub(crate) llt: faer::sparse::linalg::solvers::SymbolicLlt<usize>,
}

impl Structure {
    pub(crate) fn new(p: &BundleProblem) -> Self {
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
            by_block: None,
            prior_blocks: Vec::new(),
            sparse: std::sync::OnceLock::new(),
        };
        this.build_pattern(p);
        if rayon::current_num_threads() > 1
            && this.contrib.len() <= PARALLEL_BLOCKS_MAX_TERMS * p.points.len()
        {
            this.by_block = Some(group_by_block(this.pairs.len(), &this.contrib));
        }
        this
    }

    /// The block pattern, once per problem.
    pub(crate) fn build_pattern(&mut self, p: &BundleProblem) {
        // Looked up for every pair of every point's observations: a fast hash.
        let mut index: rustc_hash::FxHashMap<(usize, usize), usize> = Default::default();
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
        if let Some(prior) = &p.prior {
            for (k, &ck) in prior.cameras.iter().enumerate() {
                for (l, &cl) in prior.cameras.iter().enumerate() {
                    let (Some(a), Some(b)) = (self.free[ck], self.free[cl]) else {
                        continue;
                    };
                    // A block the prior leaves zero (cameras it does not relate) adds no
                    // entry: a prior on many cameras keeps the system as sparse as it is.
                    if b <= a || prior.block(k, l).iter().all(|&v| v == 0.0) {
                        continue;
                    }
                    let next = self.pairs.len();
                    let block = *index.entry((a, b)).or_insert(next);
                    if block == next {
                        self.pairs.push((a, b));
                    }
                    self.prior_blocks.push((k, l, block));
                }
            }
        }
    }

    /// Scalar (row, column) entries of the reduced system, in block order: the 36 of each
    /// block, then the 36 mirrored ones of each off-diagonal block.
    pub(crate) fn scalar_entries(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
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

    pub(crate) fn sparse_pattern(&self) -> Option<&SparsePattern> {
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

    pub(crate) fn observations_of(&self, j: usize) -> &[usize] {
        &self.point_obs[self.point_start[j]..self.point_start[j + 1]]
    }
}

/// The terms `(k1, k2)` of each block of the reduced camera system (CSR).
pub(crate) struct BlockTerms {
    start: Vec<usize>,
    terms: Vec<(u32, u32)>,
}

impl BlockTerms {
    pub(crate) fn of(&self, block: usize) -> &[(u32, u32)] {
        &self.terms[self.start[block]..self.start[block + 1]]
    }
}

/// `contrib`'s `(k1, k2)` grouped by block, each block's in `contrib`'s order.
pub(crate) fn group_by_block(blocks: usize, contrib: &[(u32, u32, u32)]) -> BlockTerms {
    let mut start = vec![0usize; blocks + 1];
    for &(_, _, b) in contrib {
        start[b as usize + 1] += 1;
    }
    for b in 0..blocks {
        start[b + 1] += start[b];
    }
    let mut fill = start.clone();
    let mut terms = vec![(0, 0); contrib.len()];
    for &(k1, k2, b) in contrib {
        terms[fill[b as usize]] = (k1, k2);
        fill[b as usize] += 1;
    }
    BlockTerms { start, terms }
}
