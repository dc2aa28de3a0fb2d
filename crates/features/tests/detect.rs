use image::GrayImage;
use monocle_features::equalize::{clahe, equalize_histogram};
use monocle_features::{
    detect_grid, detect_strongest, DetectError, GridParams, Response, ResponseParams, Window,
};

/// A checkerboard of 20 px squares whose corners sit at (20.3 + 20 i, 20.6 + 20 j), rendered
/// with 8x8 supersampling so that the edges are anti-aliased.
fn checkerboard(w: u32, h: u32) -> (GrayImage, Vec<[f32; 2]>) {
    let (x0, y0, s) = (20.3f64, 20.6f64, 20.0f64);
    let img = GrayImage::from_fn(w, h, |x, y| {
        let mut acc = 0.0f64;
        for sy in 0..8 {
            for sx in 0..8 {
                // Pixel (x, y) covers [x − ½, x + ½].
                let px = x as f64 - 0.5 + (sx as f64 + 0.5) / 8.0;
                let py = y as f64 - 0.5 + (sy as f64 + 0.5) / 8.0;
                let (i, j) = (
                    ((px - x0) / s).floor() as i64,
                    ((py - y0) / s).floor() as i64,
                );
                acc += if (i + j).rem_euclid(2) == 0 {
                    200.0
                } else {
                    50.0
                };
            }
        }
        image::Luma([(acc / 64.0).round() as u8])
    });
    let mut corners = Vec::new();
    let mut cx = x0;
    while cx < w as f64 - 10.0 {
        let mut cy = y0;
        while cy < h as f64 - 10.0 {
            corners.push([cx as f32, cy as f32]);
            cy += s;
        }
        cx += s;
    }
    (img, corners)
}

#[test]
fn harris_corners_of_a_checkerboard_are_within_half_a_pixel() {
    let (img, truth) = checkerboard(240, 200);
    for response in [
        ResponseParams::default(),
        ResponseParams {
            response: Response::ShiTomasi,
            window: Window::Gaussian(1.2),
            ..ResponseParams::default()
        },
    ] {
        // The pattern's corners along the image border (x = 0.3, y = 0.6) are cut by the
        // border: compare corners at least 8 px inside.
        let inside =
            |c: &&monocle_features::Corner| c.x > 8.0 && c.y > 8.0 && c.x < 232.0 && c.y < 192.0;
        let found: Vec<_> = detect_strongest(&img, None, &[], 500, 8.0, 0.05, &response)
            .unwrap()
            .iter()
            .filter(inside)
            .copied()
            .collect();
        for c in &found {
            let d = truth
                .iter()
                .map(|t| ((c.x - t[0]).powi(2) + (c.y - t[1]).powi(2)).sqrt())
                .fold(f32::INFINITY, f32::min);
            assert!(
                d < 0.5,
                "{response:?}: spurious corner at ({}, {}), {d} px from any true one",
                c.x,
                c.y
            );
        }
        assert_eq!(
            found.len(),
            truth.len(),
            "{response:?}: {} corners for {} true ones",
            found.len(),
            truth.len()
        );
        for t in &truth {
            let d = found
                .iter()
                .map(|c| ((c.x - t[0]).powi(2) + (c.y - t[1]).powi(2)).sqrt())
                .fold(f32::INFINITY, f32::min);
            assert!(d < 0.5, "{response:?}: corner {t:?} found {d} px away");
        }
    }
}

fn sim_frame() -> GrayImage {
    let seq = monocle_sim::SimSequence::new(&monocle_sim::SimConfig {
        frames: 1,
        width: 320,
        height: 240,
        ..Default::default()
    })
    .unwrap();
    seq.render(0).unwrap()
}

#[test]
fn grid_detection_fills_every_textured_cell_and_respects_masks_and_distances() {
    let img = sim_frame();
    let params = GridParams {
        rows: 4,
        cols: 5,
        per_cell: 10,
        nms_radius: 6.0,
        min_distance: 10.0,
        ..GridParams::default()
    };
    let corners = detect_grid(&img, None, &[], &params).unwrap();
    for j in 0..4 {
        for i in 0..5 {
            // Subpixel refinement moves a corner by at most ½ px from the pixel that chose its cell.
            let inside = corners
                .iter()
                .filter(|c| {
                    (c.x.round() as u32 * 5 / 320) == i && (c.y.round() as u32 * 4 / 240) == j
                })
                .count();
            assert!(
                inside > 0 && inside <= 10,
                "cell ({i}, {j}) has {inside} corners"
            );
        }
    }
    for (k, a) in corners.iter().enumerate() {
        for b in &corners[k + 1..] {
            let d = ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt();
            assert!(d >= 6.0 - 1.0, "two corners {d} px apart");
        }
    }
    // Mask the left half; keep away from already tracked points.
    let mask = GrayImage::from_fn(320, 240, |x, _| {
        image::Luma([if x < 160 { 0 } else { 255 }])
    });
    let existing = [[200.0f32, 100.0f32], [250.0, 50.0]];
    let masked = detect_grid(&img, Some(&mask), &existing, &params).unwrap();
    assert!(!masked.is_empty());
    assert!(
        masked.iter().all(|c| c.x >= 159.5),
        "a corner in the masked half"
    );
    for e in existing {
        assert!(masked
            .iter()
            .all(|c| ((c.x - e[0]).powi(2) + (c.y - e[1]).powi(2)).sqrt() >= 9.0));
    }
    // A flat image gives nothing, not noise.
    let flat = GrayImage::from_pixel(64, 48, image::Luma([128]));
    assert!(detect_grid(&flat, None, &[], &params).unwrap().is_empty());
}

#[test]
fn bad_input_is_an_error() {
    let img = sim_frame();
    let small = GrayImage::new(10, 10);
    assert!(matches!(
        detect_grid(&img, Some(&small), &[], &GridParams::default()),
        Err(DetectError::MaskSize { .. })
    ));
    let bad = GridParams {
        rows: 0,
        ..GridParams::default()
    };
    assert!(matches!(
        detect_grid(&img, None, &[], &bad),
        Err(DetectError::InvalidParameter(_))
    ));
    let bad = GridParams {
        min_quality: f32::NAN,
        ..GridParams::default()
    };
    assert!(detect_grid(&img, None, &[], &bad).is_err());
    for smoothing in [f32::NAN, -1.0, 11.0, f32::INFINITY] {
        let bad = GridParams {
            response: ResponseParams {
                smoothing,
                ..ResponseParams::default()
            },
            ..GridParams::default()
        };
        assert!(
            matches!(
                detect_grid(&img, None, &[], &bad),
                Err(DetectError::InvalidParameter(m)) if m.contains("smoothing")
            ),
            "smoothing {smoothing}"
        );
    }
    // More cells than pixels: one-pixel cells, not a huge allocation.
    let huge = GridParams {
        rows: 100_000,
        cols: 100_000,
        ..GridParams::default()
    };
    assert!(!detect_grid(&img, None, &[], &huge).unwrap().is_empty());
    // Tiny images and NaN existing points do not panic.
    assert!(detect_grid(
        &GrayImage::new(3, 3),
        None,
        &[[f32::NAN, 1.0]],
        &GridParams::default()
    )
    .unwrap()
    .is_empty());
}

#[test]
fn equalisation_spreads_a_narrow_histogram() {
    let img = GrayImage::from_fn(128, 96, |x, y| image::Luma([100 + ((x + y) % 20) as u8]));
    let eq = equalize_histogram(&img);
    let (lo, hi) = (eq.iter().min().unwrap(), eq.iter().max().unwrap());
    assert!(*lo < 20 && *hi > 235, "{lo}..{hi}");
    // A high clip limit equalises each tile fully; a low one limits the contrast gain.
    let range = |g: &GrayImage| g.iter().max().unwrap() - g.iter().min().unwrap();
    let (strong, limited) = (clahe(&img, 4, 4, 40.0), clahe(&img, 4, 4, 2.0));
    assert!(range(&strong) > 200, "{}", range(&strong));
    assert!(
        range(&limited) < range(&strong) && range(&limited) > 19,
        "{}",
        range(&limited)
    );
    let c = strong;
    // Monotonic within a tile: brighter input stays brighter.
    assert!(
        c.get_pixel(10, 10)[0] <= c.get_pixel(11, 10)[0]
            || img.get_pixel(10, 10)[0] > img.get_pixel(11, 10)[0]
    );
}

/// A CLAHE grid finer than the image is clamped to one pixel per tile: no table per
/// requested tile (10⁵ × 10⁵ of them would be 2.5 TB), and the same result as that grid.
#[test]
fn clahe_clamps_a_grid_finer_than_the_image() {
    let img = GrayImage::from_fn(40, 30, |x, y| image::Luma([(x * 5 + y * 3) as u8]));
    assert_eq!(clahe(&img, 100_000, 100_000, 2.0), clahe(&img, 40, 30, 2.0));
}

#[test]
fn what_the_mask_hides_does_not_change_the_corners_elsewhere() {
    // A weakly textured frame (a quarter of its contrast) and, under the mask on the left, a
    // high-contrast checkerboard whose corners respond far more strongly than any of its own.
    let frame = sim_frame();
    let faint = GrayImage::from_fn(320, 240, |x, y| {
        image::Luma([96 + frame.get_pixel(x, y)[0] / 4])
    });
    let mut busy = faint.clone();
    for y in 60..180 {
        for x in 20..120 {
            let dark = ((x / 10) + (y / 10)) % 2 == 0;
            busy.put_pixel(x, y, image::Luma([if dark { 5 } else { 250 }]));
        }
    }
    let mask = GrayImage::from_fn(320, 240, |x, _| {
        image::Luma([if x < 160 { 0 } else { 255 }])
    });
    let params = GridParams {
        min_global_quality: 0.05,
        ..GridParams::default()
    };
    let a = detect_grid(&faint, Some(&mask), &[], &params).unwrap();
    let b = detect_grid(&busy, Some(&mask), &[], &params).unwrap();
    assert!(!a.is_empty());
    assert_eq!(a, b);
}

/// At a derivative scale of 1.4 px the detector ignores single-pixel specks (a rendering's
/// aliasing, sensor noise) that the raw 3x3 gradients take for corners, and still finds the
/// pattern's corners, within two pixels: an X-junction's gradients vanish at its centre, and
/// with the 3x3 summation window smaller than the smoothing the response peaks on a ring
/// about 1.2 px from it, the same offset at every corner of the pattern.
#[test]
fn the_derivative_scale_ignores_pixel_specks_and_keeps_the_corners() {
    let (mut img, truth) = checkerboard(240, 200);
    // Isolated dark or bright pixels inside the squares, 4 px apart and at least 5 px from
    // the squares' edges.
    let inner = |v: u32, origin: f32| ((v as f32 - origin).rem_euclid(20.0) - 10.0).abs() <= 5.0;
    for y in (0..200).step_by(4).filter(|&y| inner(y, 20.6)) {
        for x in (0..240).step_by(4).filter(|&x| inner(x, 20.3)) {
            let v = img.get_pixel(x, y).0[0];
            img.put_pixel(x, y, image::Luma([if v > 128 { 90 } else { 160 }]));
        }
    }
    let near_truth = |c: &monocle_features::Corner, tol: f32| {
        truth.iter().any(|t| (t[0] - c.x).hypot(t[1] - c.y) <= tol)
    };
    let inside =
        |c: &&monocle_features::Corner| c.x > 8.0 && c.y > 8.0 && c.x < 232.0 && c.y < 192.0;
    let detect = |smoothing: f32| {
        let response = ResponseParams {
            smoothing,
            ..ResponseParams::default()
        };
        detect_strongest(&img, None, &[], 400, 6.0, 0.01, &response).unwrap()
    };
    let raw = detect(0.0);
    let specks = raw
        .iter()
        .filter(inside)
        .filter(|c| !near_truth(c, 2.0))
        .count();
    assert!(
        specks > 50,
        "the raw gradients take specks for corners: {specks}"
    );
    let smoothed = detect(1.4);
    let found: Vec<_> = smoothed.iter().filter(inside).collect();
    let true_corners = truth
        .iter()
        .filter(|t| t[0] > 8.0 && t[1] > 8.0 && t[0] < 232.0 && t[1] < 192.0)
        .count();
    let far: Vec<_> = found.iter().filter(|c| !near_truth(c, 2.0)).collect();
    assert!(far.is_empty(), "{} of {}: {far:?}", far.len(), found.len());
    assert!(
        found.len() >= true_corners,
        "{} of {true_corners}",
        found.len()
    );
}
