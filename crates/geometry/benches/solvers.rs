//! Geometry benchmarks on fixed synthetic correspondences (f = 500 px, 0.5 px noise, 20 %
//! outliers). The correspondences are also written to `target/bench-data/geometry/` so that
//! `scripts/bench_opencv_geometry.py` times OpenCV on exactly the same data in the same run.

use std::io::Write;
use std::path::PathBuf;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use monocle_camera::{Intrinsics, Pinhole};
use monocle_geometry::estimators::{estimate_relative_pose, solve_pnp_ransac, EssentialEstimator};
use monocle_geometry::lie::so3_exp;
use monocle_geometry::ransac::{ransac, RansacParams};
use monocle_geometry::refine::{refine_pose, RefineParams};
use monocle_geometry::triangulate::{triangulate_linear, triangulate_midpoint};
use monocle_geometry::{CameraFromCamera, CameraFromWorld};
use nalgebra::{Point2, Point3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const F: f64 = 500.0;
const CX: f64 = 320.0;
const CY: f64 = 240.0;

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random());
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Pixel noise σ (px): about what KLT reaches on real frames.
const NOISE: f64 = 0.5;

fn pixel(p: &Point3<f64>, rng: &mut ChaCha8Rng) -> Point2<f64> {
    Point2::new(
        F * p.x / p.z + CX + NOISE * gauss(rng),
        F * p.y / p.z + CY + NOISE * gauss(rng),
    )
}

fn bearing(px: &Point2<f64>) -> Vector3<f64> {
    Vector3::new((px.x - CX) / F, (px.y - CY) / F, 1.0).normalize()
}

fn random_pixel(rng: &mut ChaCha8Rng) -> Point2<f64> {
    Point2::new(rng.random_range(0.0..640.0), rng.random_range(0.0..480.0))
}

struct Data {
    x1: Vec<Point2<f64>>,
    x2: Vec<Point2<f64>>,
    world: Vec<Point3<f64>>,
    x3: Vec<Point2<f64>>,
    second_from_first: CameraFromCamera,
    camera_from_world: CameraFromWorld,
}

fn data() -> Data {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let second_from_first = CameraFromCamera::from_parts(
        so3_exp(&Vector3::new(0.02, -0.08, 0.01)),
        Vector3::new(-0.9, 0.05, 0.3),
    );
    let camera_from_world = CameraFromWorld::from_parts(
        so3_exp(&Vector3::new(-0.05, 0.3, 0.02)),
        Vector3::new(0.5, -0.2, 1.0),
    );
    let (mut x1, mut x2, mut world, mut x3) = (vec![], vec![], vec![], vec![]);
    while x1.len() < 500 {
        let p = Point3::new(
            rng.random_range(-6.0..6.0),
            rng.random_range(-4.0..4.0),
            rng.random_range(4.0..25.0),
        );
        let q = second_from_first.transform_point(&p);
        if q.z < 1.0 {
            continue;
        }
        let (a, b) = (pixel(&p, &mut rng), pixel(&q, &mut rng));
        let outlier = x1.len() % 5 == 0;
        x1.push(a);
        x2.push(if outlier { random_pixel(&mut rng) } else { b });
        let w = camera_from_world.inverse().transform_point(&p);
        world.push(w);
        x3.push(if outlier {
            random_pixel(&mut rng)
        } else {
            pixel(&p, &mut rng)
        });
    }
    Data {
        x1,
        x2,
        world,
        x3,
        second_from_first,
        camera_from_world,
    }
}

fn write_csv(d: &Data) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-data/geometry");
    let _ = std::fs::create_dir_all(&dir);
    if let Ok(mut f) = std::fs::File::create(dir.join("essential.csv")) {
        for (a, b) in d.x1.iter().zip(&d.x2) {
            let _ = writeln!(f, "{},{},{},{}", a.x, a.y, b.x, b.y);
        }
    }
    if let Ok(mut f) = std::fs::File::create(dir.join("pnp.csv")) {
        for (w, p) in d.world.iter().zip(&d.x3) {
            let _ = writeln!(f, "{},{},{},{},{}", w.x, w.y, w.z, p.x, p.y);
        }
    }
    if let Ok(mut f) = std::fs::File::create(dir.join("camera.csv")) {
        let _ = writeln!(f, "{F},{CX},{CY}");
    }
}

fn benches(c: &mut Criterion) {
    let d = data();
    write_csv(&d);
    let f1: Vec<_> = d.x1.iter().map(bearing).collect();
    let f2: Vec<_> = d.x2.iter().map(bearing).collect();
    let f3: Vec<_> = d.x3.iter().map(bearing).collect();
    // The settings OpenCV is timed with: threshold 1 px, confidence 0.999, at most 1000 iterations.
    let essential = RansacParams {
        threshold: 1.0,
        confidence: 0.999,
        max_iterations: 1000,
        min_iterations: 1,
        local_optimisation: true,
    };
    let pnp = RansacParams {
        threshold: 2.0,
        confidence: 0.999,
        max_iterations: 1000,
        min_iterations: 1,
        local_optimisation: true,
    };

    let check = estimate_relative_pose(&f1, &f2, F, &essential, &mut ChaCha8Rng::seed_from_u64(1))
        .expect("relative pose");
    let rot_err = monocle_geometry::lie::so3_log(
        &(check.second_from_first.rotation().inverse() * d.second_from_first.rotation()),
    )
    .norm();
    eprintln!(
        "essential: {} inliers, rotation error {:.2e} rad",
        check.num_inliers, rot_err
    );
    let check =
        solve_pnp_ransac(&f3, &d.world, F, &pnp, &mut ChaCha8Rng::seed_from_u64(1)).expect("pnp");
    eprintln!(
        "pnp: {} inliers, centre error {:.2e}",
        check.num_inliers,
        (check.camera_from_world.centre() - d.camera_from_world.centre()).norm()
    );

    c.bench_function("essential_ransac_500", |b| {
        b.iter(|| {
            let est = EssentialEstimator {
                f1: &f1,
                f2: &f2,
                focal: F,
            };
            black_box(ransac(&est, &essential, &mut ChaCha8Rng::seed_from_u64(1)).unwrap())
        })
    });
    c.bench_function("relative_pose_500", |b| {
        b.iter(|| {
            black_box(
                estimate_relative_pose(&f1, &f2, F, &essential, &mut ChaCha8Rng::seed_from_u64(1))
                    .unwrap(),
            )
        })
    });
    c.bench_function("p3p_ransac_500", |b| {
        b.iter(|| {
            black_box(
                solve_pnp_ransac(&f3, &d.world, F, &pnp, &mut ChaCha8Rng::seed_from_u64(1))
                    .unwrap(),
            )
        })
    });

    let cams = [
        CameraFromWorld::identity(),
        d.second_from_first
            .cast::<monocle_geometry::Camera, monocle_geometry::World>(),
    ];
    let pts: Vec<Point3<f64>> = (0..1000)
        .map(|i| {
            Point3::new(
                (i % 40) as f64 * 0.3 - 6.0,
                (i / 40) as f64 * 0.3 - 3.5,
                5.0 + (i % 7) as f64,
            )
        })
        .collect();
    let rays: Vec<(Vector3<f64>, Vector3<f64>)> = pts
        .iter()
        .map(|p| {
            (
                p.coords.normalize(),
                cams[1].transform_point(p).coords.normalize(),
            )
        })
        .collect();
    c.bench_function("triangulate_linear_1000", |b| {
        b.iter(|| {
            for (a, r) in &rays {
                black_box(triangulate_linear(&cams, &[*a, *r]).unwrap());
            }
        })
    });
    c.bench_function("triangulate_midpoint_1000", |b| {
        b.iter(|| {
            for (a, r) in &rays {
                black_box(triangulate_midpoint(&cams[0], a, &cams[1], r).unwrap());
            }
        })
    });

    let k = Pinhole::new(Intrinsics {
        fx: F,
        fy: F,
        cx: CX,
        cy: CY,
    });
    let inl: Vec<usize> = (0..500).filter(|i| i % 5 != 0).take(300).collect();
    let w: Vec<_> = inl.iter().map(|&i| d.world[i]).collect();
    let px: Vec<_> = inl.iter().map(|&i| d.x3[i]).collect();
    let start = CameraFromWorld::from_parts(
        so3_exp(&Vector3::new(0.01, -0.01, 0.005)) * d.camera_from_world.rotation(),
        d.camera_from_world.translation() + Vector3::new(0.05, 0.02, -0.05),
    );
    let params = RefineParams {
        huber: Some(2.0),
        max_iterations: 10,
    };
    c.bench_function("refine_pose_300", |b| {
        b.iter(|| black_box(refine_pose(&k, &w, &px, &start, &params).unwrap()))
    });
}

criterion_group! {
    name = geometry;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(3));
    targets = benches
}
criterion_main!(geometry);
