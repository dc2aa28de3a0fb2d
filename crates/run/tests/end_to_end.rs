//! The pipeline end to end: every sim motion against its exact ground truth, the real
//! sequences from `MONOCLE_DATA` against accuracy bars, determinism and bad input.

use std::path::PathBuf;
use std::sync::Arc;

use image::GrayImage;
use monocle_camera::{Camera, CameraModel, Distortion};
use monocle_datasets::{open_dataset, Dataset};
use monocle_eval::{absolute_trajectory_error, Alignment, TrajectoryError};
use monocle_io::trajectory::tum_string;
use monocle_pipeline::config::{BaSchedule, Realign};
use monocle_pipeline::{FrameStatus, PipelineConfig, PipelineError, VisualOdometry};
use monocle_run::{run_dataset, RunOutput};
use monocle_sim::{Motion, SimConfig, SimSequence};

fn run(ds: Arc<dyn Dataset>) -> (RunOutput, TrajectoryError) {
    run_aligned(ds, Alignment::Sim3)
}

/// [`run`] with a choice of alignment (a camera that only rotates has no scale to align).
fn run_aligned(ds: Arc<dyn Dataset>, align: Alignment) -> (RunOutput, TrajectoryError) {
    run_configured(ds, &PipelineConfig::default(), align)
}

/// A run of `config` over every frame of `ds`, and its error against the ground truth.
fn run_configured(
    ds: Arc<dyn Dataset>,
    config: &PipelineConfig,
    align: Alignment,
) -> (RunOutput, TrajectoryError) {
    let out = run_dataset(ds.clone(), 0..usize::MAX, config, |_, _, _| {}).unwrap();
    let gt = ds.ground_truth().expect("ground truth");
    let ate = absolute_trajectory_error(&out.poses(), gt, align).unwrap();
    (out, ate)
}

/// No re-initialisation, and the ATE within 0.3 % of the path's length.
fn assert_drive_accurate(what: &str, ds: &dyn Dataset, out: &RunOutput, ate: &TrajectoryError) {
    let length = path_length(ds);
    eprintln!(
        "{what}: ATE {:.4} over {length:.2} ({} re-inits)",
        ate.translation.rmse, out.reinitialisations
    );
    assert_eq!(out.reinitialisations, 0);
    assert!(
        ate.translation.rmse <= 0.003 * length,
        "ATE {}",
        ate.translation.rmse
    );
}

fn sim(motion: Motion, frames: usize) -> Arc<dyn Dataset> {
    Arc::new(
        SimSequence::new(&SimConfig {
            motion,
            frames,
            ..SimConfig::default()
        })
        .unwrap(),
    )
}

fn path_length(ds: &dyn Dataset) -> f64 {
    monocle_eval::path_length(ds.ground_truth().unwrap())
}

/// Every frame posed, no re-initialisation, and the Sim(3)-aligned ATE below `fraction` of
/// the path length (and the rotation error below `max_rot` rad).
fn check_motion(motion: Motion, fraction: f64, max_rot: f64) {
    let ds = sim(motion, 150);
    let (out, ate) = run(ds.clone());
    let length = path_length(&*ds);
    eprintln!(
        "{motion}: {} frames, {} tracked, {} re-inits, path {length:.2}, ATE {:.4} ({:.3} %), rot {:.5} rad",
        out.frames.len(),
        out.frames_tracked(),
        out.reinitialisations,
        ate.translation.rmse,
        100.0 * ate.translation.rmse / length.max(1e-12),
        ate.rotation.rmse
    );
    assert_eq!(out.trajectory.len(), 150, "every frame posed");
    assert_eq!(out.reinitialisations, 0);
    assert!(
        ate.translation.rmse <= fraction * length,
        "ATE {} over a {length} path",
        ate.translation.rmse
    );
    assert!(
        ate.rotation.rmse <= max_rot,
        "rotation RMSE {}",
        ate.rotation.rmse
    );
}

#[test]
fn forward_motion_is_recovered() {
    check_motion(Motion::Forward, 0.003, 0.005);
}

#[test]
fn sideways_motion_is_recovered() {
    check_motion(Motion::Sideways, 0.001, 0.005);
}

#[test]
fn stop_and_go_motion_is_recovered() {
    check_motion(Motion::StopAndGo, 0.002, 0.005);
}

#[test]
fn handheld_motion_is_recovered() {
    check_motion(Motion::Handheld, 0.002, 0.005);
}

/// A slow hand-held walk through a deep scene: the two-view baseline grows slowly. A bootstrap
/// that gave up on its reference after 30 frames started over seven times and had its map
/// only at frame 210 (90 of 300 frames tracked, ATE 0.99 m); one that keeps its reference
/// while the corners last initialises at frame 51 (ATE 0.14 m over a 25 m path).
#[test]
fn a_slow_start_keeps_its_reference_until_the_baseline_suffices() {
    let ds: Arc<dyn Dataset> = Arc::new(
        SimSequence::new(&SimConfig {
            motion: Motion::Handheld,
            frames: 300,
            width: 320,
            height: 240,
            ..SimConfig::default()
        })
        .unwrap(),
    );
    let (out, ate) = run(ds.clone());
    let length = path_length(&*ds);
    eprintln!(
        "slow start: {} of 300 tracked, ATE {:.4} over {length:.2}",
        out.frames_tracked(),
        ate.translation.rmse
    );
    assert!(
        out.frames_tracked() >= 200,
        "{} tracked",
        out.frames_tracked()
    );
    assert!(
        ate.translation.rmse <= 0.01 * length,
        "ATE {} over {length}",
        ate.translation.rmse
    );
}

/// Pure rotation has no baseline to triangulate from: the pipeline never initialises a map,
/// but tracks the rotation and keeps the camera in place.
#[test]
fn pure_rotation_is_tracked_without_a_map() {
    let ds = sim(Motion::Rotation, 150);
    let (out, ate) = run_aligned(ds, Alignment::Se3);
    eprintln!(
        "rotation: ATE {:.5}, rotation RMSE {:.5} rad",
        ate.translation.rmse, ate.rotation.rmse
    );
    assert_eq!(out.trajectory.len(), 150);
    assert!(out
        .frames
        .iter()
        .all(|f| f.status == FrameStatus::Bootstrapping));
    assert!(
        ate.rotation.rmse < 2e-3,
        "rotation RMSE {}",
        ate.rotation.rmse
    );
    let moved = out
        .poses()
        .iter()
        .map(|p| p.translation().norm())
        .fold(0.0, f64::max);
    assert!(
        moved < 1e-9,
        "a rotating camera stays in place, moved {moved}"
    );
}

#[test]
fn the_same_input_gives_the_same_trajectory_bit_for_bit() {
    let ds = sim(Motion::Handheld, 60);
    let config = PipelineConfig::default();
    let a = run_dataset(ds.clone(), 0..usize::MAX, &config, |_, _, _| {}).unwrap();
    let b = run_dataset(ds, 0..usize::MAX, &config, |_, _, _| {}).unwrap();
    assert_eq!(tum_string(&a.trajectory), tum_string(&b.trajectory));
    assert_eq!(a.landmarks, b.landmarks);
}

/// Bundle adjustment on its own thread (`ba.schedule = "background"`), applied at the next
/// keyframe: the same trajectory bit for bit on every run (it does not depend on thread
/// timing), and as accurate on a drive as the synchronous adjustment's bound.
#[test]
fn a_background_adjustment_is_deterministic_and_accurate() {
    let ds = sim(Motion::Forward, 100);
    let mut config = PipelineConfig::default();
    config.ba.schedule = BaSchedule::Background;
    let (a, ate) = run_configured(ds.clone(), &config, Alignment::Sim3);
    let (b, _) = run_configured(ds.clone(), &config, Alignment::Sim3);
    assert_eq!(tum_string(&a.trajectory), tum_string(&b.trajectory));
    assert_eq!(a.landmarks, b.landmarks);
    assert_drive_accurate("background BA", &*ds, &a, &ate);
}

/// The keyframe's adjustment at the start of the next frame (`ba.schedule = "next-frame"`),
/// or half on the keyframe and half there (`"split"`), is the same computation in the same
/// order as on the keyframe: the same trajectory and map bit for bit (only the time moves,
/// to the frame after each keyframe).
#[test]
fn an_adjustment_on_the_next_frame_or_split_gives_the_keyframes_result() {
    let ds = sim(Motion::Forward, 100);
    let config = PipelineConfig::default();
    let (a, _) = run_configured(ds.clone(), &config, Alignment::Sim3);
    for schedule in [BaSchedule::NextFrame, BaSchedule::Split] {
        let mut moved = config.clone();
        moved.ba.schedule = schedule;
        let (b, _) = run_configured(ds.clone(), &moved, Alignment::Sim3);
        assert_eq!(
            tum_string(&a.trajectory),
            tum_string(&b.trajectory),
            "{schedule:?}"
        );
        assert_eq!(a.landmarks, b.landmarks, "{schedule:?}");
    }
}

/// Re-aligned tracks (the default) give the same trajectory on every run. Whether they drift
/// less is checked on real frames (`kitti06_first51_meets_the_bar`): on this rendered drive,
/// with noise of one grey level, frame-to-frame tracks hardly drift (0.0030 against 0.0033 m
/// with the patient bootstrap; 0.0046 against 0.0026 before it).
#[test]
fn tracks_re_aligned_to_their_birth_patches_are_deterministic() {
    let ds = sim(Motion::Sideways, 100);
    let config = PipelineConfig::default();
    assert_eq!(config.tracking.realign, Realign::Candidates);
    let (a, ate) = run_configured(ds.clone(), &config, Alignment::Sim3);
    let (b, _) = run_configured(ds.clone(), &config, Alignment::Sim3);
    assert_eq!(tum_string(&a.trajectory), tum_string(&b.trajectory));
    assert_drive_accurate("re-aligned tracks", &*ds, &a, &ate);
}

/// The drive's frames and poses through a camera whose calibration puts a radial k1 of
/// `k1` on a lens that has none, with `config`; the ATE and the k1 the pipeline ended with.
fn drive_with_a_wrong_k1(ds: &dyn Dataset, k1: f64, config: &PipelineConfig) -> (f64, f64) {
    let truth = ds.camera();
    let wrong = Camera::new(
        truth.width(),
        truth.height(),
        truth.intrinsics(),
        Distortion::RadialTangential {
            k1,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
        },
    )
    .unwrap();
    let mut vo = VisualOdometry::new(wrong, config.clone()).unwrap();
    for i in 0..ds.len() {
        vo.process(&ds.frame(i).unwrap().image).unwrap();
    }
    vo.finish();
    let ate =
        absolute_trajectory_error(vo.trajectory(), ds.ground_truth().unwrap(), Alignment::Sim3)
            .unwrap();
    let k1 = match vo.camera().distortion() {
        Distortion::RadialTangential { k1, .. } => k1,
        Distortion::None => 0.0,
        other => panic!("{other:?}"),
    };
    (ate.translation.rmse, k1)
}

/// A calibration whose k1 is off by 0.01 (3 px at the image's corners) bends the drive
/// through its 80° turn; self-calibration finds the lens's k1 in the turn and keeps the drive
/// straight. Without a turn nothing is estimated, and an exact calibration is left alone.
#[test]
fn a_wrong_radial_coefficient_is_recalibrated_in_a_turn() {
    let ds = sim(Motion::Forward, 110);
    let config = PipelineConfig::default();
    assert!(config.ba.self_calibrate);
    let (with, k1) = drive_with_a_wrong_k1(&*ds, -0.01, &config);
    let mut off = config.clone();
    off.ba.self_calibrate = false;
    let (without, kept) = drive_with_a_wrong_k1(&*ds, -0.01, &off);
    eprintln!(
        "k1 -0.01 for 0: ATE {with:.4} with self-calibration (k1 {k1:.5}), {without:.4} without"
    );
    assert_eq!(kept, -0.01);
    assert!(k1.abs() < 0.003, "k1 {k1}");
    assert!(with < 0.5 * without, "{with} vs {without}");
    // Before the turn (frames 0–50) the window never spans 15°: the calibration stands.
    let straight: Arc<dyn Dataset> = sim(Motion::Forward, 45);
    let (_, k1) = drive_with_a_wrong_k1(&*straight, -0.01, &config);
    assert_eq!(k1, -0.01);
    // The exact calibration (k1 = 0) is kept: the window's estimate stays within 2 px.
    let (_, k1) = drive_with_a_wrong_k1(&*ds, 0.0, &config);
    assert_eq!(k1, 0.0);
}

#[test]
fn a_frame_of_the_wrong_size_is_an_error_not_a_panic() {
    let ds = sim(Motion::Forward, 2);
    let mut vo = VisualOdometry::new(ds.camera().clone(), PipelineConfig::default()).unwrap();
    vo.process(&ds.frame(0).unwrap().image).unwrap();
    let e = vo.process(&GrayImage::new(320, 240)).unwrap_err();
    assert!(
        matches!(e, PipelineError::ImageSize { index: 1, .. }),
        "{e}"
    );
    // Blank frames (nothing to track) are posed, not errors.
    for _ in 0..5 {
        let r = vo.process(&GrayImage::new(640, 480)).unwrap();
        assert_eq!(r.status, FrameStatus::Bootstrapping);
    }
    assert_eq!(vo.trajectory().len(), 6);
}

#[test]
fn an_invalid_config_is_refused() {
    let ds = sim(Motion::Forward, 1);
    let mut config = PipelineConfig::default();
    config.mapping.max_reprojection = f64::NAN;
    let e = VisualOdometry::new(ds.camera().clone(), config).unwrap_err();
    assert!(e.to_string().contains("mapping.max_reprojection"), "{e}");
}

/// The bars of the real sequences, metres: what the default config measures (seed 0) plus
/// 20 %; `docs/pipeline.md` has the figures.
const PARKING_BAR: f64 = 0.0725;
const KITTI06_BAR: f64 = 0.0152;
const KITTI00_BAR: f64 = 0.3125;
const VAMR_EX2_BAR: f64 = 0.00192;

fn data_dir() -> Option<PathBuf> {
    monocle_sim::data::test_data("")
}

/// Sim(3)-aligned ATE over every frame at most `bar` (20 % above what the default config
/// measured, seed 0), every frame posed, with the default config for every sequence.
/// Returns the ATE and the ground truth's own white noise as the estimate sees it
/// ([`monocle_eval::reference_noise`], from the ATE), `None` without the data.
fn check_real(name: &str, bar: f64) -> Option<(f64, f64)> {
    let dir = data_dir()?;
    let ds: Arc<dyn Dataset> = Arc::from(open_dataset(&dir.join(name)).unwrap());
    let n = ds.len();
    let (out, ate) = run(ds);
    eprintln!(
        "{name}: {} frames, {} tracked, {} re-inits, ATE {:.4} m",
        n,
        out.frames_tracked(),
        out.reinitialisations,
        ate.translation.rmse
    );
    assert_eq!(out.trajectory.len(), n);
    // The shared sequences revisit nothing: no loop may be closed in them.
    assert!(
        out.frames.iter().all(|f| f.loop_closure.is_none()),
        "{name}: a false loop"
    );
    assert!(
        ate.translation.rmse <= bar,
        "{name}: ATE {} > {bar}",
        ate.translation.rmse
    );
    let noise = ate.reference_noise.unwrap().sigma;
    eprintln!("{name}: the ground truth's own noise {noise:.5} m");
    Some((ate.translation.rmse, noise))
}

/// Parking is rendered: its ground truth is exact, and the noise estimate, made through our
/// own (imperfect) trajectory, finds none in it.
#[test]
fn parking_meets_the_bar() {
    if let Some((_, noise)) = check_real("parking", PARKING_BAR) {
        assert!(noise < 1e-4, "noise {noise} found in an exact ground truth");
    }
}

/// Also: its tracks re-aligned to their birth patches (the default) drift less than
/// frame-to-frame tracks alone (0.0127 against 0.0216 m when measured).
#[test]
fn kitti06_first51_meets_the_bar() {
    let Some((with, _)) = check_real("kitti06_first51", KITTI06_BAR) else {
        return;
    };
    let ds: Arc<dyn Dataset> =
        Arc::from(open_dataset(&data_dir().unwrap().join("kitti06_first51")).unwrap());
    let mut config = PipelineConfig::default();
    config.tracking.realign = Realign::Off;
    let (_, without) = run_configured(ds, &config, Alignment::Sim3);
    let without = without.translation.rmse;
    eprintln!("kitti06_first51 without re-alignment: ATE {without:.4} m");
    assert!(with <= 0.85 * without, "{with} vs {without}");
}

#[test]
fn kitti00_first200_meets_the_bar() {
    check_real("kitti00_first200", KITTI00_BAR);
}

#[test]
fn vamr_ex2_meets_the_bar() {
    // Its ground truth is PnP on twelve marker corners quantised to 0.5 px, which reproject
    // 0.54 px (RMS per axis) from its poses: the estimate sees that noise, about 1.5 mm, which
    // is nearly all of the ATE (`docs/pipeline.md`).
    if let Some((_, noise)) = check_real("vamr_ex2", VAMR_EX2_BAR) {
        assert!(noise > 0.0012, "noise {noise}");
    }
}

/// The fast preset (`configs/fast.toml`), seed 0, at or under the best peer's ATE on every
/// sequence (ORB-SLAM3, DSO: the figures in `../shared/data/README.md`), every frame posed.
#[test]
fn the_fast_preset_stays_at_or_under_the_best_peer() {
    let Some(dir) = data_dir() else {
        return;
    };
    let fast = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/fast.toml");
    let config = PipelineConfig::load(&fast).unwrap();
    for (name, best_peer) in [
        ("parking", 0.084),
        ("kitti06_first51", 0.028),
        ("kitti00_first200", 0.92),
        ("vamr_ex2", 0.0026),
    ] {
        let ds: Arc<dyn Dataset> = Arc::from(open_dataset(&dir.join(name)).unwrap());
        let n = ds.len();
        let (out, ate) = run_configured(ds, &config, Alignment::Sim3);
        let ate = ate.translation.rmse;
        eprintln!("{name}, fast preset: ATE {ate:.4} m");
        assert_eq!(out.trajectory.len(), n, "{name}");
        assert!(
            out.frames.iter().all(|f| f.loop_closure.is_none()),
            "{name}: a false loop"
        );
        assert!(ate <= best_peer, "{name}: ATE {ate} > {best_peer}");
    }
}

/// Distorted cameras go through the same pipeline: bearings and projections come from the
/// camera model.
#[test]
fn a_fisheye_camera_is_tracked() {
    let ds: Arc<dyn Dataset> = Arc::new(
        SimSequence::new(&SimConfig {
            motion: Motion::Handheld,
            frames: 100,
            camera: monocle_sim::CameraPreset::Fisheye,
            ..SimConfig::default()
        })
        .unwrap(),
    );
    let (out, ate) = run(ds.clone());
    assert_drive_accurate("fisheye", &*ds, &out, &ate);
}

/// A blackout (six blank frames) loses tracking; the pipeline re-initialises by itself,
/// poses every frame, and after the blackout tracks again with a trajectory whose shape
/// matches the ground truth.
#[test]
fn tracking_lost_in_a_blackout_recovers() {
    let seq = SimSequence::new(&SimConfig {
        motion: Motion::Forward,
        frames: 120,
        ..SimConfig::default()
    })
    .unwrap();
    let mut vo = VisualOdometry::new(seq.camera().clone(), PipelineConfig::default()).unwrap();
    let mut statuses = Vec::new();
    for i in 0..120 {
        let image = if (50..56).contains(&i) {
            GrayImage::new(640, 480)
        } else {
            seq.frame(i).unwrap().image
        };
        statuses.push(vo.process(&image).unwrap().status);
    }
    assert_eq!(vo.trajectory().len(), 120);
    assert!(vo.reinitialisations() >= 1, "{statuses:?}");
    assert!(
        statuses[50..56].contains(&FrameStatus::Lost),
        "{statuses:?}"
    );
    let first_tracked_after = (56..120).find(|&i| statuses[i] == FrameStatus::Tracked);
    assert!(first_tracked_after.is_some_and(|i| i < 80), "{statuses:?}");
    // The part after the re-initialisation on its own: a new map, so its own alignment.
    let start = first_tracked_after.unwrap();
    let gt = &seq.poses()[start..];
    let est = &vo.trajectory()[start..];
    let ate = absolute_trajectory_error(est, gt, Alignment::Sim3).unwrap();
    let length = monocle_eval::path_length(gt);
    eprintln!(
        "after the blackout (from frame {start}): ATE {:.4} over {length:.2}",
        ate.translation.rmse
    );
    assert!(
        ate.translation.rmse <= 0.005 * length,
        "ATE {}",
        ate.translation.rmse
    );
    assert!(vo
        .trajectory()
        .iter()
        .all(|p| p.translation().iter().all(|v| v.is_finite())));
    // The whole run under one alignment: the new map continues the old one (placed at the
    // extrapolated pose, scaled by the speed before the loss).
    assert_ate_within(
        vo.trajectory(),
        seq.poses(),
        0.015,
        "whole run with the blackout",
    );
}

/// The Sim(3)-aligned ATE of `poses` against `truth` is at most `fraction` of the path length.
fn assert_ate_within(
    poses: &[monocle_pipeline::WorldFromCamera],
    truth: &[monocle_pipeline::WorldFromCamera],
    fraction: f64,
    what: &str,
) {
    let ate = absolute_trajectory_error(poses, truth, Alignment::Sim3).unwrap();
    let length = monocle_eval::path_length(truth);
    eprintln!("{what}: ATE {:.4} over {length:.2}", ate.translation.rmse);
    assert!(
        ate.translation.rmse <= fraction * length,
        "{what}: ATE {}",
        ate.translation.rmse
    );
}

/// Once the map exists no frame keeps a placeholder pose: a bootstrap whose references are
/// replaced (they may wait only three frames) initialises late, and the frames before its last
/// reference are localised against the map afterwards. On a forward drive every pose is finite
/// and every translation from frame 1 on is non-zero and near the ground truth.
#[test]
fn no_frame_keeps_a_placeholder_pose_once_the_map_exists() {
    let seq = SimSequence::new(&SimConfig {
        motion: Motion::Forward,
        frames: 60,
        ..SimConfig::default()
    })
    .unwrap();
    let mut config = PipelineConfig::default();
    config.bootstrap.max_frames = 3;
    config.bootstrap.min_baseline_ratio = 0.04;
    config.bootstrap.baseline_ratio = 0.04;
    let mut vo = VisualOdometry::new(seq.camera().clone(), config).unwrap();
    let mut statuses = Vec::new();
    for i in 0..60 {
        statuses.push(vo.process(&seq.frame(i).unwrap().image).unwrap().status);
    }
    let initialised = statuses
        .iter()
        .position(|s| *s == FrameStatus::Initialised)
        .expect("initialised");
    eprintln!("initialised on frame {initialised}");
    assert!(initialised > 3, "a reference was replaced: {statuses:?}");
    let poses = vo.trajectory();
    assert!(poses
        .iter()
        .all(|p| p.translation().iter().all(|v| v.is_finite())));
    for (i, p) in poses.iter().enumerate().skip(1) {
        assert!(p.translation().norm() > 0.0, "frame {i} at the origin");
    }
    assert_ate_within(poses, seq.poses(), 0.0015, "late bootstrap");
}

/// A keyframe stays free for `ba.window − ba.fixed` adjustments. Its pose must come out of
/// each one a rigid motion: composing it with its own inverse doubled its rotation's departure
/// from orthonormality at every adjustment, so with 40 free keyframes the rounding errors grew
/// into sheared poses and a diverging map. Every rotation stays orthonormal to rounding, and
/// the drive is recovered as with the default window.
#[test]
fn a_long_free_window_keeps_every_rotation_orthonormal() {
    let seq = SimSequence::new(&SimConfig {
        motion: Motion::Sideways,
        frames: 200,
        width: 320,
        height: 240,
        ..SimConfig::default()
    })
    .unwrap();
    let mut config = PipelineConfig::default();
    config.ba.window = 45;
    config.ba.fixed = 5;
    let mut vo = VisualOdometry::new(seq.camera().clone(), config).unwrap();
    for i in 0..200 {
        vo.process(&seq.frame(i).unwrap().image).unwrap();
    }
    let poses = vo.trajectory();
    let worst = poses
        .iter()
        .map(|p| {
            let r = p.rotation().matrix();
            (r.transpose() * r - nalgebra::Matrix3::identity()).norm()
        })
        .fold(0.0f64, f64::max);
    eprintln!("largest departure from orthonormality: {worst:e}");
    assert!(
        worst < 1e-12,
        "a rotation departs from orthonormality by {worst:e}"
    );
    assert_ate_within(poses, seq.poses(), 0.003, "long window");
}
