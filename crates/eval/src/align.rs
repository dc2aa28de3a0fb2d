//! The alignment of an estimated trajectory onto a reference: Umeyama's closed-form
//! least-squares similarity ([`monocle_geometry::umeyama`]).

use monocle_geometry::World;
use nalgebra::{Point3, Rotation3, Vector3};

use crate::EvalError;

/// Which transformation aligns the estimate to the reference before errors are measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Alignment {
    /// None: compare as given.
    None,
    /// Rotation and translation (`evo_ape -a`).
    Se3,
    /// Rotation, translation and scale (`evo_ape -as`); what monocular VO is judged by.
    Sim3,
}

/// `x ↦ s R x + t`, mapping estimate coordinates into reference coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Scale `s`.
    pub scale: f64,
    /// Rotation `R`.
    pub rotation: Rotation3<f64>,
    /// Translation `t`.
    pub translation: Vector3<f64>,
}

impl Similarity {
    /// The identity.
    pub fn identity() -> Self {
        Self {
            scale: 1.0,
            rotation: Rotation3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// Applies the similarity to a point.
    pub fn apply(&self, x: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rotation * x.coords * self.scale + self.translation)
    }
}

/// The similarity that best maps `estimate` onto `reference` in least squares. When the
/// estimate does not move (a camera that only rotated) the scale is undetermined and kept at 1;
/// a Sim(3) alignment onto a reference that does not move is an error (any scale, 0 included,
/// would fit it, and an ATE of 0 would say nothing).
pub fn align(
    estimate: &[Point3<f64>],
    reference: &[Point3<f64>],
    kind: Alignment,
) -> Result<Similarity, EvalError> {
    if estimate.len() != reference.len() {
        return Err(EvalError::LengthMismatch {
            estimate: estimate.len(),
            reference: reference.len(),
        });
    }
    if let Some(i) = estimate
        .iter()
        .chain(reference)
        .position(|p| !p.coords.iter().all(|v| v.is_finite()))
    {
        return Err(EvalError::NonFinite(i % estimate.len().max(1)));
    }
    if kind == Alignment::None {
        return Ok(Similarity::identity());
    }
    let n = estimate.len();
    if n < 1 {
        return Err(EvalError::TooFew { needed: 1, got: n });
    }
    if kind == Alignment::Sim3 {
        let mu_y = reference.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n as f64;
        let var_y = reference
            .iter()
            .map(|y| (y.coords - mu_y).norm_squared())
            .sum::<f64>()
            / n as f64;
        // A spread below a billionth of the positions' size is rounding, not motion.
        if var_y.sqrt() <= 1e-9 * (1.0 + mu_y.norm()) {
            return Err(EvalError::MotionlessReference { poses: n });
        }
    }
    let fit =
        monocle_geometry::umeyama::<World, World>(estimate, reference, kind == Alignment::Sim3);
    Ok(fit.map_or_else(Similarity::identity, |s| Similarity {
        scale: s.scale,
        rotation: s.rotation,
        translation: s.translation,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn a_known_similarity_is_recovered(
            axis in prop::array::uniform3(-2.0f64..2.0),
            t in prop::array::uniform3(-5.0f64..5.0),
            scale in 0.1f64..10.0,
            pts in prop::collection::vec(prop::array::uniform3(-10.0f64..10.0), 4..30),
        ) {
            let truth = Similarity {
                scale,
                rotation: Rotation3::new(Vector3::from(axis)),
                translation: Vector3::from(t),
            };
            let est: Vec<Point3<f64>> = pts.iter().map(|p| Point3::from(*p)).collect();
            let reference: Vec<_> = est.iter().map(|p| truth.apply(p)).collect();
            // Needs a non-degenerate (non-collinear) spread.
            let mu = est.iter().map(|p| p.coords).sum::<Vector3<f64>>() / est.len() as f64;
            let cov = est.iter().map(|p| (p.coords - mu) * (p.coords - mu).transpose()).sum::<nalgebra::Matrix3<f64>>();
            prop_assume!(cov.symmetric_eigenvalues().min() > 1.0);
            let s = align(&est, &reference, Alignment::Sim3).unwrap();
            prop_assert!((s.scale - scale).abs() < 1e-9 * scale);
            for (e, r) in est.iter().zip(&reference) {
                prop_assert!((s.apply(e) - r).norm() < 1e-8 * (1.0 + r.coords.norm()));
            }
        }
    }

    #[test]
    fn mismatched_and_non_finite_inputs_are_errors() {
        let a = vec![Point3::origin(); 3];
        assert!(align(&a, &a[..2], Alignment::Sim3).is_err());
        let b = vec![Point3::new(f64::NAN, 0.0, 0.0); 3];
        assert!(align(&a, &b, Alignment::Sim3).is_err());
        assert!(align(&[], &[], Alignment::Sim3).is_err());
    }

    #[test]
    fn a_camera_that_only_rotates_keeps_unit_scale() {
        let still = vec![Point3::origin(); 5];
        let moving: Vec<_> = (0..5).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        let s = align(&still, &moving, Alignment::Sim3).unwrap();
        assert_eq!(s.scale, 1.0);
    }

    #[test]
    fn a_motionless_reference_cannot_be_sim3_aligned() {
        let still = vec![Point3::new(3.0, -2.0, 1e4); 5];
        let moving: Vec<_> = (0..5).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert_eq!(
            align(&moving, &still, Alignment::Sim3),
            Err(EvalError::MotionlessReference { poses: 5 })
        );
        assert!(align(&moving, &still, Alignment::Se3).is_ok());
    }
}
