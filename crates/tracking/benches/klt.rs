//! Pyramid and KLT on two real KITTI frames (`$MONOCLE_DATA/kitti06_first51/images/00000{0,1}.png`),
//! 1500 points, 21x21 window, 4 levels; and the affine re-alignment of the tracked points
//! against their templates in the first frame. The points are written to
//! `target/bench-data/tracking/points.csv` so that `scripts/bench_opencv_tracking.py` times
//! OpenCV on the same frames and points in the same run.

use std::io::Write;
use std::path::PathBuf;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use monocle_features::{detect_strongest, ResponseParams};
use monocle_tracking::affine::{self, AffineParams, AffineScratch};
use monocle_tracking::{track_into, KltParams, Pyramid, TrackStatus};

fn frame(i: usize) -> (PathBuf, image::GrayImage) {
    let path = monocle_sim::data::data_root().join(format!("kitti06_first51/images/{i:06}.png"));
    let img = monocle_io::image_io::read_gray(&path)
        .unwrap_or_else(|e| panic!("the benchmark needs {}: {e}", path.display()));
    (path, img)
}

fn benches(c: &mut Criterion) {
    let (p0, a) = frame(0);
    let (p1, b) = frame(1);
    // 1500 points: the strongest Harris corners at least 5 px apart.
    let corners =
        detect_strongest(&a, None, &[], 1500, 5.0, 1e-5, &ResponseParams::default()).unwrap();
    let points: Vec<[f32; 2]> = corners.iter().map(|c| [c.x, c.y]).collect();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-data/tracking");
    let _ = std::fs::create_dir_all(&dir);
    if let Ok(mut f) = std::fs::File::create(dir.join("points.csv")) {
        let _ = writeln!(f, "# {}\n# {}", p0.display(), p1.display());
        for p in &points {
            let _ = writeln!(f, "{},{}", p[0], p[1]);
        }
    }
    let levels = 4;
    let (pa, pb) = (Pyramid::new(&a, levels), Pyramid::new(&b, levels));
    // OpenCV's defaults: 30 iterations or |δ|² ≤ 0.01, i.e. an update below 0.1 px.
    let no_fb = KltParams {
        window: 21,
        levels: levels as u32,
        max_iterations: 30,
        epsilon: std::env::var("KLT_EPS")
            .map(|v| v.parse().unwrap())
            .unwrap_or(0.1),
        max_forward_backward: None,
        ..KltParams::default()
    };
    let fb = KltParams {
        max_forward_backward: Some(1.0),
        ..no_fb
    };
    let mut out = Vec::new();
    track_into(&pa, &pb, &points, None, &no_fb, &mut out).unwrap();
    let ok = out
        .iter()
        .filter(|t| t.status == TrackStatus::Tracked)
        .count();
    track_into(&pa, &pb, &points, None, &fb, &mut out).unwrap();
    let ok_fb = out
        .iter()
        .filter(|t| t.status == TrackStatus::Tracked)
        .count();
    eprintln!(
        "{} points; tracked {ok} without and {ok_fb} with the forward-backward check",
        points.len()
    );

    let mut pyr = Pyramid::default();
    c.bench_function("pyramid_4_kitti", |bch| {
        bch.iter(|| pyr.rebuild(black_box(&a), levels))
    });
    c.bench_function("klt_1500_kitti", |bch| {
        bch.iter(|| track_into(&pa, &pb, &points, None, &no_fb, &mut out).unwrap())
    });
    c.bench_function("klt_fb_1500_kitti", |bch| {
        bch.iter(|| track_into(&pa, &pb, &points, None, &fb, &mut out).unwrap())
    });

    // The affine re-alignment the pipeline runs at keyframes: each point's template from
    // frame 0, aligned in frame 1 from where KLT put it (one thread; compare with
    // klt_1500_kitti, which uses every core).
    track_into(&pa, &pb, &points, None, &no_fb, &mut out).unwrap();
    // The pipeline's convergence threshold (tracking.realign_epsilon).
    let params = AffineParams {
        epsilon: 0.1,
        ..AffineParams::default()
    };
    let (l0, l1) = (&pa.levels()[0], &pb.levels()[0]);
    let mut patches = Vec::new();
    let mut starts = Vec::new();
    let mut patch = vec![0.0; affine::patch_len(params.window)];
    for (p, t) in points.iter().zip(&out) {
        if t.status == TrackStatus::Tracked
            && affine::sample_patch(l0, *p, params.window, &mut patch)
        {
            patches.extend_from_slice(&patch);
            starts.push(t.position);
        }
    }
    let n = patch.len();
    let mut scratch = AffineScratch::default();
    let align_all = |scratch: &mut AffineScratch| {
        patches
            .chunks_exact(n)
            .zip(&starts)
            .filter_map(|(patch, start)| {
                affine::align_affine(l1, patch, *start, affine::IDENTITY, &params, scratch)
            })
            .filter(|a| a.converged)
            .count()
    };
    eprintln!(
        "affine: {} of {} templates converged",
        align_all(&mut scratch),
        starts.len()
    );
    c.bench_function("affine_realign_kitti_1_thread", |bch| {
        bch.iter(|| black_box(align_all(&mut scratch)))
    });
}

criterion_group! {
    name = klt;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(klt);
