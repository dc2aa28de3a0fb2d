use approx::assert_relative_eq;
use nalgebra::{Point2, Point3, Vector3};
use proptest::prelude::*;

use super::*;

fn k(fx: f64, fy: f64, cx: f64, cy: f64) -> Intrinsics {
    Intrinsics::new(fx, fy, cx, cy).unwrap()
}

/// One realistic camera per model, and the largest off-axis angle the test draws for it.
fn cameras() -> Vec<(Camera, f64)> {
    vec![
        (
            Camera::new(640, 480, k(400.0, 410.0, 320.0, 240.0), Distortion::None).unwrap(),
            1.2,
        ),
        (
            Camera::new(
                752,
                480,
                k(458.654, 457.296, 367.215, 248.375),
                // EuRoC cam0.
                Distortion::RadialTangential {
                    k1: -0.28340811,
                    k2: 0.07395907,
                    p1: 0.00019359,
                    p2: 1.76187114e-05,
                    k3: 0.0,
                },
            )
            .unwrap(),
            1.0,
        ),
        (
            Camera::new(
                848,
                800,
                k(284.547, 285.531, 420.948, 393.486),
                // RealSense T265 fisheye (seed s002).
                Distortion::KannalaBrandt {
                    k1: -0.0015544580528512597,
                    k2: 0.03598850965499878,
                    k3: -0.03366529941558838,
                    k4: 0.008530246179550886,
                },
            )
            .unwrap(),
            1.5,
        ),
        (
            Camera::new(
                752,
                480,
                k(420.506712, 420.610940, 355.208298, 250.336787),
                // VAMR exercise 1.
                Distortion::VamrRadial {
                    k1: -1.6774e-06,
                    k2: 2.5847e-12,
                },
            )
            .unwrap(),
            0.9,
        ),
    ]
}

fn direction(theta: f64, phi: f64) -> Vector3<f64> {
    Vector3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn unproject_inverts_project(t in 0.0..1.0f64, phi in 0.0..std::f64::consts::TAU, depth in 0.2..80.0f64) {
        for (cam, theta_max) in cameras() {
            let d = direction(t * theta_max, phi);
            let p = Point3::from(d * depth);
            let px = cam.project(&p).expect("inside the field of view");
            let b = cam.unproject(&px).expect("unprojects");
            prop_assert!((b.into_inner() - d).norm() < 1e-9, "{} at θ {}: bearing error {}", cam.describe(), t * theta_max, (b.into_inner() - d).norm());
        }
    }

    #[test]
    fn jacobian_matches_finite_differences(t in 0.0..1.0f64, phi in 0.0..std::f64::consts::TAU, depth in 0.5..40.0f64) {
        for (cam, theta_max) in cameras() {
            let p = Point3::from(direction(t * theta_max * 0.98, phi) * depth);
            let (_, j) = cam.project_with_jacobian(&p).unwrap();
            let h = 1e-6 * depth;
            for axis in 0..3 {
                let mut a = p;
                let mut b = p;
                a[axis] += h;
                b[axis] -= h;
                let fd = (cam.project(&a).unwrap() - cam.project(&b).unwrap()) / (2.0 * h);
                let col = j.column(axis);
                let err = (fd - col).norm();
                prop_assert!(err <= 1e-5 * (1.0 + col.norm()), "{} axis {}: analytic {:?} vs numeric {:?}", cam.describe(), axis, col, fd);
            }
        }
    }

    #[test]
    fn undistort_point_converges(u in 0.0..1.0f64, v in 0.0..1.0f64) {
        for (cam, _) in cameras() {
            let px = Point2::new(u * (cam.width() - 1) as f64, v * (cam.height() - 1) as f64);
            let Some(b) = cam.unproject(&px) else { continue };
            let back = cam.project(&Point3::from(b.into_inner())).unwrap();
            prop_assert!((back - px).norm() < 1e-9, "{}: {} px", cam.describe(), (back - px).norm());
        }
    }
}

#[test]
fn points_behind_a_perspective_camera_do_not_project() {
    for (cam, _) in cameras() {
        if matches!(cam.distortion(), Distortion::KannalaBrandt { .. }) {
            continue;
        }
        assert!(cam.project(&Point3::new(0.1, 0.2, -1.0)).is_none());
        assert!(cam.project(&Point3::new(f64::NAN, 0.2, 1.0)).is_none());
    }
}

#[test]
fn invalid_parameters_are_rejected() {
    assert!(Intrinsics::new(f64::NAN, 1.0, 0.0, 0.0).is_err());
    assert!(Intrinsics::new(-1.0, 1.0, 0.0, 0.0).is_err());
    let kk = k(400.0, 400.0, 320.0, 240.0);
    assert!(Camera::new(0, 480, kk, Distortion::None).is_err());
    assert!(Camera::new(
        640,
        480,
        kk,
        Distortion::VamrRadial {
            k1: f64::INFINITY,
            k2: 0.0
        }
    )
    .is_err());
}

#[test]
fn undistortion_map_inverts_distortion_and_masks_the_border() {
    let (cam, _) = cameras().remove(1);
    // A wider pinhole than the lens (0.6 × the focal length), so the target sees past the
    // sensor's edge in the corners.
    let kk = cam.intrinsics();
    let target = Camera::pinhole(
        cam.width(),
        cam.height(),
        k(0.6 * kk.fx, 0.6 * kk.fy, kk.cx, kk.cy),
    )
    .unwrap();
    let map = UndistortMap::new(&cam, &target);
    // A source image whose intensity encodes the pixel position along x.
    let src = image::GrayImage::from_fn(cam.width(), cam.height(), |x, _| {
        image::Luma([(x / 3) as u8])
    });
    let out = map.apply(&src).unwrap();
    assert_eq!(map.mask().get_pixel(0, 0)[0], 0);
    assert_eq!(out.get_pixel(0, 0)[0], 0);
    let centre = (cam.width() / 2, cam.height() / 2);
    assert_eq!(map.mask().get_pixel(centre.0, centre.1)[0], 255);
    // Away from the centre, each output pixel samples the distorted position of its ray.
    let px = Point2::new(600.0, 300.0);
    let b = target.unproject(&px).unwrap();
    let s = cam.project(&Point3::from(b.into_inner())).unwrap();
    let expected = s.x / 3.0;
    let got = out.get_pixel(600, 300)[0] as f64;
    assert!(
        (got - expected).abs() <= 1.0,
        "got {got}, expected {expected}"
    );
    let eroded = erode_mask(map.mask(), 3);
    let count = |m: &image::GrayImage| m.iter().filter(|&&v| v != 0).count();
    assert!(count(&eroded) < count(map.mask()));
    assert!(map.apply(&image::GrayImage::new(10, 10)).is_err());
    assert_relative_eq!(undistort_point(&target, &px).unwrap(), px, epsilon = 1e-9);
    // undistort_point lands where the remap samples from.
    let und = undistort_point(&cam, &s).unwrap();
    let same_ray = target.unproject(&px).unwrap();
    let und_ray = cam.unproject(&s).unwrap();
    assert!((same_ray.into_inner() - und_ray.into_inner()).norm() < 1e-9);
    assert!(und.x.is_finite());
}

#[test]
fn cameras_drive_the_geometry_refinement() {
    use monocle_geometry::refine::{refine_pose, RefineParams};
    use monocle_geometry::CameraFromWorld;
    for (cam, theta_max) in cameras() {
        let truth = CameraFromWorld::from_parts(
            nalgebra::Rotation3::from_euler_angles(0.1, -0.2, 0.05),
            Vector3::new(0.3, -0.1, 0.2),
        );
        let inv = truth.inverse();
        let pts: Vec<Point3<f64>> = (0..30)
            .map(|i| {
                let d = direction(
                    theta_max * 0.8 * ((i * 7 % 30) as f64 / 30.0),
                    i as f64 * 0.7,
                );
                inv.transform_point(&Point3::from(d * (3.0 + (i % 5) as f64)))
            })
            .collect();
        let px: Vec<Point2<f64>> = pts
            .iter()
            .map(|x| cam.project(&truth.transform_point(x)).unwrap())
            .collect();
        let start = CameraFromWorld::from_parts(
            nalgebra::Rotation3::from_euler_angles(0.11, -0.19, 0.06),
            Vector3::new(0.32, -0.12, 0.17),
        );
        let r = refine_pose(
            &cam,
            &pts,
            &px,
            &start,
            &RefineParams {
                huber: Some(2.0),
                max_iterations: 50,
            },
        )
        .unwrap();
        let err = monocle_geometry::lie::so3_log(&(r.pose.rotation().inverse() * truth.rotation()))
            .norm();
        assert!(err < 1e-9, "{}: rotation error {err}", cam.describe());
    }
}
