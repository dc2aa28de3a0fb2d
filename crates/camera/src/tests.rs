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
        (presets::euroc_cam0(), 1.0),
        (presets::realsense_t265_fisheye(), 1.5),
        (presets::vamr_exercise1(), 0.9),
        (
            // A TUM mono VO camera (ω ≈ 0.9, wide angle).
            Camera::new(
                640,
                480,
                k(277.0, 291.0, 312.0, 239.0),
                Distortion::Fov { omega: 0.897 },
            )
            .unwrap(),
            1.0,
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

/// A principal point outside the image, or a distortion that folds back inside it (no lens
/// looks like that), is an error naming the cause; the realistic presets all pass.
#[test]
fn cameras_that_cannot_cover_their_image_are_rejected() {
    let kk = k(480.0, 480.0, 319.5, 239.5);
    let e = Camera::new(640, 480, k(500.0, 500.0, 5000.0, 240.0), Distortion::None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("principal point") && e.contains("outside"),
        "{e}"
    );
    let folding = [
        Distortion::RadialTangential {
            k1: -1.5,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
        },
        Distortion::KannalaBrandt {
            k1: -1.0,
            k2: 0.0,
            k3: 0.0,
            k4: 0.0,
        },
        Distortion::VamrRadial { k1: -1e-5, k2: 0.0 },
    ];
    for d in folding {
        let e = Camera::new(640, 480, kk, d).unwrap_err().to_string();
        assert!(e.contains("folds back"), "{d:?}: {e}");
    }
    // Mild versions of the same models are fine.
    for d in [
        Distortion::RadialTangential {
            k1: -0.28,
            k2: 0.07,
            p1: 0.0002,
            p2: 0.00002,
            k3: 0.0,
        },
        Distortion::KannalaBrandt {
            k1: -0.01,
            k2: 0.05,
            k3: -0.05,
            k4: 0.01,
        },
        Distortion::VamrRadial {
            k1: -1.6e-7,
            k2: 2e-13,
        },
    ] {
        assert!(Camera::new(640, 480, kk, d).is_ok(), "{d:?}");
    }
    for (camera, _) in cameras() {
        let d = camera.distortion();
        assert!(
            Camera::new(camera.width(), camera.height(), camera.intrinsics(), d).is_ok(),
            "{d:?}"
        );
    }
}

#[test]
fn cameras_no_lens_can_be_are_refused() {
    let rt = |k1: f64| Distortion::RadialTangential {
        k1,
        k2: 0.0,
        p1: 0.0,
        p2: 0.0,
        k3: 0.0,
    };
    for (fx, distortion, says) in [
        (1e300, Distortion::None, "less than any lens"),
        (400.0, rt(1e9), "less than any lens"),
        (1e-12, Distortion::None, "off its axis"),
    ] {
        let e = Camera::new(640, 480, k(fx, fx, 320.0, 240.0), distortion)
            .unwrap_err()
            .to_string();
        assert!(e.contains(says), "fx {fx}: {e}");
    }
    // A long telephoto and a wide lens are cameras.
    Camera::new(
        640,
        480,
        k(30_000.0, 30_000.0, 320.0, 240.0),
        Distortion::None,
    )
    .unwrap();
    Camera::new(640, 480, k(60.0, 60.0, 320.0, 240.0), Distortion::None).unwrap();
    // A fisheye model may see beyond 90° off its axis.
    let kb = Distortion::KannalaBrandt {
        k1: 0.0,
        k2: 0.0,
        k3: 0.0,
        k4: 0.0,
    };
    Camera::new(640, 480, k(150.0, 150.0, 320.0, 240.0), kb).unwrap();
}

#[test]
fn every_published_calibration_is_a_camera() {
    // Each preset builds its camera with `expect`: building them all is the test.
    let cameras = [
        presets::euroc_cam0(),
        presets::realsense_t265_fisheye(),
        presets::vamr_exercise1(),
        presets::malaga_extract_left(),
    ];
    let freiburg: Vec<Camera> = (1..=3).filter_map(presets::tum_freiburg).collect();
    assert_eq!(freiburg.len(), 3);
    assert!(presets::tum_freiburg(4).is_none());
    for camera in cameras.iter().chain(&freiburg) {
        assert!(camera.width() > 0 && camera.intrinsics().fx > 0.0);
    }
}

#[test]
fn only_pinhole_and_radial_tangential_cameras_have_a_radial_k1_to_replace() {
    let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0).unwrap();
    let pinhole = Camera::pinhole(640, 480, k).unwrap();
    assert_eq!(pinhole.radial_k1(), Some(0.0));
    assert_eq!(pinhole.mean_focal(), 500.0);
    // A pinhole camera stays one at k1 = 0, and becomes radial-tangential otherwise.
    assert_eq!(pinhole.with_radial_k1(0.0), Some(pinhole.clone()));
    let bent = pinhole.with_radial_k1(0.02).unwrap();
    assert_eq!(bent.radial_k1(), Some(0.02));
    assert_eq!(bent.intrinsics(), k);
    let kb = Distortion::KannalaBrandt {
        k1: 0.01,
        k2: 0.0,
        k3: 0.0,
        k4: 0.0,
    };
    let fisheye = Camera::new(640, 480, k, kb).unwrap();
    assert!(fisheye.radial_k1().is_none());
    assert!(fisheye.with_radial_k1(0.1).is_none());
    // The corner's lever is f r³.
    let r2: f64 = (320f64 / 500.0).powi(2) + (240f64 / 500.0).powi(2);
    assert!((pinhole.corner_pixels_per_k1() - 500.0 * r2.powf(1.5)).abs() < 1.0);
}
