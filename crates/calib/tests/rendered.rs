//! Calibration against rendered boards with exact ground truth.

use monocle_calib::{
    calibrate, detect_board, Board, CalibOptions, CameraModelKind, DetectOptions, Rejected,
};
use monocle_camera::{Camera, CameraModel, Distortion, Intrinsics};
use monocle_sim::{BoardSpec, BoardViews};
use nalgebra::Point2;
use rand::{RngExt, SeedableRng};

fn board() -> (Board, BoardSpec) {
    (
        Board::new(9, 6, 0.04).unwrap(),
        BoardSpec {
            cols: 9,
            rows: 6,
            square: 0.04,
        },
    )
}

fn cameras() -> Vec<(CameraModelKind, Camera)> {
    let k = Intrinsics::new(500.0, 505.0, 322.0, 236.0).unwrap();
    vec![
        (
            CameraModelKind::RadialTangential,
            Camera::new(
                640,
                480,
                k,
                Distortion::RadialTangential {
                    k1: -0.28,
                    k2: 0.08,
                    p1: 5e-4,
                    p2: -3e-4,
                    k3: 0.0,
                },
            )
            .unwrap(),
        ),
        (
            CameraModelKind::Fisheye,
            Camera::new(
                640,
                480,
                Intrinsics::new(260.0, 262.0, 318.0, 242.0).unwrap(),
                Distortion::KannalaBrandt {
                    k1: 0.03,
                    k2: -0.01,
                    k3: 0.002,
                    k4: 0.0,
                },
            )
            .unwrap(),
        ),
        (
            CameraModelKind::VamrRadial,
            Camera::new(
                640,
                480,
                k,
                Distortion::VamrRadial {
                    k1: -1.2e-6,
                    k2: 2e-12,
                },
            )
            .unwrap(),
        ),
        (
            CameraModelKind::Pinhole,
            Camera::pinhole(640, 480, k).unwrap(),
        ),
    ]
}

fn assert_close(what: &str, got: &Camera, truth: &Camera, tol: f64) {
    let (a, b) = (got.intrinsics(), truth.intrinsics());
    let f = b.fx;
    for (name, x, y) in [
        ("fx", a.fx, b.fx),
        ("fy", a.fy, b.fy),
        ("cx", a.cx, b.cx),
        ("cy", a.cy, b.cy),
    ] {
        assert!(
            (x - y).abs() <= tol * f,
            "{what}: {name} {x} vs {y} (tolerance {} px)",
            tol * f
        );
    }
}

/// The true corners of every view, moved by noise of 0.3 px standard deviation per axis
/// (uniform of that spread), drawn from `seed`.
fn noisy_corners(views: &BoardViews, seed: u64) -> Vec<Vec<Point2<f64>>> {
    corners_with_noise(views, 0.3, seed)
}

#[test]
fn exact_corners_recover_every_model_and_noise_stays_within_its_uncertainty() {
    let (board, spec) = board();
    for (kind, truth) in cameras() {
        let views = BoardViews::new(truth.clone(), spec, 20, 7).unwrap();
        let noisy = noisy_corners(&views, 3);
        let options = CalibOptions {
            model: kind,
            ..CalibOptions::default()
        };
        let cal = calibrate(&board, (640, 480), &noisy, &options).unwrap();
        // 0.3 px on 20 views of 54 corners leaves fx, cx uncertain by up to about 0.9 px (0.18 %)
        // under strong distortion: the estimate stays within 5 of its standard deviations.
        let (a, b) = (cal.camera.intrinsics(), truth.intrinsics());
        for (i, (x, y)) in [(a.fx, b.fx), (a.fy, b.fy), (a.cx, b.cx), (a.cy, b.cy)]
            .into_iter()
            .enumerate()
        {
            assert!(
                (x - y).abs() <= 5.0 * cal.std[i],
                "{kind:?}: parameter {i} {x} vs {y}, std {}",
                cal.std[i]
            );
        }
        assert!(
            (cal.rms - 0.3 * 2f64.sqrt()).abs() < 0.08,
            "{kind:?}: rms {}",
            cal.rms
        );
        // Noise-free corners: exact.
        let exact: Vec<Vec<Point2<f64>>> =
            (0..views.len()).map(|v| views.true_corners(v)).collect();
        let cal = calibrate(&board, (640, 480), &exact, &options).unwrap();
        assert_close(&format!("{kind:?} exact"), &cal.camera, &truth, 1e-7);
    }
}

/// The bar: 0.1 % of the focal length at 0.3 px of corner noise. The estimate's
/// standard deviation is the views' Cramér–Rao bound and falls as one over the root of their
/// number: 0.09–0.12 % at 40 views, 0.04–0.05 % at 200, which is what a calibration clip
/// subsampled by `--every` gives.
#[test]
fn two_hundred_noisy_views_recover_every_model_to_a_thousandth_of_the_focal_length() {
    let (board, spec) = board();
    for (kind, truth) in cameras() {
        let views = BoardViews::new(truth.clone(), spec, 200, 7).unwrap();
        let options = CalibOptions {
            model: kind,
            ..CalibOptions::default()
        };
        let cal = calibrate(&board, (640, 480), &noisy_corners(&views, 3), &options).unwrap();
        eprintln!(
            "{kind:?}: std {:?} of fx {}; {:?} vs {:?}",
            &cal.std[..4],
            truth.intrinsics().fx,
            cal.camera.intrinsics(),
            truth.intrinsics()
        );
        assert_close(&format!("{kind:?} 200 views"), &cal.camera, &truth, 1e-3);
    }
}

#[test]
fn rendered_views_are_detected_and_calibrated() {
    let (board, spec) = board();
    for (kind, truth) in cameras() {
        let views = BoardViews::new(truth.clone(), spec, 16, 11).unwrap();
        let mut found = Vec::new();
        let mut err2 = 0.0;
        for v in 0..views.len() {
            let image = views.render(v, 2.0, 0.0, 5);
            let d = match detect_board(&image, &board, &DetectOptions::default()) {
                Ok(d) => d,
                // The far side of a steeply tilted board seen by the fisheye shrinks below
                // the detector's ring (squares of ~10 px): such views are refused as partial.
                Err(Rejected::Partial { .. }) if kind == CameraModelKind::Fisheye => continue,
                Err(e) => panic!("{kind:?} view {v}: {e}"),
            };
            for (p, q) in d.corners.iter().zip(views.true_corners(v)) {
                err2 += (p - q).norm_squared();
            }
            found.push(d.corners);
        }
        assert!(
            found.len() >= 12,
            "{kind:?}: {} of 16 views found",
            found.len()
        );
        let corner_rms = (err2 / (found.len() * board.len()) as f64).sqrt();
        assert!(
            corner_rms < 0.1,
            "{kind:?}: corners off by {corner_rms} px RMS"
        );
        let options = CalibOptions {
            model: kind,
            ..CalibOptions::default()
        };
        let cal = calibrate(&board, (640, 480), &found, &options).unwrap();
        eprintln!(
            "{kind:?}: corner rms {corner_rms:.4}, reprojection rms {:.4}, {:?} vs {:?}",
            cal.rms,
            cal.camera.intrinsics(),
            truth.intrinsics()
        );
        assert_close(&format!("{kind:?} rendered"), &cal.camera, &truth, 1e-3);
    }
}

#[test]
fn blurred_partial_and_empty_views_are_refused() {
    let (board, spec) = board();
    let (_, truth) = cameras().remove(0);
    let views = BoardViews::new(truth, spec, 1, 2).unwrap();
    let blurred = views.render(0, 1.0, 3.5, 1);
    match detect_board(&blurred, &board, &DetectOptions::default()) {
        Err(Rejected::Blurred { blur, .. }) => assert!(blur > 2.0, "{blur}"),
        other => panic!("{other:?}"),
    }
    // The right third of the image blanked: the board is cut.
    let mut cut = views.render(0, 1.0, 0.0, 1);
    let w = cut.width();
    for (x, _, p) in cut.enumerate_pixels_mut() {
        if x > w / 2 {
            p.0[0] = 110;
        }
    }
    assert!(matches!(
        detect_board(&cut, &board, &DetectOptions::default()),
        Err(Rejected::Partial { .. }) | Err(Rejected::NotFound)
    ));
    let wall = image::GrayImage::from_pixel(640, 480, image::Luma([110]));
    assert_eq!(
        detect_board(&wall, &board, &DetectOptions::default()),
        Err(Rejected::NotFound)
    );
    // A board of another size is not found in these views.
    let other = Board::new(7, 6, 0.04).unwrap();
    assert!(detect_board(
        &views.render(0, 1.0, 0.0, 1),
        &other,
        &DetectOptions::default()
    )
    .is_err());
}

#[test]
fn parallel_views_and_too_few_views_are_errors() {
    use monocle_calib::CalibError;
    let (board, _) = board();
    let k = Intrinsics::new(500.0, 505.0, 322.0, 236.0).unwrap();
    let cam = Camera::pinhole(640, 480, k).unwrap();
    let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 0.1);
    // The same orientation in every view, moved about: Zhang's constraints repeat.
    let views: Vec<Vec<Point2<f64>>> = (0..8)
        .map(|i| {
            let t = nalgebra::Vector3::new(
                -0.15 + 0.02 * i as f64,
                -0.1 + 0.01 * i as f64,
                0.8 + 0.05 * i as f64,
            );
            board
                .points()
                .iter()
                .map(|p| cam.project(&(r * p + t)).unwrap())
                .collect()
        })
        .collect();
    let options = CalibOptions {
        model: CameraModelKind::Pinhole,
        ..CalibOptions::default()
    };
    match calibrate(&board, (640, 480), &views, &options) {
        Err(CalibError::Degenerate(why)) => assert!(why.contains("tilt"), "{why}"),
        other => panic!("{other:?}"),
    }
    match calibrate(&board, (640, 480), &views[..2], &options) {
        Err(CalibError::TooFewViews { found: 2, .. }) => {}
        other => panic!("{other:?}"),
    }
    let mut nan = views.clone();
    nan[0][3].x = f64::NAN;
    assert!(matches!(
        calibrate(&board, (640, 480), &nan, &options),
        Err(CalibError::Invalid(_))
    ));
}

/// Each of fx, fy, cx, cy of `got` within `relative` of `truth`'s.
fn assert_within_relative(what: &str, got: &Camera, truth: &Camera, relative: f64) {
    let (a, b) = (got.intrinsics(), truth.intrinsics());
    for (name, x, y) in [
        ("fx", a.fx, b.fx),
        ("fy", a.fy, b.fy),
        ("cx", a.cx, b.cx),
        ("cy", a.cy, b.cy),
    ] {
        assert!((x / y - 1.0).abs() < relative, "{what}: {name} {x} vs {y}");
    }
}

/// Corners moved by uniform noise of `sigma` px standard deviation per axis, from `seed`.
fn corners_with_noise(views: &BoardViews, sigma: f64, seed: u64) -> Vec<Vec<Point2<f64>>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let s = sigma * 3f64.sqrt();
    (0..views.len())
        .map(|v| {
            views
                .true_corners(v)
                .iter()
                .map(|p| Point2::new(p.x + rng.random_range(-s..s), p.y + rng.random_range(-s..s)))
                .collect()
        })
        .collect()
}

/// A strongly distorting wide lens fitted with k3 (`--k3`): the fit finds the lens, within
/// 0.5 % of each intrinsic, and is never worse than the fit without k3, which it nests.
#[test]
fn k3_on_a_strongly_distorting_lens_finds_the_lens() {
    let (board, spec) = board();
    let truth = Camera::new(
        752,
        480,
        Intrinsics::new(421.4, 421.5, 353.9, 251.8).unwrap(),
        Distortion::RadialTangential {
            k1: -0.30,
            k2: 0.09,
            p1: 3e-4,
            p2: -2e-4,
            k3: -0.01,
        },
    )
    .unwrap();
    for seed in [7, 8] {
        let views = BoardViews::new(truth.clone(), spec, 74, seed).unwrap();
        let corners = corners_with_noise(&views, 0.05, seed);
        let with_k3 = CalibOptions {
            fit_k3: true,
            ..CalibOptions::default()
        };
        let cal = calibrate(&board, (752, 480), &corners, &with_k3).unwrap();
        let without = calibrate(&board, (752, 480), &corners, &CalibOptions::default()).unwrap();
        eprintln!(
            "seed {seed}: k3 fit {:?} rms {:.4}; without k3 rms {:.4}; truth {:?}",
            cal.camera.intrinsics(),
            cal.rms,
            without.rms,
            truth.intrinsics()
        );
        assert!(
            cal.rms <= without.rms + 1e-9,
            "{} vs {}",
            cal.rms,
            without.rms
        );
        assert_within_relative(&format!("seed {seed}"), &cal.camera, &truth, 0.005);
    }
}

/// Wide lenses that the radial-tangential model only approximates (equidistant ones), fitted
/// with k3 as OpenCV's `calibrateCamera` fits them by default: the polynomial that fits the
/// views folds back in the image's far corners, where no board was seen (OpenCV's own fit of
/// these corners folds there too). The fit finds the lens within 0.5 % of each intrinsic (as
/// OpenCV does: fx 420.14 and 398.76 on these views), and never ends above the fit without
/// k3, which it nests.
#[test]
fn a_k3_fit_of_a_wide_lens_finds_the_lens_and_nests_the_fit_without_k3() {
    let (board, spec) = board();
    for (k1, k2, f, seed) in [(-0.02, 0.01, 421.4, 3), (0.02, -0.01, 400.0, 3)] {
        let truth = Camera::new(
            752,
            480,
            Intrinsics::new(f, f + 0.1, 353.9, 251.8).unwrap(),
            Distortion::KannalaBrandt {
                k1,
                k2,
                k3: 0.0,
                k4: 0.0,
            },
        )
        .unwrap();
        let views = BoardViews::new(truth.clone(), spec, 74, seed).unwrap();
        let corners = corners_with_noise(&views, 0.05, seed);
        let with_k3 = CalibOptions {
            model: CameraModelKind::RadialTangential,
            fit_k3: true,
            ..CalibOptions::default()
        };
        let cal = calibrate(&board, (752, 480), &corners, &with_k3).unwrap();
        let without = calibrate(&board, (752, 480), &corners, &CalibOptions::default()).unwrap();
        assert!(
            cal.rms <= without.rms,
            "f {f} seed {seed}: k3 {} px, without {} px",
            cal.rms,
            without.rms
        );
        assert!(
            cal.camera.covered_fraction() < 1.0,
            "the fit folds in the corners"
        );
        assert_within_relative(&format!("f {f} seed {seed}"), &cal.camera, &truth, 0.005);
    }
}
