//! Small helpers for null spaces of stacked linear constraints.

use nalgebra::{SMatrix, SVector};

/// Accumulates `AᵀA` for rows of `N` unknowns, so that large systems never materialise `A`.
#[derive(Debug, Clone)]
pub(crate) struct NormalEquations<const N: usize> {
    pub ata: SMatrix<f64, N, N>,
    pub rows: usize,
}

impl<const N: usize> NormalEquations<N> {
    pub fn new() -> Self {
        Self {
            ata: SMatrix::zeros(),
            rows: 0,
        }
    }

    pub fn add_row(&mut self, row: &SVector<f64, N>) {
        self.ata += row * row.transpose();
        self.rows += 1;
    }
}

/// `null_vector` needs a concrete size for nalgebra's eigen decomposition.
macro_rules! null_vector_for {
    ($($n:literal),*) => {$(
        impl NormalEquations<$n> {
    /// The unit vector minimising `|A x|`, and the ratio of the two smallest eigenvalues'
    /// square roots to the largest (σ_min/σ_max, σ_next/σ_max): the second small means the
    /// null space has more than one dimension (a degenerate configuration).
    pub fn null_vector(&self) -> (SVector<f64, $n>, f64, f64) {
        let eig = self.ata.symmetric_eigen();
        let mut order: [usize; $n] = std::array::from_fn(|i| i);
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let max = eig.eigenvalues[order[$n - 1]].max(1e-300);
        let s0 = (eig.eigenvalues[order[0]].max(0.0) / max).sqrt();
        let s1 = (eig.eigenvalues[order[1]].max(0.0) / max).sqrt();
        (eig.eigenvectors.column(order[0]).into_owned(), s0, s1)
    }
        }
    )*};
}

null_vector_for!(12);

/// The right null vector of a stacked constraint matrix with `N` columns (rows given), by an
/// SVD of the matrix itself (padded with zero rows to be square at least): accurate where
/// `AᵀA` would square the condition number. Also returns σ_min/σ_max and σ_next/σ_max.
pub(crate) fn null_vector_svd<const N: usize>(
    rows: &[SVector<f64, N>],
) -> Option<(SVector<f64, N>, f64, f64)> {
    let m = rows.len().max(N);
    let a = nalgebra::DMatrix::<f64>::from_fn(m, N, |r, c| rows.get(r).map_or(0.0, |row| row[c]));
    let svd = a.svd(false, true);
    let v_t = svd.v_t?;
    let s = &svd.singular_values;
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    order.sort_by(|&i, &j| s[i].total_cmp(&s[j]));
    let max = s[order[N - 1]].max(1e-300);
    let v = SVector::<f64, N>::from_fn(|i, _| v_t[(order[0], i)]);
    Some((v, s[order[0]] / max, s[order[1]] / max))
}
