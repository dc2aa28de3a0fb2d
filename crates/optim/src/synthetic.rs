//! Synthetic bundle-adjustment problems with known truth, for tests and benchmarks: a sliding
//! window of cameras moving sideways and forward past random points.

use monocle_camera::{CameraModel, Intrinsics, Pinhole};
use monocle_geometry::lie::so3_exp;
use monocle_geometry::CameraFromWorld;
use nalgebra::{Point2, Point3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{BundleProblem, Observation};

/// The pinhole camera of the synthetic problems (640x480, f = 400).
pub const K: Pinhole = Pinhole::new(Intrinsics {
    fx: 400.0,
    fy: 400.0,
    cx: 320.0,
    cy: 240.0,
});

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random());
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A sliding-window problem: `n_cams` cameras moving sideways and forward, `n_points` points
/// ahead, observations with `sigma` px noise; returns the problem at the truth and the truth.
pub fn window(
    seed: u64,
    n_cams: usize,
    n_points: usize,
    sigma: f64,
) -> (BundleProblem, Vec<CameraFromWorld>, Vec<Point3<f64>>) {
    window_with_tracks(seed, n_cams, n_points, sigma, usize::MAX)
}

/// As [`window`], but each point is observed only by a run of at most `track_len` consecutive
/// cameras starting at a random one, as tracked features are (e.g. 10 cameras, 1000 points
/// and runs of 5 give about 5000 observations).
pub fn window_with_tracks(
    seed: u64,
    n_cams: usize,
    n_points: usize,
    sigma: f64,
    track_len: usize,
) -> (BundleProblem, Vec<CameraFromWorld>, Vec<Point3<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cameras: Vec<CameraFromWorld> = (0..n_cams)
        .map(|i| {
            let wc = monocle_geometry::WorldFromCamera::from_parts(
                so3_exp(&Vector3::new(0.0, 0.02 * i as f64, 0.0)),
                Vector3::new(0.3 * i as f64, 0.0, 0.1 * i as f64),
            );
            wc.inverse()
        })
        .collect();
    let points: Vec<Point3<f64>> = (0..n_points)
        .map(|_| {
            Point3::new(
                rng.random_range(-6.0..9.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(5.0..20.0),
            )
        })
        .collect();
    let mut observations = Vec::new();
    for (j, x) in points.iter().enumerate() {
        let first = if track_len >= n_cams {
            0
        } else {
            rng.random_range(0..=n_cams - track_len)
        };
        for (i, c) in cameras
            .iter()
            .enumerate()
            .skip(first)
            .take(track_len.max(2))
        {
            let p = c.transform_point(x);
            if let Some((px, _)) = K.project_with_jacobian(&p) {
                if px.x >= 0.0 && px.x < 640.0 && px.y >= 0.0 && px.y < 480.0 {
                    observations.push(Observation {
                        camera: i,
                        point: j,
                        pixel: Point2::new(
                            px.x + sigma * gauss(&mut rng),
                            px.y + sigma * gauss(&mut rng),
                        ),
                    });
                }
            }
        }
    }
    let mut fixed = vec![false; n_cams];
    fixed[0] = true;
    fixed[1] = true;
    (
        BundleProblem {
            cameras: cameras.clone(),
            points: points.clone(),
            observations,
            fixed_cameras: fixed,
            fixed_points: vec![],
            prior: None,
        },
        cameras,
        points,
    )
}

/// Moves the free poses and all points away from the truth.
pub fn perturb(p: &mut BundleProblem, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for (i, c) in p.cameras.iter_mut().enumerate() {
        if p.fixed_cameras.get(i).copied().unwrap_or(false) {
            continue;
        }
        let dr =
            so3_exp(&(Vector3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)) * 0.005));
        let dt = Vector3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)) * 0.03;
        *c = CameraFromWorld::from_parts(dr * c.rotation(), c.translation() + dt);
    }
    for x in p.points.iter_mut() {
        *x += Vector3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)) * 0.1;
    }
}
