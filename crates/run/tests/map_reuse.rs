//! A saved map reused: the loop drive is run once and its map saved (as bytes, read back),
//! then the same frames are run again from that map. The second run relocalises into the
//! saved map on its first frames, and every pose comes out in the saved map's frame, with
//! no alignment: within 0.1 % of the path of the first run's final poses, every frame. A
//! map extended by a run that drove further covers the new stretch too.

use monocle_camera::{Camera, Intrinsics};
use monocle_datasets::Dataset;
use monocle_eval::path_length;
use monocle_pipeline::{MapScope, PipelineConfig, PipelineError, SavedMap, VisualOdometry};
use monocle_sim::{Motion, SimConfig, SimSequence};

type Poses = Vec<monocle_pipeline::WorldFromCamera>;

/// The 300-frame loop drive, and its path's length.
fn loop_drive() -> (SimSequence, f64) {
    let seq = SimSequence::new(&SimConfig {
        motion: Motion::Loop,
        frames: 300,
        ..SimConfig::default()
    })
    .unwrap();
    let length = path_length(seq.ground_truth().unwrap());
    (seq, length)
}

/// Runs `seq` from `map` (if any); the final poses and the map the run would save.
fn run(seq: &SimSequence, map: Option<&SavedMap>) -> (Poses, SavedMap, VisualOdometry) {
    run_frames(seq, 0..seq.len(), map, MapScope::Run)
}

/// Runs `frames` of `seq` from `map` (if any); the final poses (the first frame's is the
/// first) and the map the run would save with `scope`.
fn run_frames(
    seq: &SimSequence,
    frames: std::ops::Range<usize>,
    map: Option<&SavedMap>,
    scope: MapScope,
) -> (Poses, SavedMap, VisualOdometry) {
    let mut vo = VisualOdometry::new(seq.camera().clone(), PipelineConfig::default()).unwrap();
    if let Some(map) = map {
        vo.load_map(map).unwrap();
    }
    for i in frames {
        vo.process(&seq.frame(i).unwrap().image).unwrap();
    }
    vo.finish();
    let poses = vo.final_trajectory();
    let saved = vo.saved_map(&poses, scope).unwrap();
    (poses, saved, vo)
}

#[test]
fn a_saved_map_gives_the_same_poses_in_its_frame() {
    let (seq, length) = loop_drive();
    let (first, saved, _) = run(&seq, None);
    let bytes = saved.to_bytes();
    let map = SavedMap::from_bytes(&bytes).unwrap();
    assert!(map.keyframes.len() > 10);

    let (second, _, vo) = run(&seq, Some(&map));
    let relocalised = vo.loops().iter().find(|l| l.relocalises);
    let (worst, at) = first
        .iter()
        .zip(&second)
        .map(|(a, b)| (a.centre() - b.centre()).norm())
        .zip(0..)
        .fold((0.0, 0), |w, d| if d.0 > w.0 { d } else { w });
    eprintln!(
        "map of {} keyframes ({} bytes); the second run relocalised at {:?}; worst pose {worst:.4} (frame {at}) over {length:.0} m",
        map.keyframes.len(),
        bytes.len(),
        relocalised.map(|l| (l.query_frame, l.match_frame))
    );
    // On its first frames, before any bootstrap (two frames must agree).
    assert!(relocalised.is_some_and(|l| l.query_frame <= 2));
    assert_eq!(vo.maps(), 1);
    assert!(worst <= 0.001 * length, "{worst} over {length} m");
}

/// A map of the first half of the drive, extended by a run of the whole drive from it, holds
/// the first map's keyframes as they were and the second half's in the same frame, and
/// nothing more of the first half (which the map already held): a third
/// run over the second half alone relocalises into it and poses that stretch where the
/// extending run did, with no alignment.
#[test]
fn an_extended_map_covers_the_stretch_it_was_extended_by() {
    let (seq, length) = loop_drive();
    let (_, first_half, _) = run_frames(&seq, 0..150, None, MapScope::Run);
    let (whole, extended, vo) = run_frames(&seq, 0..300, Some(&first_half), MapScope::Extended);
    assert_eq!(vo.maps(), 1);
    let n = first_half.keyframes.len();
    assert_eq!(extended.keyframes[..n], first_half.keyframes[..]);
    let added = &extended.keyframes[n..];
    let own = vo.saved_map(&whole, MapScope::Run).unwrap();
    // The saved map holds nothing before its first keyframe: the run's keyframes there (it
    // relocalises on its first frames) are new ground too.
    let mapped_from = first_half.keyframes[0].frame;
    let first_new = (added.iter().map(|k| k.frame))
        .filter(|&f| f > mapped_from)
        .min()
        .unwrap();
    eprintln!(
        "the run's {} keyframes, {} added from frame {first_new}",
        own.keyframes.len(),
        added.len()
    );
    assert!(added.iter().any(|k| k.frame >= 290));
    assert!((140..=160).contains(&first_new), "{first_new}");

    let map = SavedMap::from_bytes(&extended.to_bytes()).unwrap();
    let (second_half, _, vo) = run_frames(&seq, 200..300, Some(&map), MapScope::Run);
    let relocalised = vo.loops().iter().find(|l| l.relocalises);
    let worst = second_half
        .iter()
        .zip(&whole[200..])
        .map(|(a, b)| (a.centre() - b.centre()).norm())
        .fold(0.0, f64::max);
    eprintln!(
        "{n} keyframes extended by {}; frames 200..300 relocalised at {:?}; worst pose {worst:.4} over {length:.0} m",
        added.len(),
        relocalised.map(|l| (l.query_frame, l.match_frame))
    );
    assert!(relocalised.is_some_and(|l| l.match_frame >= 200));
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
