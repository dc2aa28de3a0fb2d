//! Resuming after a loss on the map of before it, or starting on a saved map: a frame
//! relocalised against a place seen before the loss, or saved (`Memory::relocalise`:
//! retrieval, then P3P on the place's landmarks), becomes the first keyframe of a new window,
//! its inlier tracks keypoints of those landmarks, in that map's world and scale. No new map
//! is bootstrapped.

use std::time::Instant;

use monocle_map::Relocalisation;

use crate::bootstrap::{Bootstrap, Outcome};
use crate::context::Step;
use crate::frame::{FrameResult, Stage};
use crate::frontend::TrackChanges;
use crate::memory::Memory;
use crate::state::Event;

/// A bootstrap frame (`speed` after a loss: [`Bootstrap::step`]). While it waits, a run
/// that was lost, or that started from a saved map, tries the frame against its places
/// and resumes on the map it finds instead of bootstrapping one.
pub(crate) fn bootstrap_or_resume(
    bootstrap: &mut Bootstrap,
    speed: Option<f64>,
    step: &mut Step,
    memory: Option<&mut Memory>,
) -> (FrameResult, Event) {
    let (mut result, outcome) = bootstrap.step(step, speed);
    let resumed = outcome != Outcome::Initialised
        && memory.is_some_and(|m| m.closer.may_relocalise() && try_resume(step, m, &mut result));
    match resumed {
        true => (result, Event::Initialised),
        false => (result, outcome.into()),
    }
}

/// Frame `step.index` (whose bootstrap is still waiting) tried against the places seen
/// before a loss, or a saved map's before the run's first keyframe; relocalised, it resumes
/// tracking on that map ([`resume`]) and `true` is returned. Timed as loop closure's.
fn try_resume(step: &mut Step, memory: &mut Memory, result: &mut FrameResult) -> bool {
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
    // The frame before (two must agree) was posed against the same place: with this one,
    // the velocity that predicts the next frame (the extrapolation over a loss may be off).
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
    tracing::info!(frame = index, keypoints, "relocalised on a known map");
}
