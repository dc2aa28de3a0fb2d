//! Loop closure end to end, on the rendered loop drive (`Motion::Loop`: a circuit driven
//! twice, the second lap 1 m aside): the revisit is found at once, the corrected trajectory
//! beats the odometry alone by far, and until the first loop every pose is the odometry's,
//! bit for bit (loop closure only reads the odometry).

use std::sync::Arc;

use monocle_datasets::Dataset;
use monocle_eval::{absolute_trajectory_error, path_length, Alignment};
use monocle_pipeline::{FrameStatus, PipelineConfig};
use monocle_run::{run_dataset, RunOutput};
use monocle_sim::{Motion, SimConfig, SimSequence};

fn drive(frames: usize) -> Arc<dyn Dataset> {
    Arc::new(
        SimSequence::new(&SimConfig {
            motion: Motion::Loop,
            frames,
            ..SimConfig::default()
        })
        .unwrap(),
    )
}

fn run(ds: &Arc<dyn Dataset>, config: &PipelineConfig) -> (RunOutput, f64) {
    let out = run_dataset(ds.clone(), 0..usize::MAX, config, |_, _, _| {}).unwrap();
    let ate = absolute_trajectory_error(&out.poses(), ds.ground_truth().unwrap(), Alignment::Sim3)
        .unwrap()
        .translation
        .rmse;
    (out, ate)
}

#[test]
fn the_loop_drive_is_closed_on_its_revisit_and_corrected() {
    // 800 frames: a 200 m circuit driven twice.
    let frames = 800;
    let ds = drive(frames);
    let length = path_length(ds.ground_truth().unwrap());
    let (with, ate) = run(&ds, &PipelineConfig::default());
    let mut off = PipelineConfig::default();
    off.loop_closure.enabled = false;
    let (without, ate_off) = run(&ds, &off);
    let loops: Vec<_> = with
        .frames
        .iter()
        .filter_map(|f| f.loop_closure.as_ref())
        .collect();
    let first = loops.first().expect("a loop is found");
    eprintln!(
        "loop drive, {frames} frames, {length:.0} m: ATE {ate:.4} m with loop closure, {ate_off:.4} m without; {} loops, the first at frame {} to frame {}",
        loops.len(),
        first.edge.query_frame,
        first.edge.match_frame
    );
    // The second lap starts at frame `frames / 2`, where the first began.
    let revisit = frames / 2 + first.edge.match_frame;
    assert!(
        first.edge.query_frame <= revisit + 20,
        "found at {}",
        first.edge.query_frame
    );
    // Every loop joins the same stretch of road on the two laps: within 30 frames (15 m; a
    // camera sees the road ahead), never a place that only looks the same.
    for l in &loops {
        let lap = (l.edge.query_frame as i64 - l.edge.match_frame as i64 - frames as i64 / 2).abs();
        assert!(
            lap <= 30,
            "a loop from {} to {}",
            l.edge.query_frame,
            l.edge.match_frame
        );
    }
    assert!(ate <= 0.001 * length, "ATE {ate} over {length} m");
    assert!(ate <= 0.25 * ate_off, "ATE {ate} against {ate_off} without");
    assert!(without.frames.iter().all(|f| f.loop_closure.is_none()));
    assert_eq!(with.frames.len(), without.frames.len());
    let before = first.edge.query_frame;
    for (a, b) in with.frames[..before].iter().zip(&without.frames) {
        assert_eq!(a.pose, b.pose, "frame {}", a.index);
    }
}

/// A blackout of 40 frames in the first lap loses tracking: the map begun after it is tied
/// to the first one only by the extrapolation over the lost frames until the second lap
/// revisits the first map's places. That loop relocalises it: one map, one trajectory in
/// one frame and one scale, within 0.2 % of the path.
#[test]
fn a_blackout_is_relocalised_into_one_map() {
    let frames = 800;
    let ds: Arc<dyn Dataset> = Arc::new(
        SimSequence::new(&SimConfig {
            motion: Motion::Loop,
            frames,
            blackout: Some(100..140),
            ..SimConfig::default()
        })
        .unwrap(),
    );
    let length = path_length(ds.ground_truth().unwrap());
    let (out, ate) = run(&ds, &PipelineConfig::default());
    let relocalisations: Vec<_> = out
        .frames
        .iter()
        .filter_map(|f| f.loop_closure.as_ref())
        .filter(|l| l.edge.relocalises)
        .collect();
    eprintln!(
        "loop drive with a blackout, {frames} frames, {length:.0} m: ATE {ate:.4} m; {} re-initialisations, {} maps, relocalised at {:?}",
        out.reinitialisations,
        out.maps,
        relocalisations
            .iter()
            .map(|l| (l.edge.query_frame, l.edge.match_frame))
            .collect::<Vec<_>>()
    );
    assert!(out.reinitialisations >= 1);
    assert_eq!(out.maps, 1);
    assert!(!relocalisations.is_empty());
    assert_eq!(out.trajectory.len(), frames);
    assert!(ate <= 0.002 * length, "ATE {ate} over {length} m");
}

/// A blackout in the second lap, over road the first lap mapped: the first frames after it
/// are posed against the first lap's landmarks (retrieval, then P3P) and the odometry resumes
/// on them, in the old map's world and scale, instead of bootstrapping a new map.
#[test]
fn a_blackout_over_mapped_road_resumes_on_the_old_map() {
    let frames = 800;
    let blackout = 500..520;
    let ds: Arc<dyn Dataset> = Arc::new(
        SimSequence::new(&SimConfig {
            motion: Motion::Loop,
            frames,
            blackout: Some(blackout.clone()),
            ..SimConfig::default()
        })
        .unwrap(),
    );
    let length = path_length(ds.ground_truth().unwrap());
    let (out, ate) = run(&ds, &PipelineConfig::default());
    let resumed = out.frames[blackout.end..]
        .iter()
        .find(|f| f.status != FrameStatus::Bootstrapping)
        .unwrap();
    let relocalisation = resumed.loop_closure.as_ref().map(|l| l.edge);
    eprintln!(
        "loop drive with a blackout at {blackout:?}, {frames} frames, {length:.0} m: ATE {ate:.4} m; resumed at frame {} ({:?}), relocalised {:?}, {} maps",
        resumed.index,
        resumed.status,
        relocalisation.map(|e| (e.query_frame, e.match_frame, e.inliers)),
        out.maps
    );
    assert_eq!(resumed.status, FrameStatus::Initialised);
    assert!(resumed.index <= blackout.end + 3, "{}", resumed.index);
    let edge = relocalisation.expect("the resumed frame is linked to the place it saw");
    assert!(edge.relocalises);
    // The same stretch of road, one lap earlier (the second lap starts at `frames / 2`).
    let lap = (edge.query_frame as i64 - edge.match_frame as i64 - frames as i64 / 2).abs();
    assert!(
        lap <= 30,
        "relocalised from {} to {}",
        edge.query_frame,
        edge.match_frame
    );
    assert_eq!(out.maps, 1);
    assert!(ate <= 0.002 * length, "ATE {ate} over {length} m");
}
