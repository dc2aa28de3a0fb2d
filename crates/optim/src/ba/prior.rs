//! A Gaussian prior on several cameras, as marginalisation leaves it: the cost
//! `δᵀ H δ + 2 bᵀ δ` with `δ` stacking, per camera, `log(pose · mean⁻¹)`, the twist `(ω, v)`
//! that takes the linearisation point to the pose under the left update. `H` and `b` stay at
//! the linearisation point (first-estimate Jacobians: the twist moves by the update to first
//! order, so its Jacobian is the identity).

use nalgebra::{DMatrix, DVector};

use super::*;
use monocle_geometry::lie::se3_log;

/// A prior on the cameras `cameras` of a problem.
#[derive(Debug, Clone, PartialEq)]
pub struct PosePrior {
    /// Indices into [`BundleProblem::cameras`], distinct.
    pub cameras: Vec<usize>,
    /// Each camera's linearisation point.
    pub means: Vec<CameraFromWorld>,
    /// `H`, 6n × 6n, symmetric positive semi-definite (pixels² per unit twist²).
    pub information: DMatrix<f64>,
    /// `b`, 6n: the cost's half gradient at the means.
    pub gradient: DVector<f64>,
}

impl PosePrior {
    /// The stacked twists `δ` of the problem's current poses.
    pub(crate) fn delta(&self, cameras: &[CameraFromWorld]) -> DVector<f64> {
        let mut d = DVector::zeros(6 * self.cameras.len());
        for (k, (&c, mean)) in self.cameras.iter().zip(&self.means).enumerate() {
            let rel = cameras[c] * mean.inverse();
            let xi = se3_log(rel.rotation(), rel.translation());
            d.fixed_rows_mut::<6>(6 * k).copy_from(&xi);
        }
        d
    }

    /// `δᵀ H δ + 2 bᵀ δ`.
    pub(crate) fn cost(&self, cameras: &[CameraFromWorld]) -> f64 {
        let d = self.delta(cameras);
        d.dot(&(&self.information * &d)) + 2.0 * self.gradient.dot(&d)
    }

    /// The half gradient `H δ + b`, per camera of the prior.
    pub(crate) fn half_gradient(&self, cameras: &[CameraFromWorld]) -> DVector<f64> {
        &self.information * self.delta(cameras) + &self.gradient
    }

    /// The 6 × 6 block `(k, l)` of `H`.
    pub(crate) fn block(&self, k: usize, l: usize) -> Matrix6<f64> {
        self.information
            .fixed_view::<6, 6>(6 * k, 6 * l)
            .into_owned()
    }

    pub(crate) fn validate(&self, num_cameras: usize) -> Result<(), OptimError> {
        let bad = |m: String| Err(OptimError::InvalidProblem(m));
        let n = self.cameras.len();
        if self.means.len() != n
            || self.information.shape() != (6 * n, 6 * n)
            || self.gradient.len() != 6 * n
        {
            return bad(format!(
                "prior on {n} cameras with {} means, a {}x{} information and {} gradient entries",
                self.means.len(),
                self.information.nrows(),
                self.information.ncols(),
                self.gradient.len()
            ));
        }
        let mut seen = vec![false; num_cameras];
        for &c in &self.cameras {
            if c >= num_cameras || std::mem::replace(&mut seen[c], true) {
                return bad(format!("prior camera {c} out of range or repeated"));
            }
        }
        let finite = self.information.iter().all(|v| v.is_finite())
            && self.gradient.iter().all(|v| v.is_finite())
            && self
                .means
                .iter()
                .all(|m| m.to_matrix3x4().iter().all(|v| v.is_finite()));
        if !finite {
            return bad("prior is not finite".into());
        }
        Ok(())
    }
}
