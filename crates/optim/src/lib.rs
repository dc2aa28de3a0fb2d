//! Bundle adjustment: windowed BA with a sparse Jacobian (Schur complement on the points, the
//! reduced camera system on faer) and motion-only refinement.
//!
//! The solvers arrive with the optim issue; this crate defines the types they take.

/// Robust loss on the reprojection error norm, with a scale in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RobustLoss {
    /// Plain least squares.
    Squared,
    /// Quadratic below the scale, linear above.
    Huber(f64),
    /// `s² log(1 + r² / s²)`.
    Cauchy(f64),
}
