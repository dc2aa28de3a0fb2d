//! Pure rotation between two views: bearing pairs related by `f₂ ≃ R f₁` (no translation, or
//! points at infinity). The model a monocular pipeline falls back to when there is no parallax
//! to triangulate from.

use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::RngExt;

use crate::error::check_bearings;
use crate::error::GeometryError;
use crate::ransac::{ransac, Estimator, RansacParams};

/// The rotation `R` minimising `Σ wᵢ |f₂ᵢ − R f₁ᵢ|²` (Kabsch / orthogonal Procrustes): with
/// `H = Σ wᵢ f₂ᵢ f₁ᵢᵀ = U S Vᵀ`, `R = U diag(1, 1, det(U Vᵀ)) Vᵀ`. Needs two non-parallel
/// pairs; errors otherwise.
pub fn rotation_from_bearings(
    f1: &[Vector3<f64>],
    f2: &[Vector3<f64>],
) -> Result<Rotation3<f64>, GeometryError> {
    check_bearings("rotation_from_bearings", f1, f2, 2)?;
    let mut h = Matrix3::zeros();
    for (a, b) in f1.iter().zip(f2) {
        h += b.normalize() * a.normalize().transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(GeometryError::Degenerate("rotation SVD failed"));
    };
    // The second singular value vanishes when all pairs are parallel: the rotation about
    // their common direction is then free.
    let mut s = svd.singular_values.as_slice().to_vec();
    s.sort_by(|a, b| b.total_cmp(a));
    if !(s[1] > 1e-9 * s[0].max(f64::MIN_POSITIVE)) {
        return Err(GeometryError::Degenerate("parallel bearings"));
    }
    let d = (u * vt).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt;
    Ok(Rotation3::from_matrix_unchecked(r))
}

/// RANSAC estimator of a pure rotation; residual = angle between `f₂` and `R f₁` × `focal`.
#[derive(Debug, Clone, Copy)]
pub struct RotationEstimator<'a> {
    /// Bearings in the first view.
    pub f1: &'a [Vector3<f64>],
    /// Bearings in the second view.
    pub f2: &'a [Vector3<f64>],
    /// Pixels per radian.
    pub focal: f64,
}

impl Estimator for RotationEstimator<'_> {
    type Model = Rotation3<f64>;
    const MIN_SAMPLES: usize = 2;

    fn len(&self) -> usize {
        self.f1.len()
    }

    fn fit_minimal(&self, s: &[usize], out: &mut Vec<Rotation3<f64>>) {
        let a = [self.f1[s[0]], self.f1[s[1]]];
        let b = [self.f2[s[0]], self.f2[s[1]]];
        if let Ok(r) = rotation_from_bearings(&a, &b) {
            out.push(r);
        }
    }

    fn fit_inliers(&self, inliers: &[usize], _seed: &Rotation3<f64>) -> Option<Rotation3<f64>> {
        let a: Vec<_> = inliers.iter().map(|&i| self.f1[i]).collect();
        let b: Vec<_> = inliers.iter().map(|&i| self.f2[i]).collect();
        rotation_from_bearings(&a, &b).ok()
    }

    fn residual(&self, r: &Rotation3<f64>, i: usize) -> f64 {
        let p = r * self.f1[i];
        let f = &self.f2[i];
        p.cross(f).norm().atan2(p.dot(f)) * self.focal
    }
}

/// A pure rotation with its support.
#[derive(Debug, Clone)]
pub struct RelativeRotation {
    /// `second_from_first`.
    pub rotation: Rotation3<f64>,
    /// Inlier flags.
    pub inliers: Vec<bool>,
    /// Their number.
    pub num_inliers: usize,
}

/// Pure-rotation RANSAC on bearing pairs (threshold in pixels through `focal`).
pub fn estimate_rotation<R: RngExt + ?Sized>(
    f1: &[Vector3<f64>],
    f2: &[Vector3<f64>],
    focal: f64,
    params: &RansacParams,
    rng: &mut R,
) -> Result<RelativeRotation, GeometryError> {
    check_bearings("estimate_rotation", f1, f2, 2)?;
    let est = RotationEstimator { f1, f2, focal };
    let result = ransac(&est, params, rng)?;
    Ok(RelativeRotation {
        rotation: result.model,
        inliers: result.inliers,
        num_inliers: result.num_inliers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn scene(n: usize, seed: u64) -> (Rotation3<f64>, Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let r = Rotation3::new(Vector3::new(0.1, -0.3, 0.05));
        let f1: Vec<_> = (0..n)
            .map(|_| {
                Vector3::new(
                    rng.random_range(-0.5..0.5),
                    rng.random_range(-0.4..0.4),
                    1.0,
                )
                .normalize()
            })
            .collect();
        let f2 = f1.iter().map(|f| r * f).collect();
        (r, f1, f2)
    }

    #[test]
    fn kabsch_recovers_an_exact_rotation() {
        let (r, f1, f2) = scene(20, 1);
        let est = rotation_from_bearings(&f1, &f2).unwrap();
        assert!(est.angle_to(&r) < 1e-12);
    }

    #[test]
    fn ransac_ignores_outliers() {
        let (r, f1, mut f2) = scene(100, 2);
        let off = Rotation3::new(Vector3::new(0.0, 0.2, 0.0));
        for f in f2.iter_mut().take(40) {
            *f = off * *f;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let est = estimate_rotation(&f1, &f2, 500.0, &RansacParams::default(), &mut rng).unwrap();
        assert!(
            (est.rotation.matrix() - r.matrix()).norm() < 1e-12,
            "{} {}",
            (est.rotation.matrix() - r.matrix()).norm(),
            est.num_inliers
        );
        assert_eq!(est.num_inliers, 60);
    }

    #[test]
    fn parallel_or_too_few_bearings_are_errors() {
        let f = vec![Vector3::z(); 5];
        assert!(rotation_from_bearings(&f, &f).is_err());
        assert!(rotation_from_bearings(&f[..1], &f[..1]).is_err());
        let nan = vec![Vector3::new(f64::NAN, 0.0, 1.0); 3];
        assert!(rotation_from_bearings(&nan, &nan).is_err());
    }
}
