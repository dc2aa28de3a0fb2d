//! What both error measures share: summary statistics, the path length and the angle of a
//! rotation.

use monocle_geometry::WorldFromCamera;
use nalgebra::Rotation3;

/// Summary statistics of a list of errors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorStats {
    /// Root mean square.
    pub rmse: f64,
    /// Mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// Maximum.
    pub max: f64,
}

impl ErrorStats {
    /// Statistics of `errors` (all zero when empty).
    pub fn of(errors: &[f64]) -> Self {
        if errors.is_empty() {
            return Self::default();
        }
        let n = errors.len() as f64;
        let mut sorted = errors.to_vec();
        sorted.sort_by(f64::total_cmp);
        let mid = sorted.len() / 2;
        let median = if sorted.len().is_multiple_of(2) {
            0.5 * (sorted[mid - 1] + sorted[mid])
        } else {
            sorted[mid]
        };
        Self {
            rmse: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            mean: errors.iter().sum::<f64>() / n,
            median,
            max: sorted[sorted.len() - 1],
        }
    }
}

/// The length of the path through the camera centres.
pub fn path_length(poses: &[WorldFromCamera]) -> f64 {
    poses
        .windows(2)
        .map(|w| (w[1].translation() - w[0].translation()).norm())
        .sum()
}

/// The angle of a rotation, from its antisymmetric part and trace (robust near zero, where
/// `acos` of the trace is not).
pub(crate) fn angle(r: &Rotation3<f64>) -> f64 {
    let m = r.matrix();
    let sin = 0.5
        * nalgebra::Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        )
        .norm();
    sin.atan2(0.5 * (m.trace() - 1.0))
}
