//! Self-calibration of the lens's radial coefficient k1 from the keyframe window, in turns.
//!
//! A calibration off by a fraction of a pixel at the image's edge bends a monocular
//! trajectory: through a turn the poses and points absorb the error into the scale (KITTI 00's
//! calibration makes its first 200 frames 7 % longer after the 90° turn of frames 100–130;
//! docs/pipeline.md, "Self-calibration"). Under translation alone the trajectory absorbs a
//! change of k1 almost entirely, so k1 cannot be told from the data there; a rotation sweeps
//! the points across the image's radius and separates the two (as in G. Stein, "Lens
//! distortion calibration using point correspondences", CVPR 1997). So k1 is estimated only
//! when the window's orientations span a turn, and taken only when the data moves the image's
//! farthest corner by more than a calibration leaves, by more than three of the estimate's
//! standard deviations.
//!
//! The estimate is one Gauss–Newton step on k1 after the window's adjustment, with the poses
//! and points free: the normal equation of k1 after the Schur complement of the others,
//! `(H_kk − H_kx H_xx⁻¹ H_xk) δ = b_k`. Its left side is the part of a change of k1 that the
//! poses and points cannot absorb: the window is adjusted once more with its pixels replaced
//! by the projections moved along `∂π/∂k1 ε`, and what stays unexplained, `r̃`, gives
//! `H_eff = |r̃|² / ε²` and `b = r̃ᵀ r / ε` (r the window's residuals).

use monocle_camera::{Camera, CameraModel};
use monocle_optim::{bundle_adjust_in, BaOptions, BaWorkspace, BundleProblem, RobustLoss};
use nalgebra::Point2;

use crate::config::BaConfig;

/// The perturbation of k1 whose unexplained part is measured (small enough to be linear:
/// about 0.1 px at a KITTI image's corner).
const EPSILON: f64 = 1e-3;

/// Levenberg–Marquardt iterations of the perturbed adjustment (a linear problem from its
/// optimum: two suffice).
const ITERATIONS: usize = 3;

/// The estimate runs on every this many adjustments of a window that spans a turn: the
/// window moves by a keyframe between adjustments, so consecutive estimates share most of
/// their data, and each costs about one more adjustment.
const EVERY: usize = 4;

/// A correction is taken only when it exceeds this many of the estimate's standard
/// deviations: a window whose few or noisy points say little of k1 leaves the calibration.
const SIGNIFICANCE: f64 = 3.0;

/// Standard deviation of a weak prior on k1 about the calibration's value: it keeps the step
/// finite where the window says nothing of k1.
const PRIOR_SIGMA: f64 = 0.05;

/// Self-calibration settings.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SelfCalibration {
    /// The window's orientations must span at least this (radians).
    pub min_rotation: f64,
    /// The estimate must move the farthest image corner by more than this (pixels) from the
    /// calibration's k1; otherwise the calibration's k1 is kept.
    pub min_correction_px: f64,
    /// The loss that weighs each residual, as in the adjustment.
    pub loss: RobustLoss,
    /// The calibration's k1, which the estimate departs from.
    pub prior_k1: f64,
    /// Adjustments of turning windows since the last estimate.
    since: usize,
}

/// The largest angle between the orientation of the window's last camera and any other.
fn rotation_span(problem: &BundleProblem) -> f64 {
    let Some(last) = problem.cameras.last() else {
        return 0.0;
    };
    problem
        .cameras
        .iter()
        .map(|c| (c.rotation() * last.rotation().inverse()).angle())
        .fold(0.0, f64::max)
}

impl SelfCalibration {
    /// The settings of `config`, with the calibration's k1 of `camera`; `None` when
    /// self-calibration is off or the camera's model has no self-calibrated k1.
    pub fn for_camera(camera: &Camera, config: &BaConfig) -> Option<Self> {
        if !config.self_calibrate {
            return None;
        }
        Some(Self {
            min_rotation: config.self_calibration_min_rotation_deg.to_radians(),
            min_correction_px: config.self_calibration_min_correction_px,
            loss: RobustLoss::Huber(config.huber),
            prior_k1: camera.radial_k1()?,
            since: EVERY - 1,
        })
    }

    /// The camera with the k1 that the adjusted window `problem` supports, departing from
    /// the calibration's; `None` to keep `camera` as it is (no turn in the window, a model
    /// without a self-calibrated k1, or an adjustment that failed).
    /// `workspace` lends the adjustment's buffers (the window's own, kept between keyframes).
    pub fn update(
        &mut self,
        camera: &Camera,
        problem: &BundleProblem,
        workspace: &mut BaWorkspace,
    ) -> Option<Camera> {
        let prior_k1 = self.prior_k1;
        let k1 = camera.radial_k1()?;
        if rotation_span(problem) < self.min_rotation {
            return None;
        }
        self.since += 1;
        if self.since < EVERY {
            return None;
        }
        self.since = 0;
        let (h, b, variance) = self.normal_equation(camera, problem, workspace)?;
        let prior = 1.0 / (PRIOR_SIGMA * PRIOR_SIGMA);
        let estimate = k1 + (b + prior * (prior_k1 - k1)) / (h + prior);
        let moved = camera.corner_pixels_per_k1() * (estimate - prior_k1).abs();
        // The estimate's standard deviation: the residuals' variance over the information.
        let sigma = (variance / (h + prior * variance)).sqrt();
        let significant = (estimate - prior_k1).abs() > SIGNIFICANCE * sigma;
        let k1 = if moved > self.min_correction_px && significant {
            estimate
        } else {
            prior_k1
        };
        camera.with_radial_k1(k1)
    }

    /// `(H_eff, b, s²)` of k1 in the adjusted window (see the module's comment), Huber-weighted
    /// as the adjustment weighs each residual; s² is the weighted residuals' variance per
    /// coordinate.
    fn normal_equation(
        &self,
        camera: &Camera,
        problem: &BundleProblem,
        workspace: &mut BaWorkspace,
    ) -> Option<(f64, f64, f64)> {
        let k = camera.intrinsics();
        let mut moved = problem.clone();
        moved.prior = None;
        let mut weights = Vec::with_capacity(problem.observations.len());
        let mut residuals = Vec::with_capacity(problem.observations.len());
        for o in moved.observations.iter_mut() {
            let x = problem.cameras[o.camera].transform_point(&problem.points[o.point]);
            let projected = (x.z > 0.0).then(|| camera.project(&x)).flatten();
            let Some(q) = projected else {
                weights.push(0.0);
                residuals.push([0.0, 0.0]);
                continue;
            };
            let r = [o.pixel.x - q.x, o.pixel.y - q.y];
            weights.push(self.loss.evaluate(r[0] * r[0] + r[1] * r[1]).1);
            residuals.push(r);
            // ∂π/∂k1 = f · (x, y) r² on the normalised coordinates.
            let (u, v) = (x.x / x.z, x.y / x.z);
            let r2 = u * u + v * v;
            o.pixel = Point2::new(q.x + k.fx * u * r2 * EPSILON, q.y + k.fy * v * r2 * EPSILON);
        }
        let options = BaOptions {
            loss: RobustLoss::Squared,
            max_iterations: ITERATIONS,
            outlier_threshold: f64::INFINITY,
            ..BaOptions::default()
        };
        bundle_adjust_in(&mut moved, camera, &options, workspace).ok()?;
        let (mut h, mut b, mut squares, mut total) = (0.0, 0.0, 0.0, 0.0);
        for ((o, w), r) in moved.observations.iter().zip(&weights).zip(&residuals) {
            if *w == 0.0 {
                continue;
            }
            let x = moved.cameras[o.camera].transform_point(&moved.points[o.point]);
            let Some(q) = (x.z > 0.0).then(|| camera.project(&x)).flatten() else {
                continue;
            };
            let left = [(o.pixel.x - q.x) / EPSILON, (o.pixel.y - q.y) / EPSILON];
            h += w * (left[0] * left[0] + left[1] * left[1]);
            b += w * (left[0] * r[0] + left[1] * r[1]);
            squares += w * (r[0] * r[0] + r[1] * r[1]);
            total += 2.0 * w;
        }
        let variance = squares / total;
        (h.is_finite() && b.is_finite() && variance.is_finite()).then_some((h, b, variance))
    }
}

#[cfg(test)]
mod tests {
    use monocle_camera::{Distortion, Intrinsics};
    use monocle_geometry::CameraFromWorld;
    use monocle_optim::Observation;
    use nalgebra::{Point3, Rotation3, Vector3};

    use super::*;

    impl SelfCalibration {
        /// [`SelfCalibration::update`] with buffers of its own.
        fn update_alone(&mut self, camera: &Camera, problem: &BundleProblem) -> Option<Camera> {
            self.update(camera, problem, &mut BaWorkspace::default())
        }
    }

    fn camera(k1: f64) -> Camera {
        let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0).unwrap();
        Camera::pinhole(640, 480, k)
            .unwrap()
            .with_radial_k1(k1)
            .unwrap()
    }

    fn settings() -> SelfCalibration {
        SelfCalibration {
            min_rotation: 15f64.to_radians(),
            min_correction_px: 2.0,
            loss: RobustLoss::Huber(3.0),
            prior_k1: 0.0,
            since: EVERY - 1,
        }
    }

    /// Nine views turning by `turn_deg` in all while moving forward, of points around them,
    /// seen through `lens`; the first two views fixed.
    fn window(lens: &Camera, turn_deg: f64) -> BundleProblem {
        let cameras: Vec<CameraFromWorld> = (0..9)
            .map(|i| {
                let yaw = (turn_deg * i as f64 / 8.0).to_radians();
                let r = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw);
                let centre = Vector3::new(0.0, 0.0, 0.3 * i as f64);
                CameraFromWorld::from_parts(r.inverse(), -(r.inverse() * centre))
            })
            .collect();
        let mut points = Vec::new();
        for i in 0..400 {
            let a = (i as f64 * 0.61803).fract() * 2.4 - 0.4;
            let h = (i as f64 * 0.41421).fract() * 4.0 - 2.0;
            let d = 6.0 + (i as f64 * 0.7320).fract() * 14.0;
            points.push(Point3::new(d * a.sin(), h, d * a.cos()));
        }
        let mut observations = Vec::new();
        for (c, cam) in cameras.iter().enumerate() {
            for (p, x) in points.iter().enumerate() {
                let xc = cam.transform_point(x);
                if xc.z <= 0.5 {
                    continue;
                }
                if let Some(px) = lens.project(&xc).filter(|q| lens.contains(q)) {
                    observations.push(Observation {
                        camera: c,
                        point: p,
                        pixel: px,
                    });
                }
            }
        }
        let fixed_cameras = (0..cameras.len()).map(|c| c < 2).collect();
        BundleProblem {
            cameras,
            points,
            observations,
            fixed_cameras,
            fixed_points: vec![],
            prior: None,
        }
    }

    /// `window` with only every `keep`-th point and its pixels moved by a fixed pattern of up
    /// to `noise` pixels.
    fn sparse_noisy(problem: &BundleProblem, keep: usize, noise: f64) -> BundleProblem {
        let mut p = problem.clone();
        p.observations.retain(|o| o.point % keep == 0);
        for (i, o) in p.observations.iter_mut().enumerate() {
            let (a, b) = ((i as f64 * 0.754877).fract(), (i as f64 * 0.569840).fract());
            o.pixel.x += noise * (2.0 * a - 1.0);
            o.pixel.y += noise * (2.0 * b - 1.0);
        }
        p
    }

    #[test]
    fn an_estimate_the_window_cannot_support_leaves_the_calibration() {
        let problem = window(&camera(0.02), 40.0);
        // Every point, a little noise: the k1 of the lens.
        let got = settings()
            .update_alone(&camera(0.0), &sparse_noisy(&problem, 1, 0.5))
            .unwrap();
        assert!((k1_of(&got) - 0.02).abs() < 3e-3, "{}", k1_of(&got));
        // Five points under 8 px of noise: the step says 0.013 (3.4 px at the corner), but
        // within a standard deviation of 0.05; the calibration stands.
        let got = settings()
            .update_alone(&camera(0.0), &sparse_noisy(&problem, 80, 8.0))
            .unwrap();
        assert_eq!(got, camera(0.0));
    }

    fn k1_of(camera: &Camera) -> f64 {
        camera.radial_k1().unwrap()
    }

    #[test]
    fn a_turning_window_gives_the_lens_k1() {
        let lens = camera(0.02);
        let problem = window(&lens, 40.0);
        let got = settings().update_alone(&camera(0.0), &problem).unwrap();
        assert!((k1_of(&got) - 0.02).abs() < 1e-3, "{}", k1_of(&got));
        // The lens's k1 is kept as it is (the data agree with it).
        let mut at_lens = SelfCalibration {
            prior_k1: 0.02,
            ..settings()
        };
        let kept = at_lens.update_alone(&lens, &problem).unwrap();
        assert!((k1_of(&kept) - 0.02).abs() < 1e-3, "{}", k1_of(&kept));
    }

    #[test]
    fn no_turn_no_estimate_and_small_corrections_keep_the_calibration() {
        let lens = camera(0.02);
        assert!(settings()
            .update_alone(&camera(0.0), &window(&lens, 5.0))
            .is_none());
        // 0.0005 moves the corner by 0.5 px: below the 2 px, the calibration stands.
        let slight = window(&camera(0.0005), 40.0);
        let got = settings().update_alone(&camera(0.0), &slight).unwrap();
        assert_eq!(got, camera(0.0));
        // Every fourth turning window only.
        let mut s = settings();
        assert!(s.update_alone(&camera(0.0), &window(&lens, 40.0)).is_some());
        for _ in 1..EVERY {
            assert!(s.update_alone(&camera(0.0), &window(&lens, 40.0)).is_none());
        }
        assert!(s.update_alone(&camera(0.0), &window(&lens, 40.0)).is_some());
    }

    #[test]
    fn models_without_a_radial_k1_are_left_alone() {
        let k = Intrinsics::new(300.0, 300.0, 320.0, 240.0).unwrap();
        let fisheye = Camera::new(
            640,
            480,
            k,
            Distortion::KannalaBrandt {
                k1: 0.01,
                k2: 0.0,
                k3: 0.0,
                k4: 0.0,
            },
        )
        .unwrap();
        assert!(settings()
            .update_alone(&fisheye, &window(&camera(0.0), 40.0))
            .is_none());
    }
}
