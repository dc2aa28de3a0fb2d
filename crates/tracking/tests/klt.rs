use image::GrayImage;
use monocle_features::{detect_grid, GridParams};
use monocle_tracking::{track, KltParams, Pyramid, TrackError, TrackStatus};

/// `J(x) = I(warp(x))`, bilinear, rounded to 8 bits; outside the image replicated.
fn warp(img: &GrayImage, f: impl Fn(f32, f32) -> (f32, f32)) -> GrayImage {
    let (w, h) = (img.width(), img.height());
    GrayImage::from_fn(w, h, |x, y| {
        let (sx, sy) = f(x as f32, y as f32);
        let sx = sx.clamp(0.0, (w - 1) as f32);
        let sy = sy.clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (sx.floor() as u32, sy.floor() as u32);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (ax, ay) = (sx - x0 as f32, sy - y0 as f32);
        let g = |x, y| img.get_pixel(x, y)[0] as f32;
        let v = (g(x0, y0) * (1.0 - ax) + g(x1, y0) * ax) * (1.0 - ay)
            + (g(x0, y1) * (1.0 - ax) + g(x1, y1) * ax) * ay;
        image::Luma([v.round().clamp(0.0, 255.0) as u8])
    })
}

/// A smooth analytic image: Gaussian blobs and sinusoids, sampled at exact positions.
fn analytic(w: u32, h: u32, dx: f32, dy: f32) -> GrayImage {
    let blobs: Vec<(f32, f32, f32, f32)> = (0..60)
        .map(|i| {
            let t = i as f32;
            (
                (t * 37.3) % w as f32,
                (t * 53.7) % h as f32,
                3.0 + (t * 1.7) % 6.0,
                if i % 2 == 0 { 60.0 } else { -50.0 },
            )
        })
        .collect();
    GrayImage::from_fn(w, h, |x, y| {
        let (x, y) = (x as f32 - dx, y as f32 - dy);
        let mut v = 128.0 + 20.0 * (x * 0.07).sin() * (y * 0.05).cos();
        for (bx, by, s, a) in &blobs {
            v += a * (-((x - bx).powi(2) + (y - by).powi(2)) / (2.0 * s * s)).exp();
        }
        image::Luma([v.round().clamp(0.0, 255.0) as u8])
    })
}

/// A noise-free rendered sequence of one 320x240 frame.
fn sim_sequence() -> monocle_sim::SimSequence {
    monocle_sim::SimSequence::new(&monocle_sim::SimConfig {
        frames: 1,
        width: 320,
        height: 240,
        noise_sigma: 0.0,
        ..Default::default()
    })
    .unwrap()
}

fn sim_frame() -> GrayImage {
    sim_sequence().render(0).unwrap()
}

fn kitti_frame() -> Option<GrayImage> {
    let path = monocle_sim::data::test_data("kitti06_first51/images/000000.png")?;
    Some(monocle_io::image_io::read_gray(&path).unwrap())
}

fn corners(img: &GrayImage, margin: f32) -> Vec<[f32; 2]> {
    let params = GridParams {
        rows: 4,
        cols: 6,
        per_cell: 25,
        nms_radius: 6.0,
        ..GridParams::default()
    };
    let (w, h) = (img.width() as f32, img.height() as f32);
    detect_grid(img, None, &[], &params)
        .unwrap()
        .iter()
        .filter(|c| c.x > margin && c.y > margin && c.x < w - margin && c.y < h - margin)
        .map(|c| [c.x, c.y])
        .collect()
}

/// Tracks `pts` from `a` to `b` and returns the sorted errors against `expected(p)` of the
/// tracked points, and the fraction tracked.
fn errors(
    a: &GrayImage,
    b: &GrayImage,
    pts: &[[f32; 2]],
    expected: impl Fn([f32; 2]) -> [f32; 2],
) -> (Vec<f32>, f32) {
    let (pa, pb) = (Pyramid::new(a, 4), Pyramid::new(b, 4));
    let tracks = track(
        &pa,
        &pb,
        pts,
        None,
        &KltParams {
            epsilon: 1e-3,
            ..KltParams::default()
        },
    )
    .unwrap();
    let mut e: Vec<f32> = pts
        .iter()
        .zip(&tracks)
        .filter(|(_, t)| t.status == TrackStatus::Tracked)
        .map(|(p, t)| {
            let q = expected(*p);
            ((t.position[0] - q[0]).powi(2) + (t.position[1] - q[1]).powi(2)).sqrt()
        })
        .collect();
    e.sort_by(f32::total_cmp);
    let frac = e.len() as f32 / pts.len() as f32;
    (e, frac)
}

/// Asserts the median and 90th-percentile errors. Smooth images reach 0.01 px; sharp rendered
/// texture and real frames are limited by the bilinear model of the window (as in any KLT).
fn assert_accurate_to(name: &str, e: &[f32], frac: f32, median_max: f32, p90_max: f32) {
    assert!(frac > 0.9, "{name}: only {:.0} % tracked", frac * 100.0);
    let (median, p90, p95) = (e[e.len() / 2], e[e.len() * 9 / 10], e[e.len() * 95 / 100]);
    eprintln!(
        "{name}: {} points, median {median:.4} px, p90 {p90:.4} px, p95 {p95:.4} px",
        e.len()
    );
    assert!(
        median < median_max && p90 < p90_max,
        "{name}: median {median} px, p90 {p90} px"
    );
}

fn assert_accurate(name: &str, e: &[f32], frac: f32) {
    assert_accurate_to(name, e, frac, 0.05, 0.1)
}

#[test]
fn recovers_exact_subpixel_shifts_of_an_analytic_image() {
    for d in [[0.37f32, -0.61f32], [5.3, 2.2], [-11.6, 7.45]] {
        let (a, b) = (analytic(320, 240, 0.0, 0.0), analytic(320, 240, d[0], d[1]));
        let pts = corners(&a, 20.0);
        let (e, frac) = errors(&a, &b, &pts, |p| [p[0] + d[0], p[1] + d[1]]);
        assert_accurate_to(&format!("analytic shift {d:?}"), &e, frac, 0.02, 0.05);
    }
}

/// Lanczos-3 warp `J(x) = I(f(x))`: a near-pure subpixel resampling of a real photograph.
fn warp_lanczos(img: &GrayImage, f: impl Fn(f32, f32) -> (f32, f32)) -> GrayImage {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let sinc = |x: f32| {
        if x.abs() < 1e-6 {
            1.0
        } else {
            let p = std::f32::consts::PI * x;
            p.sin() / p
        }
    };
    let kernel = |x: f32| {
        if x.abs() < 3.0 {
            sinc(x) * sinc(x / 3.0)
        } else {
            0.0
        }
    };
    GrayImage::from_fn(img.width(), img.height(), |x, y| {
        let (sx, sy) = f(x as f32, y as f32);
        let (x0, y0) = (sx.floor() as i64, sy.floor() as i64);
        let (mut acc, mut norm) = (0.0f32, 0.0f32);
        for j in y0 - 2..=y0 + 3 {
            let ky = kernel(sy - j as f32);
            for i in x0 - 2..=x0 + 3 {
                let k = kernel(sx - i as f32) * ky;
                acc +=
                    k * img.get_pixel(i.clamp(0, w - 1) as u32, j.clamp(0, h - 1) as u32)[0] as f32;
                norm += k;
            }
        }
        image::Luma([(acc / norm).round().clamp(0.0, 255.0) as u8])
    })
}

/// The similarity `x' = s R(θ) (x − c) + c` about `c`, as a function of points.
fn similarity(c: (f32, f32), s: f32, theta: f32) -> impl Fn([f32; 2]) -> [f32; 2] {
    let (cos, sin) = (s * theta.cos(), s * theta.sin());
    move |p| {
        let (x, y) = (p[0] - c.0, p[1] - c.1);
        [cos * x - sin * y + c.0, sin * x + cos * y + c.1]
    }
}

#[test]
fn recovers_exact_shifts_and_similarity_warps_of_rendered_frames() {
    use monocle_camera::{Camera, CameraModel, Intrinsics};
    use monocle_datasets::Dataset;
    // A subpixel image shift is rendered exactly by moving the principal point; a scale and an
    // in-plane rotation about it by a longer focal length and a camera roll.
    let seq = sim_sequence();
    let cam = seq.camera().clone();
    let k = cam.intrinsics();
    let pose = seq.poses()[0];
    let render = |cam: &Camera, pose: &monocle_geometry::WorldFromCamera| {
        monocle_sim::Renderer::new(cam).render(seq.scene(), pose, 0.0, 0, 0)
    };
    let base = render(&cam, &pose);
    let pts = corners(&base, 25.0);
    let d = [2.37f32, -1.41f32];
    let shifted_cam = Camera::pinhole(
        320,
        240,
        Intrinsics::new(k.fx, k.fy, k.cx + d[0] as f64, k.cy + d[1] as f64).unwrap(),
    )
    .unwrap();
    let (e, frac) = errors(&base, &render(&shifted_cam, &pose), &pts, |p| {
        [p[0] + d[0], p[1] + d[1]]
    });
    assert_accurate("rendered shift", &e, frac);
    let (s, theta) = (1.005f32, 0.3f32.to_radians());
    let zoom_cam = Camera::pinhole(
        320,
        240,
        Intrinsics::new(k.fx * s as f64, k.fy * s as f64, k.cx, k.cy).unwrap(),
    )
    .unwrap();
    // Rolling the camera by −θ about its optical axis turns the image by +θ (y is down).
    let roll = monocle_geometry::WorldFromCamera::from_parts(
        pose.rotation()
            * nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), -theta as f64),
        *pose.translation(),
    );
    let (e, frac) = errors(
        &base,
        &render(&zoom_cam, &roll),
        &pts,
        similarity((k.cx as f32, k.cy as f32), s, theta),
    );
    assert_accurate("rendered similarity", &e, frac);
}

#[test]
fn recovers_shifts_and_similarity_warps_of_real_frames() {
    let Some(img) = kitti_frame() else { return };
    let pts = corners(&img, 25.0);
    let d = [2.37f32, -1.41f32];
    let shifted = warp_lanczos(&img, |x, y| (x - d[0], y - d[1]));
    let (e, frac) = errors(&img, &shifted, &pts, |p| [p[0] + d[0], p[1] + d[1]]);
    assert_accurate("kitti shift", &e, frac);
    let c = (img.width() as f32 / 2.0, img.height() as f32 / 2.0);
    let (s, theta) = (1.005f32, 0.3f32.to_radians());
    let inverse = similarity(c, 1.0 / s, -theta);
    let warped = warp_lanczos(&img, |x, y| {
        let q = inverse([x, y]);
        (q[0], q[1])
    });
    let (e, frac) = errors(&img, &warped, &pts, similarity(c, s, theta));
    assert_accurate("kitti similarity", &e, frac);
}

/// Points are tracked in the order of their rows, not of the input: each point's result is
/// bit for bit the same in any order, and comes back at its own index.
#[test]
fn every_point_gets_its_own_result_in_any_input_order() {
    let img = sim_frame();
    let next = warp(&img, |x, y| (x - 1.3, y + 0.7));
    let (a, b) = (Pyramid::new(&img, 3), Pyramid::new(&next, 3));
    let mut pts = corners(&img, 2.0);
    pts.insert(pts.len() / 2, [f32::NAN, 5.0]);
    assert!(pts.len() > 64, "{} points: the parallel path", pts.len());
    let params = KltParams::default();
    let forward = track(&a, &b, &pts, None, &params).unwrap();
    let reversed: Vec<[f32; 2]> = pts.iter().rev().copied().collect();
    let backward = track(&a, &b, &reversed, None, &params).unwrap();
    for (i, t) in forward.iter().enumerate() {
        let u = &backward[pts.len() - 1 - i];
        assert_eq!(t.status, u.status, "point {i}");
        if t.status == TrackStatus::Invalid {
            assert!(pts[i][0].is_nan());
            continue;
        }
        assert_eq!(
            t.position.map(f32::to_bits),
            u.position.map(f32::to_bits),
            "point {i}"
        );
        assert_eq!(t.error.to_bits(), u.error.to_bits(), "point {i}");
        // One at a time (the serial path) gives the same bits too.
        let alone = track(&a, &b, &pts[i..=i], None, &params).unwrap();
        assert_eq!(
            alone[0].position.map(f32::to_bits),
            t.position.map(f32::to_bits)
        );
    }
    assert!(
        forward
            .iter()
            .filter(|t| t.status == TrackStatus::Tracked)
            .count()
            > 50
    );
}

#[test]
fn the_forward_backward_check_rejects_occluded_points() {
    let img = sim_frame();
    let other = analytic(320, 240, 40.0, 30.0);
    let d = [1.5f32, 0.5f32];
    let (x0, x1, y0, y1) = (100.0, 200.0, 70.0, 170.0);
    let shifted = warp(&img, |x, y| (x - d[0], y - d[1]));
    // An occluder covers the box in the second frame.
    let occluded = GrayImage::from_fn(320, 240, |x, y| {
        let (xf, yf) = (x as f32, y as f32);
        if xf >= x0 && xf < x1 && yf >= y0 && yf < y1 {
            *other.get_pixel(x, y)
        } else {
            *shifted.get_pixel(x, y)
        }
    });
    let pts = corners(&img, 15.0);
    let tracks = track(
        &Pyramid::new(&img, 4),
        &Pyramid::new(&occluded, 4),
        &pts,
        None,
        &KltParams::default(),
    )
    .unwrap();
    let (mut inside, mut inside_rejected, mut outside, mut outside_tracked) = (0, 0, 0, 0);
    for (p, t) in pts.iter().zip(&tracks) {
        let margin = 12.0;
        if p[0] > x0 + margin && p[0] < x1 - margin && p[1] > y0 + margin && p[1] < y1 - margin {
            inside += 1;
            inside_rejected += usize::from(t.status != TrackStatus::Tracked);
        } else if p[0] < x0 - margin
            || p[0] > x1 + margin
            || p[1] < y0 - margin
            || p[1] > y1 + margin
        {
            outside += 1;
            outside_tracked += usize::from(t.status == TrackStatus::Tracked);
        }
    }
    eprintln!("occluded: {inside_rejected}/{inside} rejected; visible: {outside_tracked}/{outside} tracked");
    assert!(
        inside >= 10 && inside_rejected as f32 >= 0.9 * inside as f32,
        "{inside_rejected}/{inside} occluded points rejected"
    );
    assert!(
        outside_tracked as f32 >= 0.95 * outside as f32,
        "{outside_tracked}/{outside} visible points tracked"
    );
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let img = sim_frame();
    let small = GrayImage::new(100, 80);
    let (a, b) = (Pyramid::new(&img, 3), Pyramid::new(&small, 3));
    assert!(matches!(
        track(&a, &b, &[[1.0, 1.0]], None, &KltParams::default()),
        Err(TrackError::SizeMismatch(..))
    ));
    assert!(matches!(
        track(
            &a,
            &a,
            &[[1.0, 1.0]],
            None,
            &KltParams {
                window: 20,
                ..KltParams::default()
            }
        ),
        Err(TrackError::InvalidParameter {
            parameter: "window",
            ..
        })
    ));
    let bad_epsilon = KltParams {
        epsilon: f32::NAN,
        ..KltParams::default()
    };
    assert!(matches!(
        bad_epsilon.validate(),
        Err(TrackError::InvalidParameter {
            parameter: "epsilon",
            ..
        })
    ));
    assert!(matches!(
        track(&a, &a, &[[1.0, 1.0]], Some(&[]), &KltParams::default()),
        Err(TrackError::GuessCount { .. })
    ));
    let t = track(
        &a,
        &a,
        &[[f32::NAN, 3.0], [-50.0, 10.0], [160.0, 120.0]],
        None,
        &KltParams::default(),
    )
    .unwrap();
    assert_eq!(t[0].status, TrackStatus::Invalid);
    assert_ne!(t[1].status, TrackStatus::Tracked);
    assert!(track(&a, &a, &[], None, &KltParams::default())
        .unwrap()
        .is_empty());
    // A flat image is textureless everywhere.
    let flat = Pyramid::new(&GrayImage::from_pixel(64, 64, image::Luma([90])), 2);
    assert_eq!(
        track(&flat, &flat, &[[32.0, 32.0]], None, &KltParams::default()).unwrap()[0].status,
        TrackStatus::Textureless
    );
}

#[test]
fn levels_smaller_than_the_window_are_dropped_and_a_window_larger_than_the_image_is_an_error() {
    // 64x64 with a 51-pixel window: only level 0 holds the window; tracking still works.
    let (a, b) = (analytic(64, 64, 0.0, 0.0), analytic(64, 64, 1.5, -0.5));
    let (mut pa, mut pb) = (Pyramid::default(), Pyramid::default());
    pa.rebuild(&a, 5);
    pb.rebuild(&b, 5);
    let params = KltParams {
        window: 51,
        levels: 5,
        ..KltParams::default()
    };
    let t = track(&pa, &pb, &[[32.0, 32.0]], None, &params).unwrap();
    assert_eq!(t[0].status, TrackStatus::Tracked);
    assert!((t[0].position[0] - 33.5).abs() < 0.1 && (t[0].position[1] - 31.5).abs() < 0.1);
    // 40x40 cannot hold a 51-pixel window at all.
    let small = analytic(40, 40, 0.0, 0.0);
    let mut ps = Pyramid::default();
    ps.rebuild(&small, 3);
    assert!(matches!(
        track(&ps, &ps, &[[20.0, 20.0]], None, &params),
        Err(TrackError::WindowLargerThanImage { window: 51, .. })
    ));
}

#[test]
fn the_error_is_the_mean_over_the_window_alone_at_every_window_size() {
    // A Gaussian blob centred on the point, and the next frame the same image 10 grey levels
    // brighter: by symmetry the offset pulls the window nowhere, so the track stays put and
    // its window differs by exactly 10 at each of its own pixels, whatever the window's side
    // (rows are padded to whole vectors inside the tracker; the padding must not count).
    let blob = |x: u32, y: u32, offset: f32| {
        let r2 = (x as f32 - 80.0).powi(2) + (y as f32 - 60.0).powi(2);
        image::Luma([(60.0 + 150.0 * (-r2 / 50.0).exp() + offset).round() as u8])
    };
    let prev = GrayImage::from_fn(160, 120, |x, y| blob(x, y, 0.0));
    let next = GrayImage::from_fn(160, 120, |x, y| blob(x, y, 10.0));
    let (pp, pn) = (Pyramid::new(&prev, 1), Pyramid::new(&next, 1));
    for window in [7u32, 9, 15, 17, 21, 23, 25, 31] {
        let params = KltParams {
            window,
            levels: 1,
            max_forward_backward: None,
            ..KltParams::default()
        };
        let t = track(&pp, &pn, &[[80.0, 60.0]], None, &params).unwrap()[0];
        assert_eq!(t.status, TrackStatus::Tracked, "window {window}");
        let moved = (t.position[0] - 80.0).hypot(t.position[1] - 60.0);
        assert!(moved < 1e-3, "window {window}: moved {moved}");
        assert!(
            (t.error - 10.0).abs() < 1e-3,
            "window {window}: error {} (expected 10)",
            t.error
        );
    }
}
