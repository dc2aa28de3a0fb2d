//! Property tests on random scenes: exact recovery without noise, bounded error with 1 px
//! noise, recovery with 50 % outliers, determinism, and errors on degenerate input.

use monocle_camera::{Intrinsics, Pinhole};
use monocle_geometry::estimators::{estimate_relative_pose, solve_pnp_ransac};
use monocle_geometry::lie::so3_exp;
use monocle_geometry::pnp::{dlt, p3p};
use monocle_geometry::ransac::RansacParams;
use monocle_geometry::refine::{refine_pose, RefineParams};
use monocle_geometry::triangulate::{refine_point, triangulate_linear, triangulate_midpoint};
use monocle_geometry::two_view::{
    decompose_essential, essential_8pt, essential_from_fundamental, fundamental_8pt,
    select_by_cheirality,
};
use monocle_geometry::{CameraFromCamera, CameraFromWorld, GeometryError};
use nalgebra::{Matrix3, Point2, Point3, Vector3};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const F: f64 = 500.0;
const K: Pinhole = Pinhole::new(Intrinsics {
    fx: F,
    fy: F,
    cx: 320.0,
    cy: 240.0,
});

fn kmat() -> Matrix3<f64> {
    Matrix3::new(F, 0.0, 320.0, 0.0, F, 240.0, 0.0, 0.0, 1.0)
}

fn random_rotation(rng: &mut ChaCha8Rng, max_angle: f64) -> nalgebra::Rotation3<f64> {
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    )
    .normalize();
    so3_exp(&(axis * rng.random_range(0.0..max_angle)))
}

/// A random `second_from_first` with a baseline of 0.3–2 and points in front of both cameras.
struct TwoView {
    pose: CameraFromCamera,
    points: Vec<Point3<f64>>,
}

fn two_view(rng: &mut ChaCha8Rng, n: usize) -> TwoView {
    let r = random_rotation(rng, 0.4);
    let dir = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-0.5..0.5),
        rng.random_range(-1.0..1.0),
    )
    .normalize();
    let pose = CameraFromCamera::from_parts(r, dir * rng.random_range(0.3..2.0));
    let mut points = Vec::with_capacity(n);
    while points.len() < n {
        let p = Point3::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-4.0..4.0),
            rng.random_range(4.0..20.0),
        );
        if pose.transform_point(&p).z > 1.0 {
            points.push(p);
        }
    }
    TwoView { pose, points }
}

/// The same scene with the baseline scaled to `b`, so that the translation direction is
/// observable through pixel noise; points that fall behind the second camera are dropped.
fn with_baseline(mut s: TwoView, b: f64) -> TwoView {
    s.pose = CameraFromCamera::from_parts(*s.pose.rotation(), s.pose.translation().normalize() * b);
    s.points.retain(|p| s.pose.transform_point(p).z > 1.0);
    s
}

fn bearing(p: &Point3<f64>) -> Vector3<f64> {
    p.coords.normalize()
}

/// The pixel of `p` with Gaussian noise, and its bearing.
fn noisy_bearing(rng: &mut ChaCha8Rng, p: &Point3<f64>, sigma: f64) -> Vector3<f64> {
    let g = |rng: &mut ChaCha8Rng| -> f64 {
        let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    Vector3::new(
        p.x / p.z + sigma * g(rng) / F,
        p.y / p.z + sigma * g(rng) / F,
        1.0,
    )
    .normalize()
}

fn angle_between(a: &nalgebra::Rotation3<f64>, b: &nalgebra::Rotation3<f64>) -> f64 {
    monocle_geometry::lie::so3_log(&(a.inverse() * b)).norm()
}

fn rotation_error(a: &CameraFromCamera, b: &CameraFromCamera) -> f64 {
    angle_between(a.rotation(), b.rotation())
}

fn direction_error(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    monocle_geometry::triangulate::bearing_angle(a, b)
}

fn random_world(rng: &mut ChaCha8Rng, n: usize) -> (CameraFromWorld, Vec<Point3<f64>>) {
    let pose = CameraFromWorld::from_parts(
        random_rotation(rng, 3.0),
        Vector3::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
        ),
    );
    let inv = pose.inverse();
    let points = (0..n)
        .map(|_| {
            inv.transform_point(&Point3::new(
                rng.random_range(-4.0..4.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(3.0..15.0),
            ))
        })
        .collect();
    (pose, points)
}

fn pose_error(a: &CameraFromWorld, b: &CameraFromWorld) -> (f64, f64) {
    (
        angle_between(a.rotation(), b.rotation()),
        (a.centre() - b.centre()).norm(),
    )
}

/// The scene, both bearing sets and the RANSAC settings.
type Scene = (TwoView, Vec<Vector3<f64>>, Vec<Vector3<f64>>, RansacParams);

/// 200 correspondences with 0.5 px noise, the first 100 replaced by uniform outliers, over a
/// 1.5 m baseline; and the RANSAC settings the tests use.
/// `None` in the rare scene where fewer than 200 points stay in front of the second camera.
fn half_outlier_scene(seed: u64) -> Option<Scene> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let s = with_baseline(two_view(&mut rng, 240), 1.5);
    if s.points.len() < 200 {
        return None;
    }
    let s = TwoView {
        pose: s.pose,
        points: s.points[..200].to_vec(),
    };
    let mut f1: Vec<_> = s
        .points
        .iter()
        .map(|p| noisy_bearing(&mut rng, p, 0.5))
        .collect();
    let mut f2: Vec<_> = s
        .points
        .iter()
        .map(|p| noisy_bearing(&mut rng, &s.pose.transform_point(p), 0.5))
        .collect();
    for i in 0..100 {
        f1[i] = Vector3::new(
            rng.random_range(-0.6..0.6),
            rng.random_range(-0.5..0.5),
            1.0,
        )
        .normalize();
        f2[i] = Vector3::new(
            rng.random_range(-0.6..0.6),
            rng.random_range(-0.5..0.5),
            1.0,
        )
        .normalize();
    }
    Some((
        s,
        f1,
        f2,
        RansacParams {
            threshold: 2.0,
            max_iterations: 5000,
            ..Default::default()
        },
    ))
}

/// The translation-direction errors of the estimate and of the outlier-free optimum.
fn direction_errors(seed: u64) -> (f64, f64) {
    let (s, f1, f2, params) = half_outlier_scene(seed).expect("a full scene");
    let a = estimate_relative_pose(
        &f1,
        &f2,
        F,
        &params,
        &mut ChaCha8Rng::seed_from_u64(seed ^ 1),
    )
    .unwrap();
    let mle =
        monocle_geometry::two_view::refine_relative_pose(&s.pose, &f1[100..], &f2[100..], 30, None);
    (
        direction_error(a.second_from_first.translation(), s.pose.translation()),
        direction_error(mle.translation(), s.pose.translation()),
    )
}

/// 64 cases from a fixed seed, so that a plain `cargo test` is reproducible; soaks set
/// `PROPTEST_CASES` and `PROPTEST_RNG_SEED` (see `just soak`).
fn config() -> ProptestConfig {
    let mut c = ProptestConfig::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = 64;
    }
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        c.rng_seed = proptest::test_runner::RngSeed::Fixed(0x6d6f_6e6f);
    }
    c
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn eight_point_essential_recovers_the_pose_exactly(seed in any::<u64>(), n in 8usize..60) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let s = two_view(&mut rng, n);
        let f1: Vec<_> = s.points.iter().map(bearing).collect();
        let f2: Vec<_> = s.points.iter().map(|p| bearing(&s.pose.transform_point(p))).collect();
        let e = essential_8pt(&f1, &f2).unwrap();
        let (pose, front) = select_by_cheirality(&decompose_essential(&e).unwrap(), &f1, &f2, |_| true);
        prop_assert_eq!(front, n);
        prop_assert!(rotation_error(&pose, &s.pose) < 1e-9, "rotation error {}", rotation_error(&pose, &s.pose));
        prop_assert!(direction_error(pose.translation(), s.pose.translation()) < 1e-9);
    }

    #[test]
    fn five_point_has_the_true_essential_matrix_among_its_solutions(seed in any::<u64>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let s = two_view(&mut rng, 5);
        let f1: Vec<_> = s.points.iter().map(bearing).collect();
        let f2: Vec<_> = s.points.iter().map(|p| bearing(&s.pose.transform_point(p))).collect();
        let sols = monocle_geometry::five_point::essential_5pt(&f1, &f2).unwrap();
        prop_assert!(!sols.is_empty() && sols.len() <= 10, "{} solutions", sols.len());
        let truth = monocle_geometry::two_view::essential_from_pose(&s.pose);
        let truth = truth / truth.norm();
        let err = sols.iter().map(|e| (e - truth).norm().min((e + truth).norm())).fold(f64::INFINITY, f64::min);
        prop_assert!(err < 1e-9, "best E error {err}");
        let e = sols.iter().min_by(|a, b| (*a - truth).norm().min((*a + truth).norm()).total_cmp(&(*b - truth).norm().min((*b + truth).norm()))).unwrap();
        let (pose, _) = select_by_cheirality(&decompose_essential(e).unwrap(), &f1, &f2, |_| true);
        prop_assert!(rotation_error(&pose, &s.pose) < 1e-9);
        prop_assert!(direction_error(pose.translation(), s.pose.translation()) < 1e-9);
    }

    #[test]
    fn normalized_eight_point_fundamental_recovers_the_pose_exactly(seed in any::<u64>(), n in 8usize..60) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let s = two_view(&mut rng, n);
        let px = |p: &Point3<f64>| Point2::new(F * p.x / p.z + 320.0, F * p.y / p.z + 240.0);
        let x1: Vec<_> = s.points.iter().map(px).collect();
        let x2: Vec<_> = s.points.iter().map(|p| px(&s.pose.transform_point(p))).collect();
        let f = fundamental_8pt(&x1, &x2).unwrap();
        for (a, b) in x1.iter().zip(&x2) {
            prop_assert!(monocle_geometry::two_view::sampson_error(&f, a, b) < 1e-10);
        }
        let e = essential_from_fundamental(&f, &kmat(), &kmat());
        let f1: Vec<_> = s.points.iter().map(bearing).collect();
        let f2: Vec<_> = s.points.iter().map(|p| bearing(&s.pose.transform_point(p))).collect();
        let (pose, _) = select_by_cheirality(&decompose_essential(&e).unwrap(), &f1, &f2, |_| true);
        // Through pixels and K the linear system is worse conditioned than on bearings
        // (σ₈/σ₁ down to ~1e-9 on random scenes): exact to 1e-7.
        prop_assert!(rotation_error(&pose, &s.pose) < 1e-7, "rotation {}", rotation_error(&pose, &s.pose));
        prop_assert!(direction_error(pose.translation(), s.pose.translation()) < 1e-7, "direction {}", direction_error(pose.translation(), s.pose.translation()));
    }

    #[test]
    fn p3p_has_the_true_pose_among_its_solutions(seed in any::<u64>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (pose, pts) = random_world(&mut rng, 3);
        let b: [Vector3<f64>; 3] = std::array::from_fn(|i| bearing(&pose.transform_point(&pts[i])));
        let p: [Point3<f64>; 3] = [pts[0], pts[1], pts[2]];
        // Near the "danger cylinder" P3P is ill-conditioned for any solver: keep scenes whose
        // distance equations have a condition number below 1e5.
        let s: [f64; 3] = std::array::from_fn(|i| pose.transform_point(&pts[i]).coords.norm());
        let (ca, cb, cg) = (b[1].dot(&b[2]), b[0].dot(&b[2]), b[0].dot(&b[1]));
        let jac = Matrix3::new(
            0.0, 2.0 * s[1] - 2.0 * s[2] * ca, 2.0 * s[2] - 2.0 * s[1] * ca,
            2.0 * s[0] - 2.0 * s[2] * cb, 0.0, 2.0 * s[2] - 2.0 * s[0] * cb,
            2.0 * s[0] - 2.0 * s[1] * cg, 2.0 * s[1] - 2.0 * s[0] * cg, 0.0,
        );
        let sv = jac.singular_values();
        prop_assume!(sv.min() > 1e-5 * sv.max());
        let sols = p3p(&b, &p).unwrap();
        prop_assert!(!sols.is_empty() && sols.len() <= 4);
        let best = sols.iter().map(|s| pose_error(s, &pose)).fold((f64::INFINITY, f64::INFINITY), |a, e| if e.0 + e.1 < a.0 + a.1 { e } else { a });
        prop_assert!(best.0 < 1e-9 && best.1 < 1e-9 * (1.0 + pose.centre().coords.norm()), "error {:?}", best);
    }

    #[test]
    fn dlt_recovers_the_pose_exactly(seed in any::<u64>(), n in 6usize..50) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (pose, pts) = random_world(&mut rng, n);
        let b: Vec<_> = pts.iter().map(|x| bearing(&pose.transform_point(x))).collect();
        let est = dlt(&b, &pts).unwrap();
        let (r, t) = pose_error(&est, &pose);
        prop_assert!(r < 1e-9 && t < 1e-8, "rotation {r}, centre {t}");
    }

    #[test]
    fn triangulation_is_exact_without_noise(seed in any::<u64>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let s = two_view(&mut rng, 5);
        let c1 = CameraFromWorld::identity();
        let c2: CameraFromWorld = s.pose.cast();
        for p in &s.points {
            // Near the epipole the rays are almost parallel and no method is exact.
            if monocle_geometry::triangulate::parallax_angle(&c1.centre(), &c2.centre(), p) < 0.5f64.to_radians() {
                continue;
            }
            let (f1, f2) = (bearing(p), bearing(&s.pose.transform_point(p)));
            let lin = triangulate_linear(&[c1, c2], &[f1, f2]).unwrap();
            let mid = triangulate_midpoint(&c1, &f1, &c2, &f2).unwrap();
            prop_assert!((lin - p).norm() < 1e-9 * p.coords.norm());
            prop_assert!((mid - p).norm() < 1e-9 * p.coords.norm());
        }
    }

    #[test]
    fn refinement_converges_to_the_truth(seed in any::<u64>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (pose, pts) = random_world(&mut rng, 40);
        let px: Vec<_> = pts.iter().map(|x| {
            let p = pose.transform_point(x);
            Point2::new(F * p.x / p.z + 320.0, F * p.y / p.z + 240.0)
        }).collect();
        let start = CameraFromWorld::from_parts(so3_exp(&Vector3::new(0.02, -0.01, 0.015)) * pose.rotation(), pose.translation() + Vector3::new(0.1, -0.05, 0.1));
        let r = refine_pose(&K, &pts, &px, &start, &RefineParams { huber: Some(1.0), max_iterations: 30 }).unwrap();
        let (er, et) = pose_error(&r.pose, &pose);
        prop_assert!(er < 1e-9 && et < 1e-8, "rotation {er}, centre {et}");
        prop_assert!(r.final_cost < 1e-12);
    }

    #[test]
    fn one_pixel_noise_gives_bounded_errors(seed in any::<u64>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let s = with_baseline(two_view(&mut rng, 100), 1.5);
        let f1: Vec<_> = s.points.iter().map(|p| noisy_bearing(&mut rng, p, 1.0)).collect();
        let f2: Vec<_> = s.points.iter().map(|p| noisy_bearing(&mut rng, &s.pose.transform_point(p), 1.0)).collect();
        let e = essential_8pt(&f1, &f2).unwrap();
        let (pose, _) = select_by_cheirality(&decompose_essential(&e).unwrap(), &f1, &f2, |_| true);
        // The linear 8-point is not the maximum-likelihood estimate: 0.03 rad covers its tail.
        prop_assert!(rotation_error(&pose, &s.pose) < 0.03, "rotation {}", rotation_error(&pose, &s.pose));
        prop_assert!(direction_error(pose.translation(), s.pose.translation()) < 0.15, "direction {}", direction_error(pose.translation(), s.pose.translation()));

        let (wp, pts) = random_world(&mut rng, 100);
        let b: Vec<_> = pts.iter().map(|x| noisy_bearing(&mut rng, &wp.transform_point(x), 1.0)).collect();
        let est = solve_pnp_ransac(&b, &pts, F, &RansacParams { threshold: 4.0, ..Default::default() }, &mut rng).unwrap();
        let (er, et) = pose_error(&est.camera_from_world, &wp);
        prop_assert!(er < 0.01 && et < 0.1, "pnp rotation {er}, centre {et}");

        // Triangulated points err by about the depth uncertainty z² σ / (f b) of the stereo pair.
        let c2: CameraFromWorld = s.pose.cast();
        let mut rel = Vec::new();
        for (i, p) in s.points.iter().enumerate() {
            if let Ok(x) = triangulate_linear(&[CameraFromWorld::identity(), c2], &[f1[i], f2[i]]) {
                let x = refine_point(&[CameraFromWorld::identity(), c2], &[f1[i], f2[i]], &x, 5);
                // Angular noise √2 σ / f over the parallax, at the point's distance.
                let parallax = monocle_geometry::triangulate::parallax_angle(&Point3::origin(), &c2.centre(), p);
                let expected = p.coords.norm() * std::f64::consts::SQRT_2 / F / parallax;
                rel.push((x - p).norm() / expected);
            }
        }
        rel.sort_by(f64::total_cmp);
        prop_assert!(rel[rel.len() / 2] < 2.0, "median error / (z² σ / f b) = {}", rel[rel.len() / 2]);
    }

    #[test]
    fn ransac_recovers_the_model_with_half_outliers(seed in any::<u64>()) {
        let scene = half_outlier_scene(seed);
        prop_assume!(scene.is_some());
        let Some((s, f1, f2, params)) = scene else { unreachable!() };
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 2);
        let a = estimate_relative_pose(&f1, &f2, F, &params, &mut ChaCha8Rng::seed_from_u64(seed ^ 1)).unwrap();
        let b = estimate_relative_pose(&f1, &f2, F, &params, &mut ChaCha8Rng::seed_from_u64(seed ^ 1)).unwrap();
        prop_assert_eq!(a.second_from_first, b.second_from_first);
        prop_assert_eq!(&a.inliers, &b.inliers);
        // Close to the outlier-free optimum on the same noisy inliers. A random outlier or two
        // that lands inside the 2 px band and in front of both cameras is indistinguishable
        // from an inlier and biases the estimate: up to ~10 mrad in rotation and ~25 mrad in the translation direction
        // over 1000 scenes.
        let mle = monocle_geometry::two_view::refine_relative_pose(&s.pose, &f1[100..], &f2[100..], 30, None);
        let (er, em) = (rotation_error(&a.second_from_first, &s.pose), rotation_error(&mle, &s.pose));
        prop_assert!(er <= 2.0 * em + 1e-2, "rotation {er} vs outlier-free optimum {em}");
        let (dr, dm) = (direction_error(a.second_from_first.translation(), s.pose.translation()), direction_error(mle.translation(), s.pose.translation()));
        prop_assert!(dr <= 2.0 * dm + 3e-2, "direction {dr} vs outlier-free optimum {dm}");
        // Low-parallax points near the epipole may triangulate behind a camera through the noise.
        prop_assert!(a.num_inliers >= 80, "{} inliers", a.num_inliers);

        let (wp, pts) = random_world(&mut rng, 200);
        let mut bs: Vec<_> = pts.iter().map(|x| noisy_bearing(&mut rng, &wp.transform_point(x), 0.5)).collect();
        for b in bs.iter_mut().take(100) {
            *b = Vector3::new(rng.random_range(-0.6..0.6), rng.random_range(-0.5..0.5), 1.0).normalize();
        }
        let x = solve_pnp_ransac(&bs, &pts, F, &params, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        let y = solve_pnp_ransac(&bs, &pts, F, &params, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        prop_assert_eq!(x.camera_from_world, y.camera_from_world);
        let (er, et) = pose_error(&x.camera_from_world, &wp);
        prop_assert!(er < 0.005 && et < 0.05, "pnp rotation {er}, centre {et}");
    }
}

#[test]
fn degenerate_input_is_an_error() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let s = two_view(&mut rng, 20);
    let f1: Vec<_> = s.points.iter().map(bearing).collect();
    // Zero baseline: pure rotation.
    let rot = CameraFromCamera::from_parts(*s.pose.rotation(), Vector3::zeros());
    let f2: Vec<_> = s
        .points
        .iter()
        .map(|p| bearing(&rot.transform_point(p)))
        .collect();
    assert!(matches!(
        essential_8pt(&f1, &f2),
        Err(GeometryError::Degenerate(_))
    ));
    // Too few points.
    assert!(matches!(
        essential_8pt(&f1[..7], &f2[..7]),
        Err(GeometryError::NotEnoughPoints { .. })
    ));
    assert!(matches!(
        essential_8pt(&f1[..8], &f2[..9]),
        Err(GeometryError::LengthMismatch { .. })
    ));
    // NaN.
    let mut bad = f1.clone();
    bad[3].x = f64::NAN;
    assert!(matches!(
        essential_8pt(&bad, &f2),
        Err(GeometryError::NonFinite(_))
    ));
    // Collinear P3P.
    let line = [
        Point3::new(0.0, 0.0, 5.0),
        Point3::new(1.0, 0.0, 5.0),
        Point3::new(2.0, 0.0, 5.0),
    ];
    let b: [Vector3<f64>; 3] = std::array::from_fn(|i| bearing(&line[i]));
    assert!(matches!(p3p(&b, &line), Err(GeometryError::Degenerate(_))));
    // Coplanar DLT.
    let plane: Vec<Point3<f64>> = (0..10)
        .map(|i| Point3::new((i % 4) as f64, (i / 4) as f64, 6.0))
        .collect();
    let bp: Vec<_> = plane.iter().map(bearing).collect();
    assert!(matches!(
        dlt(&bp, &plane),
        Err(GeometryError::Degenerate(_))
    ));
    // Parallel rays.
    let c1 = CameraFromWorld::identity();
    let c2 = CameraFromWorld::from_parts(
        nalgebra::Rotation3::identity(),
        Vector3::new(-1.0, 0.0, 0.0),
    );
    let f = Vector3::new(0.0, 0.0, 1.0);
    assert!(triangulate_midpoint(&c1, &f, &c2, &f).is_err());
    assert!(triangulate_linear(&[c1, c2], &[f, f]).is_err());
    // Rays that meet only behind the cameras.
    let x = Point3::new(0.5, 0.0, 5.0);
    assert!(triangulate_midpoint(
        &c1,
        &-bearing(&x),
        &c2,
        &-c2.transform_point(&x).coords.normalize()
    )
    .is_err());
    // RANSAC on too few points, and pure rotation through RANSAC.
    let params = RansacParams::default();
    assert!(estimate_relative_pose(&f1[..5], &f2[..5], F, &params, &mut rng).is_err());
    assert!(estimate_relative_pose(&f1, &f2, F, &params, &mut rng).is_err());
}

/// A scene where RANSAC used to settle in a wrong basin under near-forward motion (translation
/// direction 3° off where the outlier-free optimum is 0.3° off), before local optimisation
/// refined near-best candidates nonlinearly.
#[test]
fn regression_wrong_basin_with_half_outliers() {
    let seed = 11554545625774997578u64;
    let (dr, dm) = direction_errors(seed);
    assert!(
        dr <= 2.0 * dm + 3e-2,
        "direction {dr} vs outlier-free optimum {dm}"
    );
}

/// Known limitation, reproducible: in about 1 of 420 random scenes with 50 % uniform outliers
/// (a 1000-case soak), essential-matrix RANSAC still ends in a neighbouring basin whose MSAC
/// cost is 3 % above the optimum's (457 vs 444 here), with the translation direction 1.9° off.
/// `cargo test -p monocle-geometry --test props -- --ignored` runs it.
#[test]
#[ignore = "known RANSAC limitation, see the comment"]
fn known_limitation_neighbouring_basin() {
    let seed = 7289262485313882439u64;
    let (dr, dm) = direction_errors(seed);
    assert!(
        dr <= 2.0 * dm + 3e-2,
        "direction {dr} vs outlier-free optimum {dm}"
    );
}
