//! A saved map reused: the loop drive is run once and its map saved (as bytes, read back),
//! then the same frames are run again from that map. The second run relocalises into the
//! saved map at its first keyframes, and every pose comes out in the saved map's frame, with
//! no alignment: within 0.1 % of the path of the first run's final poses, every frame.

use monocle_camera::{Camera, Intrinsics};
use monocle_datasets::Dataset;
use monocle_eval::path_length;
use monocle_pipeline::{PipelineConfig, PipelineError, SavedMap, VisualOdometry};
use monocle_sim::{Motion, SimConfig, SimSequence};

/// Runs `seq` from `map` (if any); the final poses and the map the run would save.
fn run(
    seq: &SimSequence,
    map: Option<&SavedMap>,
) -> (
    Vec<monocle_pipeline::WorldFromCamera>,
    SavedMap,
    VisualOdometry,
) {
    let mut vo = VisualOdometry::new(seq.camera().clone(), PipelineConfig::default()).unwrap();
    if let Some(map) = map {
        vo.load_map(map).unwrap();
    }
    for i in 0..seq.len() {
        vo.process(&seq.frame(i).unwrap().image).unwrap();
    }
    vo.finish();
    let poses = vo.corrected_trajectory();
    let saved = vo.saved_map(&poses).unwrap();
    (poses, saved, vo)
}

#[test]
fn a_saved_map_gives_the_same_poses_in_its_frame() {
    let seq = SimSequence::new(&SimConfig {
        motion: Motion::Loop,
        frames: 300,
        ..SimConfig::default()
    })
    .unwrap();
    let length = path_length(seq.ground_truth().unwrap());
    let (first, saved, _) = run(&seq, None);
    let bytes = saved.to_bytes();
    let map = SavedMap::from_bytes(&bytes).unwrap();
    assert!(map.keyframes.len() > 10);

    let (second, _, vo) = run(&seq, Some(&map));
    let relocalised = vo.loops().iter().find(|l| l.relocalises);
    let worst = first
        .iter()
        .zip(&second)
        .map(|(a, b)| (a.centre() - b.centre()).norm())
        .fold(0.0, f64::max);
    eprintln!(
        "map of {} keyframes ({} bytes); the second run relocalised at {:?}; worst pose {worst:.4} over {length:.0} m",
        map.keyframes.len(),
        bytes.len(),
        relocalised.map(|l| (l.query_frame, l.match_frame))
    );
    assert!(relocalised.is_some_and(|l| l.query_frame <= 30));
    assert_eq!(vo.maps(), 1);
    assert!(worst <= 0.001 * length, "{worst} over {length} m");
}

#[test]
fn a_map_is_refused_for_another_camera_and_after_the_first_frame() {
    let map = SavedMap {
        camera: Camera::pinhole(
            640,
            480,
            Intrinsics::new(480.0, 480.0, 319.5, 239.5).unwrap(),
        )
        .unwrap()
        .identity(),
        ..SavedMap::default()
    };
    let other = Camera::pinhole(
        640,
        480,
        Intrinsics::new(481.0, 480.0, 319.5, 239.5).unwrap(),
    )
    .unwrap();
    let mut vo = VisualOdometry::new(other, PipelineConfig::default()).unwrap();
    let e = vo.load_map(&map).unwrap_err();
    assert!(matches!(e, PipelineError::MapRefused(_)));
    assert!(
        e.to_string().contains("fx 480") && e.to_string().contains("fx 481"),
        "{e}"
    );

    let same = Camera::pinhole(
        640,
        480,
        Intrinsics::new(480.0, 480.0, 319.5, 239.5).unwrap(),
    )
    .unwrap();
    let mut off = PipelineConfig::default();
    off.loop_closure.enabled = false;
    let mut vo = VisualOdometry::new(same.clone(), off).unwrap();
    assert!(vo
        .load_map(&map)
        .unwrap_err()
        .to_string()
        .contains("loop_closure"));
    let mut vo = VisualOdometry::new(same, PipelineConfig::default()).unwrap();
    vo.load_map(&map).unwrap();
    vo.process(&image::GrayImage::new(640, 480)).unwrap();
    assert!(vo.load_map(&map).is_err());
}
