//! The filter on synthetic increments: exact recovery without noise, consistency (NEES
//! within the chi-square bounds) with noise drawn from its own models, and graceful
//! behaviour through gaps, re-initialisations and biased odometry.

#![allow(clippy::single_range_in_vec_init)]

use monocle_fusion::planar::Planar;
use monocle_fusion::simulate::{simulate_wheel_odometry, vehicle_poses, WheelNoise};
use monocle_fusion::{fuse, FusionConfig, OdometryLog, OdometryStep, StepSource, VisualFrame};
use monocle_geometry::WorldFromCamera;
use nalgebra::{Rotation3, Vector3};
use rand::{RngExt as _, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A drive of `n` frames along a gentle S-curve with a hill, as camera poses (metres, world =
/// the first camera, default mounting), `step` metres per frame.
fn drive(n: usize, step: f64) -> Vec<WorldFromCamera> {
    let config = FusionConfig::default();
    let (r_vc, t_vc) = (config.vehicle_from_camera(), config.camera_in_vehicle());
    let (mut x, mut y, mut yaw) = (0.0f64, 0.0f64, 0.0f64);
    (0..n)
        .map(|k| {
            if k > 0 {
                // Arcs between frames: the chord follows the mean heading.
                let turn = 0.02 * (k as f64 * 0.05).sin();
                x += step * (yaw + 0.5 * turn).cos();
                y += step * (yaw + 0.5 * turn).sin();
                yaw += turn;
            }
            let z = 0.5 * (k as f64 * 0.02).sin();
            let r_wv = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
            let r_wc = r_wv * r_vc;
            let c_w = r_wv * t_vc + Vector3::new(x, y, z);
            WorldFromCamera::from_parts(r_vc.inverse() * r_wc, r_vc.inverse() * (c_w - t_vc))
        })
        .collect()
}

/// Odometry steps between consecutive vehicle poses.
fn steps_of(poses: &[Planar]) -> Vec<Option<OdometryStep>> {
    poses
        .windows(2)
        .map(|w| {
            let l = w[0].local(&w[1]);
            Some(OdometryStep {
                distance: l.translation.norm().copysign(l.translation.x),
                yaw: Some(l.yaw),
            })
        })
        .collect()
}

fn scaled(poses: &[WorldFromCamera], s: f64) -> Vec<WorldFromCamera> {
    poses
        .iter()
        .map(|p| WorldFromCamera::from_parts(*p.rotation(), p.translation() * s))
        .collect()
}

/// The largest position error outside the frames of `skip` (the metre driven before a scale
/// is known, whose height is added only once it is).
fn max_error(a: &[WorldFromCamera], b: &[WorldFromCamera], skip: &[std::ops::Range<usize>]) -> f64 {
    a.iter()
        .zip(b)
        .enumerate()
        .filter(|(k, _)| !skip.iter().any(|r| r.contains(k)))
        .map(|(_, (p, q))| (p.translation() - q.translation()).norm())
        .fold(0.0, f64::max)
}

#[test]
fn noise_free_increments_give_the_metric_trajectory() {
    let truth = drive(300, 0.5);
    let config = FusionConfig::default();
    let odometry = steps_of(&vehicle_poses(&truth, &config));
    let visual = scaled(&truth, 0.3);
    let frames = vec![VisualFrame::Posed; truth.len()];
    let out = fuse(&visual, &frames, &odometry, &[], &config).unwrap();
    let e = max_error(&out.poses, &truth, &[0..2]);
    assert!(e < 1e-9, "{e}");
    let (s, _) = out.scale.last().unwrap().unwrap();
    assert!((s - 1.0 / 0.3).abs() < 1e-9, "scale {s}");
    assert!(out.sources[10..].iter().all(|s| *s == StepSource::Fused));
}

/// Over many seeded runs with noise drawn from the filter's own models, the normalised
/// estimation error squared of the final state averages within the 95 % chi-square bounds.
#[test]
fn the_filter_is_consistent() {
    let truth = drive(200, 0.5);
    let mut config = FusionConfig {
        yaw_drift_deg_per_m: 1e-9,
        scale_walk: 1e-9,
        ..FusionConfig::default()
    };
    config.init_distance = 1.0;
    let vehicle = vehicle_poses(&truth, &config);
    let s_true = 0.4;
    let runs = 60;
    let mut nees_sum = 0.0;
    for seed in 0..runs {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = WheelNoise {
            drift_deg_per_m: 0.0,
            ..WheelNoise::default()
        };
        let odo = simulate_wheel_odometry(&truth, &config, &noise, &mut rng);
        let odometry = steps_of(&odo);
        // The VO: each camera increment, in visual units, with the filter's visual noise.
        let mut visual = vec![WorldFromCamera::from_parts(
            *truth[0].rotation(),
            Vector3::zeros(),
        )];
        let r_vc = config.vehicle_from_camera();
        let mut gauss = || {
            let u1: f64 = rng.random_range(1e-300..1.0);
            let u2: f64 = rng.random();
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let mut yaw_error = 0.0;
        for k in 1..truth.len() {
            // The true step in W's axes, in visual units, with noise in the ground plane; a VO
            // whose heading is off moves along its wrong heading.
            let d_w = r_vc * (truth[k].translation() - truth[k - 1].translation()) * s_true;
            let sigma = config.vision_translation_noise * d_w.norm();
            let noise_w = Vector3::new(sigma * gauss(), sigma * gauss(), 0.0);
            let heading_error = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw_error);
            let t =
                visual[k - 1].translation() + r_vc.inverse() * (heading_error * (d_w + noise_w));
            yaw_error += config.vision_rotation_noise_deg.to_radians() * gauss();
            let r = r_vc.inverse()
                * Rotation3::from_axis_angle(&Vector3::z_axis(), yaw_error)
                * r_vc
                * truth[k].rotation();
            visual.push(WorldFromCamera::from_parts(r, t));
        }
        let frames = vec![VisualFrame::Posed; truth.len()];
        let out = fuse(&visual, &frames, &odometry, &[], &config).unwrap();
        let ekf_final = out.state.unwrap();
        let v = vehicle.last().unwrap();
        let e = nalgebra::Vector4::new(
            ekf_final.0[0] - v.translation.x,
            ekf_final.0[1] - v.translation.y,
            monocle_fusion::planar::wrap_angle(ekf_final.0[2] - v.yaw),
            ekf_final.0[3] - (1.0 / s_true).ln(),
        );
        let nees = e.dot(&(ekf_final.1.try_inverse().unwrap() * e));
        if std::env::var("NEES_DEBUG").is_ok() {
            eprintln!(
                "NEES {nees:.2} {:?}",
                (0..4)
                    .map(|i| e[i] * e[i] / ekf_final.1[(i, i)])
                    .collect::<Vec<_>>()
            );
        }
        nees_sum += nees;
    }
    let mean = nees_sum / runs as f64;
    // 95 % bounds of the mean of 60 chi-square(4) draws: chi2(240) quantiles / 60.
    let (lo, hi) = (198.0 / 60.0, 284.0 / 60.0);
    assert!(
        mean > lo && mean < hi,
        "mean NEES {mean} outside [{lo}, {hi}]"
    );
}

#[test]
fn gaps_reinitialisations_and_biased_odometry_degrade_gracefully() {
    let truth = drive(300, 0.5);
    let config = FusionConfig::default();
    let vehicle = vehicle_poses(&truth, &config);
    let mut odometry = steps_of(&vehicle);
    let visual = scaled(&truth, 0.3);
    let mut frames = vec![VisualFrame::Posed; truth.len()];
    // A 30 % outage in the middle: the filter coasts on vision with the scale it has.
    for s in odometry.iter_mut().take(200).skip(110) {
        *s = None;
    }
    let out = fuse(&visual, &frames, &odometry, &[], &config).unwrap();
    let e = max_error(&out.poses, &truth, &[0..2]);
    assert!(e < 1e-9, "{e}");
    assert!(out.sources[150] == StepSource::Vision);
    // A re-initialisation: the second half's VO has another scale.
    let mut two_scales = scaled(&truth, 0.3);
    let offset = two_scales[149].translation() - truth[149].translation() * 2.0;
    for (k, p) in two_scales.iter_mut().enumerate().skip(150) {
        *p = WorldFromCamera::from_parts(
            *truth[k].rotation(),
            truth[k].translation() * 2.0 + offset,
        );
    }
    frames[150] = VisualFrame::NewScale;
    let odometry = steps_of(&vehicle);
    let out = fuse(&two_scales, &frames, &odometry, &[], &config).unwrap();
    // The step into the new map has no visual increment: it is driven on odometry, which is
    // planar, so that one step's climb (under 1 cm here) is all that is lost.
    let e = max_error(&out.poses, &truth, &[0..2, 150..152]);
    assert!(e < 0.011, "{e}");
    assert!(out.sources[149] == StepSource::Odometry);
    let (s, _) = out.scale.last().unwrap().unwrap();
    assert!((s - 0.5).abs() < 1e-6, "{s}");
    // Odometry biased by 5 %: the output is 5 % too long, no worse.
    let biased: Vec<_> = steps_of(&vehicle)
        .into_iter()
        .map(|s| {
            s.map(|s| OdometryStep {
                distance: s.distance * 1.05,
                ..s
            })
        })
        .collect();
    let frames = vec![VisualFrame::Posed; truth.len()];
    let out = fuse(&visual, &frames, &biased, &[], &config).unwrap();
    let last =
        out.poses.last().unwrap().translation().norm() / truth.last().unwrap().translation().norm();
    assert!((last - 1.05).abs() < 0.005, "{last}");
}

#[test]
fn logs_and_frames_that_do_not_fit_are_errors() {
    let truth = drive(10, 0.5);
    let frames = vec![VisualFrame::Posed; 10];
    let e = fuse(&truth, &frames, &[], &[], &FusionConfig::default()).unwrap_err();
    assert!(e.to_string().contains("odometry steps"), "{e}");
    let log = OdometryLog::parse("o.csv", "timestamp,x,y,yaw\n0,0,0,0\n9,4.5,0,0\n").unwrap();
    let times: Vec<f64> = (0..10).map(f64::from).collect();
    let steps = log.steps(&times, None).unwrap();
    assert!(fuse(&truth, &frames, &steps, &[], &FusionConfig::default()).is_ok());
}
