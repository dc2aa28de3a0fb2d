//! Detection on a real KITTI frame (`$MONOCLE_DATA/kitti06_first51/images/000000.png`).
//! `scripts/bench_opencv_tracking.py` times OpenCV's `goodFeaturesToTrack(useHarrisDetector)`
//! on the same frame with the same settings in the same run.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use monocle_features::detect::{detect_grid_into, DetectWorkspace};
use monocle_features::{detect_strongest, GridParams, ResponseParams};

pub fn kitti_frame() -> image::GrayImage {
    let path = monocle_sim::data::data_root().join("kitti06_first51/images/000000.png");
    monocle_io::image_io::read_gray(&path)
        .unwrap_or_else(|e| panic!("the benchmark needs {}: {e}", path.display()))
}

fn benches(c: &mut Criterion) {
    let img = kitti_frame();
    let harris = ResponseParams::default();
    // OpenCV: goodFeaturesToTrack(img, 1500, 0.01, 7, blockSize=3, useHarrisDetector=True, k=0.04).
    let n = detect_strongest(&img, None, &[], 1500, 7.0, 0.01, &harris)
        .unwrap()
        .len();
    eprintln!("detect_strongest: {n} corners");
    c.bench_function("harris_strongest_1500_kitti", |b| {
        b.iter(|| black_box(detect_strongest(&img, None, &[], 1500, 7.0, 0.01, &harris).unwrap()))
    });
    let grid = GridParams {
        rows: 4,
        cols: 8,
        per_cell: 47,
        nms_radius: 7.0,
        min_distance: 7.0,
        ..GridParams::default()
    };
    let mut ws = DetectWorkspace::default();
    let mut out = Vec::new();
    detect_grid_into(&img, None, &[], &grid, &mut ws, &mut out).unwrap();
    eprintln!("detect_grid 4x8: {} corners", out.len());
    c.bench_function("harris_grid_4x8_kitti", |b| {
        b.iter(|| {
            out.clear();
            detect_grid_into(&img, None, &[], &grid, &mut ws, &mut out).unwrap();
            black_box(out.len())
        })
    });
    // The pipeline's detector: the same grid at its derivative scale (features.smoothing).
    let smoothed = GridParams {
        response: ResponseParams {
            smoothing: 1.4,
            ..ResponseParams::default()
        },
        ..grid
    };
    c.bench_function("harris_grid_4x8_smoothed_kitti", |b| {
        b.iter(|| {
            out.clear();
            detect_grid_into(&img, None, &[], &smoothed, &mut ws, &mut out).unwrap();
            black_box(out.len())
        })
    });
    let mut smooth_ws = monocle_features::smooth::SmoothWorkspace::default();
    let mut blurred = image::GrayImage::new(1, 1);
    c.bench_function("gaussian_1.4_kitti", |b| {
        b.iter(|| {
            monocle_features::smooth::gaussian_blur_into(&img, 1.4, &mut smooth_ws, &mut blurred);
            black_box(blurred.as_raw()[0])
        })
    });
    // The pipeline's equalisation: 8x8 tiles, clip limit 2 (features.clahe_*).
    c.bench_function("clahe_8x8_kitti", |b| {
        b.iter(|| black_box(monocle_features::equalize::clahe(&img, 8, 8, 2.0)))
    });
}

criterion_group! {
    name = detect;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(detect);
