//! How noisy the reference itself is: the part of the ATE that no estimate can remove.
//!
//! Take the second differences `Δ²x_i = x_{i+1} − 2 x_i + x_{i−1}` of the reference `r = p + n`
//! (true path `p`, reference noise `n`) and of the aligned estimate `e = p + m` (its own error
//! `m`). When `n` is white, independent from frame to frame with `E|n_i|² = σ²`, and
//! independent of `p` and `m`,
//!
//! `E|Δ²r|² − E⟨Δ²r, Δ²e⟩ = 6 σ²`
//!
//! (the weights 1, −2, 1 square-sum to 6): the true motion `Δ²p` and the estimate's own error
//! cancel, so any estimate that follows the true motion measures the reference's noise. A
//! perfect estimate, aligned in Sim(3), then scores an ATE of about σ. What is not white in the
//! reference (a slow bias) is not counted: σ is a lower bound on its error. The estimate must
//! be at the reference's scale (aligned in Sim(3), or metric): a wrong scale leaves part of
//! the true motion in the difference.

use nalgebra::Point3;

/// The reference's white position noise, as seen through an estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceNoise {
    /// RMS of the reference's white position noise (reference units, 3D): about the ATE a
    /// perfect estimate would score.
    pub sigma: f64,
    /// The same figure for the estimate's own frame-to-frame noise, measured against the
    /// reference's motion.
    pub estimate_sigma: f64,
}

/// Estimates the reference's white noise from `aligned` (the estimate's centres after the
/// alignment) and `reference` (the same length, pose `i` ↔ pose `i`). `None` with fewer than
/// three poses.
pub fn reference_noise(
    aligned: &[Point3<f64>],
    reference: &[Point3<f64>],
) -> Option<ReferenceNoise> {
    let n = aligned.len().min(reference.len());
    if n < 3 {
        return None;
    }
    let second =
        |x: &[Point3<f64>], i: usize| x[i + 1].coords - 2.0 * x[i].coords + x[i - 1].coords;
    let (mut rr, mut re, mut ee) = (0.0, 0.0, 0.0);
    for i in 1..n - 1 {
        let (r, e) = (second(reference, i), second(aligned, i));
        rr += r.norm_squared();
        re += r.dot(&e);
        ee += e.norm_squared();
    }
    let m = (n - 2) as f64;
    let sigma = |excess: f64| (excess / m / 6.0).max(0.0).sqrt();
    Some(ReferenceNoise {
        sigma: sigma(rr - re),
        estimate_sigma: sigma(ee - re),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A smooth hand-held-like path: a slow loop with a faster wobble.
    fn path(n: usize) -> Vec<Point3<f64>> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.05;
                Point3::new(t.sin() + 0.1 * (7.0 * t).sin(), (0.5 * t).cos(), 0.2 * t)
            })
            .collect()
    }

    /// Each coordinate drawn from N(0, (σ/√3)²), so that `E|x|² = σ²`.
    fn noisy(p: &[Point3<f64>], sigma: f64, rng: &mut ChaCha8Rng) -> Vec<Point3<f64>> {
        let mut gauss = || {
            // Box–Muller.
            let (u, v): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random::<f64>());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let s = sigma / 3f64.sqrt();
        p.iter()
            .map(|x| x + nalgebra::Vector3::new(gauss(), gauss(), gauss()) * s)
            .collect()
    }

    #[test]
    fn an_exact_reference_has_no_noise() {
        let p = path(300);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let e = noisy(&p, 0.01, &mut rng);
        let f = reference_noise(&e, &p).unwrap();
        // What the cross term of the estimate's own noise leaves on 300 poses: under 2 % of it.
        assert!(f.sigma < 0.02 * 0.01, "{f:?}");
        assert!((f.estimate_sigma - 0.01).abs() < 0.001, "{f:?}");
    }

    #[test]
    fn white_reference_noise_is_measured_through_a_noisy_estimate() {
        let p = path(4000);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let r = noisy(&p, 0.002, &mut rng);
        for own in [0.0, 0.001, 0.003] {
            let e = noisy(&p, own, &mut rng);
            let f = reference_noise(&e, &r).unwrap();
            assert!((f.sigma - 0.002).abs() < 0.1 * 0.002, "own {own}: {f:?}");
            assert!(
                (f.estimate_sigma - own).abs() < 0.1 * 0.002 + 0.1 * own,
                "{f:?}"
            );
        }
    }

    #[test]
    fn too_few_poses_give_none() {
        let p = path(2);
        assert!(reference_noise(&p, &p).is_none());
        assert!(reference_noise(&[], &[]).is_none());
    }
}
