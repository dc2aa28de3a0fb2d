//! The steady state, one frame: the frontend tracks every track from the predicted pose, the
//! backend localises, and on keyframes it promotes candidates, thins keypoints, the frontend
//! detects new candidates, and the window is bundle-adjusted.

use std::time::Instant;

use crate::backend::thin_keypoints;
use crate::bootstrap::Bootstrap;
use crate::config::Realign;
use crate::context::Step;
use crate::frame::{FrameResult, FrameStatus, Stage};
use crate::frontend::{Prediction, Realignment, CANDIDATE};
use crate::state::Event;

/// Applies the adjustment in flight, if any, to the frames up to `current`.
fn finish_ba(step: &mut Step, current: usize, result: &mut FrameResult) {
    match step.backend.finish_ba(current, step.frontend.tracks()) {
        Ok(changes) => step.frontend.apply(&changes),
        Err(e) => result.fail(Stage::BundleAdjustment, &e),
    }
}

/// One frame of the tracking state.
pub(crate) fn step(step: &mut Step) -> (FrameResult, Event) {
    let config = step.config;
    let index = step.index;
    let predicted = step.backend.predict(index);
    let mut result = FrameResult::new(index, predicted, FrameStatus::Tracked);

    let t0 = Instant::now();
    // Keypoints start where the predicted pose projects their landmarks.
    let predicted_cw = predicted.inverse();
    let backend = &*step.backend;
    let project = |landmark: u32| backend.project(&predicted_cw, landmark);
    match step.frontend.track(Prediction::Keypoints(&project)) {
        Ok(n) => result.tracked = n,
        Err(e) => result.fail(Stage::Tracking, &e),
    }
    step.times.tracking = t0.elapsed();

    let t1 = Instant::now();
    let located = step
        .backend
        .localise(step.frontend.tracks(), &config.localisation, step.rng);
    step.times.localisation = t1.elapsed();
    let Some(located) = located else {
        // Lost: the adjustment in flight lands on the frames before this one; extrapolate,
        // and bootstrap again from here.
        let t = Instant::now();
        finish_ba(step, index.saturating_sub(1), &mut result);
        step.times.ba += t.elapsed();
        step.backend.push_pose(predicted);
        let speed = step.backend.recent_speed(index);
        let bootstrap = Bootstrap::begin(step, predicted, &mut result);
        return (result, Event::Lost { bootstrap, speed });
    };
    if let Some(e) = &located.refine_error {
        result.fail(Stage::Localisation, e);
    }
    step.frontend.apply(&located.changes);
    step.backend.push_pose(located.camera_from_world.inverse());

    let t2 = Instant::now();
    // Mapping happens on keyframes only, so that every landmark is born with at least two
    // observations in the window (its first one and this one) and enters the next bundle
    // adjustment: a landmark triangulated between keyframes would keep poses that the
    // adjustment then moves.
    let keyframe = step
        .backend
        .is_keyframe(index, step.frontend.tracks(), &config.keyframes);
    let mut waited = std::time::Duration::ZERO;
    if keyframe {
        // The last keyframe's adjustment, if it ran in the background, lands first: this
        // keyframe's landmarks are born from adjusted poses.
        let t = Instant::now();
        if step.backend.ba_in_flight() {
            finish_ba(step, index, &mut result);
            // This frame was localised against the map before that adjustment: again,
            // against the adjusted one.
            if let Some(again) =
                step.backend
                    .localise(step.frontend.tracks(), &config.localisation, step.rng)
            {
                step.frontend.apply(&again.changes);
                step.backend
                    .set_pose(index, again.camera_from_world.inverse());
            }
        }
        waited = t.elapsed();
        if config.tracking.realign != Realign::Off {
            // Tracks drift frame to frame; their keyframe observations are taken against the
            // patch each was born with. A keypoint moves only toward its landmark's
            // projection: the map arbitrates where the template and the track disagree.
            let camera_from_world = step.backend.poses()[index].inverse();
            let backend = &*step.backend;
            let closer = |r: &Realignment| {
                if r.landmark == CANDIDATE {
                    return true;
                }
                backend
                    .project(&camera_from_world, r.landmark)
                    .is_none_or(|p| {
                        let distance = |q: [f32; 2]| (q[0] - p[0]).hypot(q[1] - p[1]);
                        distance(r.new) <= distance(r.old)
                    })
            };
            step.frontend.realign(&closer);
        }
        let (promoted, changes) = step.backend.promote(
            index,
            step.frontend.tracks(),
            located.median_depth,
            &config.mapping,
        );
        result.new_landmarks = promoted;
        step.frontend.apply(&changes);
        let thinned = thin_keypoints(
            step.backend.camera(),
            step.frontend.tracks(),
            &config.mapping,
        );
        step.frontend.apply(&thinned);
        let cap = config.mapping.max_candidates;
        if let Err(e) = step.frontend.detect_candidates(step.image, index, cap) {
            result.fail(Stage::Detection, &e);
        }
        step.backend
            .record_keyframe(index, step.frontend.tracks(), &config.ba);
    }
    step.times.mapping = t2.elapsed() - waited;

    let t3 = Instant::now();
    if keyframe {
        let adjusted = step
            .backend
            .adjust_if_due(index, step.frontend.tracks(), &config.ba);
        match adjusted {
            Some(Ok(changes)) => step.frontend.apply(&changes),
            Some(Err(e)) => result.fail(Stage::BundleAdjustment, &e),
            None => {}
        }
    }
    step.times.ba += t3.elapsed() + waited;

    let tracks = step.frontend.tracks();
    result.keyframe = keyframe;
    result.pose = step.backend.poses()[index];
    result.inliers = located.inliers;
    result.keypoints = tracks.count_landmarks();
    result.candidates = tracks.count_candidates();
    (result, Event::Localised)
}
