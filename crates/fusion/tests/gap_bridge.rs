//! The odometry's relative pose across a gap in its log (`ScaleEkf::open_gap` /
//! `close_gap`): its covariance is what the odometry's noise sums to over the gap (chi-square
//! consistent), it takes back the heading the VO lost inside the gap, and a jump no noise
//! explains (an odometry reset) is rejected.

use monocle_fusion::ekf::{GapBridge, ScaleEkf, VisualStep};
use monocle_fusion::planar::{wrap_angle, Planar};
use monocle_fusion::{FusionConfig, OdometryStep};
use nalgebra::Vector2;
use rand::{Rng, RngExt as _, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Metres per visual unit of the simulated VO.
const SCALE: f64 = 2.5;
/// Frames of the drive, and the gap's first and last frame.
const FRAMES: usize = 300;
const GAP: (usize, usize) = (100, 200);

fn gauss(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random_range(1e-300..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A vehicle driving 0.5 m per frame along an S-curve.
fn drive() -> Vec<Planar> {
    drive_turning(|k| 0.02 * (k as f64 * 0.05).sin())
}

/// A vehicle driving 0.5 m per frame, turning by `turn(k)` at step `k`.
fn drive_turning(turn: impl Fn(usize) -> f64) -> Vec<Planar> {
    let mut pose = Planar::new(0.0, 0.0, 0.0);
    let mut out = vec![pose];
    for k in 1..FRAMES {
        let turn = turn(k);
        let heading = pose.yaw + 0.5 * turn;
        pose.translation += 0.5 * Vector2::new(heading.cos(), heading.sin());
        pose.yaw += turn;
        out.push(pose);
    }
    out
}

/// Wheel odometry along `truth`: each step's distance with relative noise `distance`, its
/// heading change with a random walk of `rw` radians and a drift of `drift` radians per metre,
/// integrated as a pose log.
fn wheels(truth: &[Planar], distance: f64, rw: f64, drift: f64, rng: &mut impl Rng) -> Vec<Planar> {
    let mut pose = truth[0];
    let mut out = vec![pose];
    for w in truth.windows(2) {
        let local = w[0].local(&w[1]);
        let d = local.translation.norm() * (1.0 + distance * gauss(rng));
        let yaw = local.yaw + rw * gauss(rng) + drift * d;
        let heading = pose.yaw + 0.5 * yaw;
        pose.translation += d * Vector2::new(heading.cos(), heading.sin());
        pose.yaw += yaw;
        out.push(pose);
    }
    out
}

fn odometry_step(a: &Planar, b: &Planar) -> OdometryStep {
    let l = a.local(b);
    OdometryStep {
        distance: l.translation.norm().copysign(l.translation.x),
        yaw: Some(l.yaw),
    }
}

/// Runs the filter over the drive: the VO's steps exact but for `vision_yaw_error` added to
/// each heading change inside the gap, the odometry `odo` outside it, and across it, when
/// `bridge` is given, that relative pose. The final state and the bridge's fate.
fn run(
    truth: &[Planar],
    odo: &[Planar],
    vision_yaw_error: f64,
    bridge: Option<Planar>,
    config: &FusionConfig,
) -> (nalgebra::Vector4<f64>, GapBridge) {
    let mut ekf = ScaleEkf::new(Vector2::zeros());
    let mut fate = GapBridge::Unavailable;
    for k in 0..truth.len() - 1 {
        let inside = (GAP.0..GAP.1).contains(&k);
        if k == GAP.0 && bridge.is_some() {
            ekf.open_gap(config);
        }
        let local = truth[k].local(&truth[k + 1]);
        let visual = VisualStep {
            displacement: local.translation / SCALE,
            yaw: local.yaw + if inside { vision_yaw_error } else { 0.0 },
        };
        let odometry = (!inside).then(|| odometry_step(&odo[k], &odo[k + 1]));
        ekf.step(Some(visual), odometry, config);
        if k + 1 == GAP.1 {
            if let Some(motion) = bridge {
                fate = ekf.close_gap(&motion, config);
            }
        }
    }
    (ekf.state(), fate)
}

/// With an exact VO (its noise near zero in the filter), the relative pose across a 100-step
/// gap errs only by the odometry's noise, so its squared Mahalanobis distance under the
/// covariance the filter sums for it is chi-square with 3 degrees of freedom: over 60 runs,
/// whose heading drift rate is drawn from its own prior, the mean lies within the 95 % bounds.
#[test]
fn the_bridge_covariance_is_what_the_odometry_noise_sums_to() {
    let config = FusionConfig {
        vision_translation_noise: 1e-6,
        vision_rotation_noise_deg: 1e-6,
        scale_walk: 1e-9,
        // `wheels` has no encoder quantisation, and its vehicle is where the filter puts it.
        distance_floor: 1e-9,
        mounting_sigma: 0.0,
        ..FusionConfig::default()
    };
    let truth = drive();
    let runs = 60;
    let mut sum = 0.0;
    for seed in 0..runs {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let drift = config.yaw_drift_deg_per_m.to_radians() * gauss(&mut rng);
        let odo = wheels(
            &truth,
            config.distance_noise,
            config.yaw_noise_deg.to_radians(),
            drift,
            &mut rng,
        );
        let motion = odo[GAP.0].local(&odo[GAP.1]);
        match run(&truth, &odo, 0.0, Some(motion), &config).1 {
            GapBridge::Applied(chi2) => sum += chi2,
            other => panic!("seed {seed}: {other:?}"),
        }
    }
    let mean = sum / runs as f64;
    eprintln!("mean chi2 over {runs} gaps: {mean:.3}");
    // chi2(180) quantiles (Wilson–Hilferty) / 60.
    let (lo, hi) = (144.7 / 60.0, 219.0 / 60.0);
    assert!(
        mean > lo && mean < hi,
        "mean chi2 {mean} outside [{lo}, {hi}]"
    );
}

/// A VO that loses 0.01° per step inside the gap (1° over it, twice the heading error its
/// noise model allows there), odometry that measures the gap's relative pose well: the bridge
/// takes most of that heading back, and the position with it; without the bridge the filter can
/// only coast on vision.
#[test]
fn the_bridge_takes_back_the_heading_vision_lost_in_the_gap() {
    let config = FusionConfig {
        yaw_noise_deg: 0.01,
        yaw_drift_deg_per_m: 0.002,
        ..FusionConfig::default()
    };
    let truth = drive();
    let odo = truth.clone();
    let lost = 0.01f64.to_radians();
    let motion = odo[GAP.0].local(&odo[GAP.1]);
    let end = truth.last().unwrap();
    let error = |x: &nalgebra::Vector4<f64>| {
        (
            wrap_angle(x[2] - end.yaw).abs(),
            (Vector2::new(x[0], x[1]) - end.translation).norm(),
        )
    };
    let (coasting, fate) = run(&truth, &odo, lost, None, &config);
    assert_eq!(fate, GapBridge::Unavailable);
    let (bridged, fate) = run(&truth, &odo, lost, Some(motion), &config);
    assert!(matches!(fate, GapBridge::Applied(_)), "{fate:?}");
    let ((yaw_c, pos_c), (yaw_b, pos_b)) = (error(&coasting), error(&bridged));
    assert!(yaw_c > 0.9 * 100.0 * lost, "{yaw_c}");
    eprintln!("heading error {yaw_b} bridged, {yaw_c} coasting; position {pos_b} and {pos_c} m");
    assert!(
        yaw_b < 0.2 * yaw_c,
        "heading error {yaw_b} bridged, {yaw_c} coasting"
    );
    assert!(
        pos_b < 0.2 * pos_c,
        "position error {pos_b} bridged, {pos_c} coasting"
    );
}

/// An odometry that restarted from its origin inside the gap: its relative pose across the gap
/// is off by tens of metres, is rejected, and the state is the one that coasted through.
#[test]
fn a_jump_across_the_gap_is_rejected() {
    let config = FusionConfig::default();
    let truth = drive();
    let odo = truth.clone();
    let reset = Planar::new(-40.0, 3.0, 0.2);
    let (coasting, _) = run(&truth, &odo, 0.0, None, &config);
    let (after, fate) = run(&truth, &odo, 0.0, Some(reset), &config);
    assert!(
        matches!(fate, GapBridge::Rejected(c) if c > 100.0),
        "{fate:?}"
    );
    assert_eq!(after, coasting);
}

/// The odometry's point 1 m behind the point the filter takes for the vehicle (a camera ahead
/// of the rear axle, mounted as if at it), through a 90° turn inside the gap: the relative
/// position across the gap is then off by `(R(90°) − I)` times the lever, 1.4 m. Declaring the
/// mounting uncertain (`mounting_sigma` 1 m) lets that count for less, and the position after
/// the gap is nearer the truth than when the mounting is taken as exact.
#[test]
fn an_uncertain_mounting_weakens_the_relative_position_after_a_turn() {
    let quarter = std::f64::consts::FRAC_PI_2 / 40.0;
    let truth = drive_turning(|k| {
        if (130..170).contains(&k) {
            quarter
        } else {
            0.0
        }
    });
    let behind = |p: &Planar| Planar {
        translation: p.translation - Vector2::new(p.yaw.cos(), p.yaw.sin()),
        yaw: p.yaw,
    };
    let (a, b) = (behind(&truth[GAP.0]), behind(&truth[GAP.1]));
    let motion = a.local(&b);
    let error = |sigma: f64| {
        let config = FusionConfig {
            mounting_sigma: sigma,
            ..FusionConfig::default()
        };
        let (x, fate) = run(&truth, &truth, 0.0, Some(motion), &config);
        assert!(matches!(fate, GapBridge::Applied(_)), "{fate:?}");
        (Vector2::new(x[0], x[1]) - truth.last().unwrap().translation).norm()
    };
    let (exact, uncertain) = (error(0.0), error(1.0));
    eprintln!("position error {exact} m with the mounting taken as exact, {uncertain} m uncertain");
    assert!(uncertain < 0.5 * exact, "{uncertain} against {exact}");
}
