//! Resuming after a loss on the map of before it: a frame relocalised against a place seen
//! before the loss (`Memory::relocalise`: retrieval, then P3P on the place's landmarks)
//! becomes the first keyframe of a new window, its inlier tracks keypoints of those
//! landmarks, in the old map's world and scale. No new map is bootstrapped.

use monocle_geometry::WorldFromCamera;
use nalgebra::Point3;

use crate::context::Step;
use crate::frame::{FrameResult, Stage};
use crate::frontend::TrackChanges;

/// Frame `step.index`, posed at `pose` (the one before at `previous`), resumes tracking on `landmarks` (per one, the track
/// that sees it and its position): the other tracks are dropped and new candidates detected.
pub(crate) fn resume(
    step: &mut Step,
    pose: WorldFromCamera,
    previous: WorldFromCamera,
    landmarks: &[(usize, Point3<f64>)],
    result: &mut FrameResult,
) {
    let (index, backend) = (step.index, &mut *step.backend);
    backend.begin_map(index);
    backend.set_pose(index, pose);
    // The frame before was posed against the same place: with this one, the velocity that
    // predicts the next frame (the extrapolation over the loss may be far off).
    backend.set_pose(index - 1, previous);
    let tracks = step.frontend.tracks();
    let mut changes = TrackChanges::keep(vec![false; tracks.len()]);
    for &(track, position) in landmarks {
        let landmark = backend.add_landmark(position, tracks.id[track]);
        changes.keep[track] = true;
        changes.promoted.push((track, landmark));
    }
    step.frontend.apply(&changes);
    let keypoints = step.frontend.tracks().count_landmarks();
    let cap = step.config.mapping.max_candidates;
    if let Err(e) = step.frontend.detect_candidates(step.image, index, cap) {
        result.fail(Stage::Detection, &e);
    }
    // A window of this keyframe alone.
    step.backend.start_window(Vec::new(), keypoints);
    let tracks = step.frontend.tracks();
    step.backend.record_keyframe(index, tracks, &step.config.ba);
    result.pose = pose;
    result.inliers = keypoints;
    result.keypoints = keypoints;
    result.candidates = tracks.len() - keypoints;
    result.keyframe = true;
    tracing::info!(frame = index, keypoints, "relocalised after the loss");
}
