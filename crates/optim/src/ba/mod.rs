//! Levenberg–Marquardt bundle adjustment with the Schur complement on the points.
//!
//! Poses are `CameraFromWorld`, perturbed on the left, `T ← exp(δ^) T` with `δ = (ω, v)`, so
//! for `p = R X + t`: `∂p/∂δ = [−[p]× | I]` and `∂p/∂X = R` (Barfoot, eq. 7.185). With
//! `J_c = J_π [−[p]× | I]` and `J_p = J_π R` per observation, the damped normal equations
//! `[U W; Wᵀ V] [δc; δp] = −[g_c; g_p]` reduce to `(U − W V⁻¹ Wᵀ) δc = −g_c + W V⁻¹ g_p`
//! (Triggs et al. 2000, §6.1), and `δp = V⁻¹ (−g_p − Wᵀ δc)`.

use std::time::{Duration, Instant};

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use monocle_camera::CameraModel;
use monocle_geometry::lie::{se3_exp, skew};
use monocle_geometry::CameraFromWorld;
use nalgebra::{Matrix2x3, Matrix3, Matrix6, Point2, Point3, SMatrix, Vector2, Vector3, Vector6};
use rayon::prelude::*;

use crate::loss::RobustLoss;

pub(crate) type Matrix2x6 = SMatrix<f64, 2, 6>;
pub(crate) type Matrix6x3 = SMatrix<f64, 6, 3>;

mod marginal;
mod normal;
mod prior;
mod problem;
mod schur;
mod solve;
mod structure;

pub use marginal::marginalise;
pub(crate) use normal::*;
pub use prior::PosePrior;
pub(crate) use problem::*;
pub use problem::{BaOptions, BaSummary, BundleProblem, LinearSolver, Observation, OptimError};
pub(crate) use schur::*;
pub use solve::{
    bundle_adjust, bundle_adjust_cameras, bundle_adjust_cameras_in, bundle_adjust_in, motion_only,
    BaRun, BaWorkspace,
};
pub(crate) use structure::*;

#[cfg(test)]
pub(crate) mod tests;
