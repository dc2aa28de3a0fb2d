//! Backfill: once a map exists, the frames before its reference frame, which the bootstrap
//! could only pose by rotation (a reference replaced because it lost its corners or waited too
//! long, or the frames since a loss), are localised against it. The new landmarks are tracked
//! back from the reference, frame by frame, through the frames' stored images, and each frame
//! is posed by P3P RANSAC and motion-only refinement, as tracking poses a frame going forward.
//! A frame that cannot be posed stops the walk; it and the frames before it keep their
//! placeholder poses. The new map and its frames are then moved rigidly so that the earliest
//! frame posed keeps its placeholder pose: the world stays the first camera's (or, after a
//! loss, the trajectory continues from the frame of the loss) and the trajectory is continuous.

use std::collections::VecDeque;
use std::ops::Range;

use image::GrayImage;
use monocle_geometry::{Pose, World};
use monocle_tracking::{track_into, TrackStatus};
use nalgebra::{Point2, Point3, Vector3};

use crate::context::Step;
use crate::support::{bearing, pixel};

/// The equalised images of the frames since the bootstrap began, oldest first.
#[derive(Debug, Clone, Default)]
pub(super) struct Backlog {
    frames: VecDeque<(usize, GrayImage)>,
}

impl Backlog {
    /// Keeps frame `index`'s image (once), then forgets the oldest frames while more than
    /// `keep` precede `reference`.
    pub fn push(&mut self, index: usize, image: &GrayImage, reference: usize, keep: usize) {
        if self.frames.back().is_none_or(|f| f.0 != index) {
            self.frames.push_back((index, image.clone()));
        }
        while self
            .frames
            .front()
            .is_some_and(|(i, _)| *i < reference && reference - i > keep)
        {
            self.frames.pop_front();
        }
    }

    fn image(&self, index: usize) -> Option<&GrayImage> {
        let first = self.frames.front()?.0;
        let (i, image) = self.frames.get(index.checked_sub(first)?)?;
        (*i == index).then_some(image)
    }

    /// The earliest frame kept.
    fn first(&self) -> Option<usize> {
        self.frames.front().map(|f| f.0)
    }
}

/// Poses the frames of `backlog` before `reference` from the landmarks (`(landmark, pixel in
/// the reference)`), and re-anchors the map whose points are `new_landmarks` and the frames
/// from the earliest one posed on. Returns how many frames were posed.
pub(super) fn backfill(
    step: &mut Step,
    backlog: &Backlog,
    reference: usize,
    landmarks: &[(u32, [f32; 2])],
    new_landmarks: Range<usize>,
) -> usize {
    let (Some(first), Some(ref_image)) = (backlog.first(), backlog.image(reference)) else {
        return 0;
    };
    if first >= reference {
        return 0;
    }
    let frontend = &*step.frontend;
    let backend = &mut *step.backend;
    let mut from = frontend.pyramid_of(ref_image);
    let mut ids: Vec<u32> = landmarks.iter().map(|l| l.0).collect();
    let mut px: Vec<[f32; 2]> = landmarks.iter().map(|l| l.1).collect();
    let mut flow: Vec<[f32; 2]> = vec![[0.0; 2]; px.len()];
    let mut guesses: Vec<[f32; 2]> = Vec::new();
    let mut out = Vec::new();
    let mut bearings: Vec<Vector3<f64>> = Vec::new();
    let mut points: Vec<Point3<f64>> = Vec::new();
    let mut pixels: Vec<Point2<f64>> = Vec::new();
    let mut posed = 0;
    let mut earliest = reference;
    let mut placeholder = backend.poses()[reference];
    for j in (first..reference).rev() {
        let Some(image) = backlog.image(j) else { break };
        let to = frontend.pyramid_of(image);
        guesses.clear();
        guesses.extend(
            px.iter()
                .zip(&flow)
                .map(|(p, f)| [p[0] + f[0], p[1] + f[1]]),
        );
        if track_into(&from, &to, &px, Some(&guesses), frontend.klt(), &mut out).is_err() {
            break;
        }
        // The tracked landmarks, compacted in place.
        let mut n = 0;
        bearings.clear();
        points.clear();
        pixels.clear();
        for k in 0..px.len() {
            let t = &out[k];
            if t.status != TrackStatus::Tracked {
                continue;
            }
            let Some(b) = bearing(backend.camera(), &pixel(t.position)) else {
                continue;
            };
            flow[n] = [t.position[0] - px[k][0], t.position[1] - px[k][1]];
            px[n] = t.position;
            ids[n] = ids[k];
            bearings.push(b);
            points.push(backend.landmarks()[ids[k] as usize].position);
            pixels.push(pixel(t.position));
            n += 1;
        }
        px.truncate(n);
        flow.truncate(n);
        ids.truncate(n);
        let cfg = &step.config.localisation;
        let Some(fit) = backend.fit_pose(&bearings, &points, &pixels, cfg, step.rng) else {
            break;
        };
        placeholder = backend.poses()[j];
        backend.set_pose(j, fit.camera_from_world.inverse());
        posed += 1;
        earliest = j;
        // Only the inliers walk on.
        let mut m = 0;
        for k in 0..n {
            if fit.inlier[k] {
                px[m] = px[k];
                flow[m] = flow[k];
                ids[m] = ids[k];
                m += 1;
            }
        }
        px.truncate(m);
        flow.truncate(m);
        ids.truncate(m);
        from = to;
    }
    if posed > 0 {
        // world_placeholder_from_world_map, on the earliest frame posed.
        let anchor: Pose<World, World> = placeholder * backend.poses()[earliest].inverse();
        backend.move_world(earliest, new_landmarks, anchor);
    }
    tracing::debug!(reference, posed, left = earliest - first, "backfill");
    posed
}
