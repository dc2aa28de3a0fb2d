//! Resuming after a loss on the map of before it: a frame relocalised against a place seen
//! before the loss (`Memory::relocalise`: retrieval, then P3P on the place's landmarks)
//! becomes the first keyframe of a new window, its inlier tracks keypoints of those
//! landmarks, in the old map's world and scale. No new map is bootstrapped.

use std::time::Instant;

use monocle_map::Relocalisation;

use crate::context::Step;
use crate::frame::{FrameResult, Stage};
use crate::frontend::TrackChanges;
use crate::memory::Memory;

/// After a loss, frame `step.index` (whose bootstrap is still waiting) tried against the
/// places seen before the loss; relocalised, it resumes tracking on the old map
/// ([`resume`]) and `true` is returned. Timed as loop closure's.
pub(crate) fn try_resume(step: &mut Step, memory: &mut Memory, result: &mut FrameResult) -> bool {
    let t = Instant::now();
    let found = memory.relocalise(
        step.index,
        step.image,
        step.frontend,
        step.backend,
        step.config,
    );
    if let Some(r) = &found {
        resume(step, r, result);
    }
    step.times.loop_closure += t.elapsed();
    found.is_some()
}

/// Frame `step.index` resumes tracking on the landmarks `r` found (per one, the track that
/// sees it), at the pose found (the frame before at its own): the other tracks are dropped
/// and new candidates detected.
fn resume(step: &mut Step, r: &Relocalisation, result: &mut FrameResult) {
    let (index, backend) = (step.index, &mut *step.backend);
    backend.begin_map(index);
    backend.set_pose(index, r.world_from_camera);
    // The frame before was posed against the same place: with this one, the velocity that
    // predicts the next frame (the extrapolation over the loss may be far off).
    backend.set_pose(index - 1, r.previous);
    let tracks = step.frontend.tracks();
    let mut changes = TrackChanges::keep(vec![false; tracks.len()]);
    for &(track, position) in &r.landmarks {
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
    result.pose = r.world_from_camera;
    result.inliers = keypoints;
    result.keypoints = keypoints;
    result.candidates = tracks.len() - keypoints;
    result.keyframe = true;
    tracing::info!(frame = index, keypoints, "relocalised after the loss");
}
