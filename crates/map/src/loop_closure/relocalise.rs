//! Relocalisation after a loss of tracking: a frame's corners, described, are looked up among
//! the run's places; a place's landmarks matched to them pose the frame by P3P RANSAC, so
//! that the odometry resumes on the old map (its world and scale) instead of bootstrapping
//! a new one. The keyframe the odometry then makes of the frame is linked to the place by
//! that pose at once: a relocalisation, which merges the maps. A run started from a saved
//! map is relocalised into it the same way from its first frames, before any bootstrap.

use monocle_features::Descriptor;
use monocle_geometry::estimators::solve_pnp_ransac;
use monocle_geometry::ransac::RansacParams;
use monocle_geometry::{Camera, Sim3, WorldFromCamera};
use nalgebra::{Point3, Vector3};
use rand::RngExt;
use std::time::Instant;

use super::{LoopCloser, LoopEdge, LOSS_DRIFT};

/// Keyframes on each side of a retrieved place whose landmarks are matched with its own.
const NEIGHBOURS: usize = 3;
use crate::verify::{match_descriptors, KeyframeView};

/// A frame posed against the landmarks of a place seen before the loss.
#[derive(Debug, Clone, PartialEq)]
pub struct Relocalisation {
    /// The place's keyframe (its number) …
    pub match_keyframe: usize,
    /// … and frame.
    pub match_frame: usize,
    /// The frame's pose in the odometry's world (that of the place's pose in the odometry's
    /// poses).
    pub world_from_camera: WorldFromCamera,
    /// The inliers: per one, the index of the frame's descriptor (and bearing) and the
    /// place's landmark in the odometry's world.
    pub landmarks: Vec<(usize, Point3<f64>)>,
    /// Descriptor matches with a landmark.
    pub matches: usize,
    /// The frame before, as it was posed against the same stretch of the map (a
    /// relocalisation takes two that agree): with the frame, the velocity to predict the
    /// next one by, which the extrapolation over the loss does not give.
    pub previous: WorldFromCamera,
}

/// A frame's corners as relocalisation takes them: `descriptors[i]` taken at the corner whose
/// unit bearing is `bearings[i]`.
#[derive(Debug, Clone, Copy)]
pub struct FrameCorners<'a> {
    /// The frame's index.
    pub frame: usize,
    /// The corners' descriptors.
    pub descriptors: &'a [Descriptor],
    /// Their unit bearings.
    pub bearings: &'a [Vector3<f64>],
    /// The camera's pixels per radian, for the P3P threshold in pixels.
    pub focal: f64,
}

/// A relocalisation waiting for its keyframe, which becomes the query of a loop edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PendingRelocalisation {
    frame: usize,
    match_keyframe: usize,
    match_from_query: Sim3<Camera, Camera>,
    matches: usize,
    inliers: usize,
    similarity: f32,
}

impl LoopCloser {
    /// After a loss of tracking ([`Self::tracking_lost`]) and before the next keyframe:
    /// poses frame `corners.frame` against the run's places. `poses` are the odometry's,
    /// `poses[corners.frame]` the pose extrapolated for the frame. The best places retrieved
    /// are matched to the corners and the frame posed by P3P RANSAC (`pnp`, thresholds in
    /// pixels) with at least the verification's `min_inliers`, within the drift allowed of
    /// where the extrapolation puts it; and, as for a loop, the frame before must have found
    /// the same stretch of the map. `None` otherwise, and always outside a loss.
    ///
    /// Started from a saved map ([`Self::with_map`]), before the run's first keyframe: the
    /// same against the saved map's places, in its world, with no extrapolation to be near.
    ///
    /// The keyframe added next is linked to the place by the pose found.
    pub fn relocalise<R: RngExt + ?Sized>(
        &mut self,
        corners: &FrameCorners,
        pnp: &RansacParams,
        poses: &[WorldFromCamera],
        rng: &mut R,
    ) -> Option<Relocalisation> {
        let (frame, descriptors) = (corners.frame, corners.descriptors);
        if !self.may_relocalise() || descriptors.len() != corners.bearings.len() {
            return None;
        }
        // Before the run's first keyframe, a saved map's places; after a loss, the run's.
        let at_start = self.starts_on_saved_map();
        let t = Instant::now();
        let keyframes = &self.keyframes;
        let eligible = |q: u32| keyframes[q as usize].saved.is_some() == at_start;
        self.index.query(
            descriptors,
            eligible,
            self.params.candidates,
            &mut self.query_ws,
            &mut self.found,
        );
        self.cost.retrieve += t.elapsed();
        let t = Instant::now();
        let candidates = std::mem::take(&mut self.found);
        // The frame's corners have no landmark: each one takes part in the matching.
        let every = vec![Some(Point3::origin()); descriptors.len()];
        let query = KeyframeView {
            descriptors,
            points: &every,
        };
        let found = candidates.iter().find_map(|c| {
            self.pose_against(c.place as usize, corners, &query, pnp, poses, rng)
                .map(|r| (r, c.similarity))
        });
        self.found = candidates;
        self.cost.verify += t.elapsed();
        let Some(((relocalisation, inliers), similarity)) = found else {
            self.relocalisation_streak = None;
            return None;
        };
        let k = relocalisation.match_keyframe;
        let agreeing = self.relocalisation_streak.filter(|&(f, last, _)| {
            f + 1 == frame && last.abs_diff(k) <= self.params.consistency_keyframes
        });
        self.relocalisation_streak = Some((frame, k, relocalisation.world_from_camera));
        let (_, _, previous) = agreeing?;
        let relocalisation = Relocalisation {
            previous,
            ..relocalisation
        };
        let place = self.place_pose(k, poses)?;
        self.pending_relocalisation = Some(PendingRelocalisation {
            frame,
            match_keyframe: k,
            match_from_query: Sim3::from_pose(
                &(place.inverse() * relocalisation.world_from_camera),
            ),
            matches: relocalisation.matches,
            inliers,
            similarity,
        });
        Some(relocalisation)
    }

    /// Whether [`Self::relocalise`] may pose a frame now: after a loss, or before the run's
    /// first keyframe on a saved map.
    pub fn may_relocalise(&self) -> bool {
        self.starts_on_saved_map() || self.pending_loss.is_some()
    }

    /// Started from a saved map, the run has no keyframe yet.
    fn starts_on_saved_map(&self) -> bool {
        self.saved > 0 && self.keyframes.len() == self.saved
    }

    /// The frame of `corners` (seen as `query`) posed against keyframe `k`'s landmarks, with
    /// the inliers' number.
    fn pose_against<R: RngExt + ?Sized>(
        &self,
        k: usize,
        corners: &FrameCorners,
        query: &KeyframeView,
        pnp: &RansacParams,
        poses: &[WorldFromCamera],
        rng: &mut R,
    ) -> Option<(Relocalisation, usize)> {
        let keyframe = &self.keyframes[k];
        // The place's landmarks and its neighbours' (of its map), nearest first: one keyframe
        // sees too few of them to hold the odometry that resumes on them. A corner keeps
        // its first match.
        let mut matched = vec![false; corners.descriptors.len()];
        let (mut matches, mut world) = (Vec::new(), Vec::new());
        let nearest = (1..=NEIGHBOURS).flat_map(|d| [k.checked_sub(d), Some(k + d)]);
        for n in std::iter::once(k).chain(nearest.flatten()) {
            let Some(neighbour) = self.keyframes.get(n) else {
                continue;
            };
            let Some(place) = self.place_pose(n, poses) else {
                continue;
            };
            if neighbour.map != keyframe.map {
                continue;
            }
            let view = KeyframeView {
                descriptors: self.index.descriptors(n as u32),
                points: &neighbour.points,
            };
            for (i, j) in match_descriptors(query, &view, &self.params.verify) {
                if !std::mem::replace(&mut matched[i], true) {
                    matches.push((i, j));
                    world.push(
                        place.transform_point(&neighbour.points[j].unwrap_or_else(Point3::origin)),
                    );
                }
            }
            if n == k && matches.len() < self.params.verify.min_inliers {
                return None;
            }
        }
        let min_inliers = self.params.verify.min_inliers.max(4);
        let rays: Vec<Vector3<f64>> = matches.iter().map(|&(i, _)| corners.bearings[i]).collect();
        let found = solve_pnp_ransac(&rays, &world, corners.focal, pnp, rng).ok()?;
        if found.num_inliers < min_inliers {
            return None;
        }
        let world_from_camera = found.camera_from_world.inverse();
        // A saved map's place has no extrapolated pose to be near: its inliers and the frame
        // before agreeing must do.
        if keyframe.saved.is_none()
            && !self.near_the_loss(k, corners.frame, &world_from_camera, poses)
        {
            return None;
        }
        let landmarks = matches
            .iter()
            .zip(&world)
            .zip(&found.inliers)
            .filter(|(_, &inlier)| inlier)
            .map(|((&(i, _), &p), _)| (i, p))
            .collect();
        Some((
            Relocalisation {
                match_keyframe: k,
                match_frame: keyframe.frame,
                world_from_camera,
                landmarks,
                matches: matches.len(),
                previous: world_from_camera,
            },
            found.num_inliers,
        ))
    }

    /// Keyframe `k`'s pose: as saved for a saved map's, the odometry's otherwise.
    fn place_pose(&self, k: usize, poses: &[WorldFromCamera]) -> Option<WorldFromCamera> {
        let keyframe = &self.keyframes[k];
        keyframe
            .saved
            .or_else(|| poses.get(keyframe.frame).copied())
    }

    /// Whether `pose` (frame `frame`'s, posed against keyframe `matched`) lies where the
    /// odometry can be after the loss: on the corrected poses, within the drift allowed
    /// from the place to where the extrapolation over the loss puts the frame, plus
    /// [`LOSS_DRIFT`] of the distance extrapolated. A place that only looks the same (a
    /// repeated texture) puts the frame its distance from the true one.
    fn near_the_loss(
        &self,
        matched: usize,
        frame: usize,
        pose: &WorldFromCamera,
        poses: &[WorldFromCamera],
    ) -> bool {
        let query = self.keyframes.len();
        let (Some(extrapolated), Some(before)) = (
            self.centre(query, frame, poses),
            query
                .checked_sub(1)
                .and_then(|b| self.centre(b, frame, poses)),
        ) else {
            return false;
        };
        let correction = self
            .corrections
            .get(matched)
            .or(self.corrections.last())
            .copied()
            .unwrap_or_else(Sim3::identity);
        let found = correction.transform_point(&Point3::from(*pose.translation()));
        let gap = (extrapolated - before).norm();
        let allowance = self.drift_allowance(matched, frame, poses) + LOSS_DRIFT * gap;
        (found - extrapolated).norm() <= allowance
    }

    /// The loop edge of keyframe `id` at `frame`, if it is the keyframe of the relocalisation
    /// just found.
    pub(super) fn relocalisation_edge(&mut self, id: usize, frame: usize) -> Option<LoopEdge> {
        let r = self.pending_relocalisation.take()?;
        (r.frame == frame).then(|| LoopEdge {
            query_frame: frame,
            match_frame: self.keyframes[r.match_keyframe].frame,
            query_keyframe: id,
            match_keyframe: r.match_keyframe,
            match_from_query: r.match_from_query,
            matches: r.matches,
            inliers: r.inliers,
            similarity: r.similarity,
            relocalises: true,
            match_saved: self.keyframes[r.match_keyframe].saved.is_some(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verify::tests::descriptor;
    use crate::KeyframeObservation;
    use crate::LoopClosureParams;
    use nalgebra::Rotation3;
    use rand::SeedableRng;

    /// 120 landmarks 5–11 m ahead of a camera at the origin, looking along +z.
    fn place_points() -> Vec<Point3<f64>> {
        (0..120)
            .map(|i| {
                let f = i as f64;
                Point3::new(
                    (f * 0.37).sin() * 4.0,
                    (f * 0.11).cos(),
                    8.0 + (f * 0.7).sin() * 3.0,
                )
            })
            .collect()
    }

    /// P3P RANSAC at the localisation's 2 px.
    fn pnp() -> RansacParams {
        RansacParams {
            threshold: 2.0,
            confidence: 0.999,
            max_iterations: 500,
            min_iterations: 20,
            local_optimisation: false,
        }
    }

    /// A place of 120 landmarks and a stranger; after a loss, a frame that sees the place
    /// from 0.3 m aside is posed there on the second frame that agrees, never outside a loss,
    /// and never from descriptors the map has not seen.
    #[test]
    fn a_frame_after_a_loss_is_posed_against_the_place_it_sees() {
        let mut closer = LoopCloser::new(LoopClosureParams::default());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let points = place_points();
        let mut poses = vec![WorldFromCamera::identity(); 3];
        for (frame, offset) in [(0, 0u64), (1, 1000)] {
            let observation = KeyframeObservation {
                frame,
                descriptors: (0..120).map(|i| descriptor(offset + i)).collect(),
                points: points.iter().map(|p| Some(*p)).collect(),
                ..Default::default()
            };
            closer.add_keyframe(observation, &poses, &mut rng);
        }
        let truth = WorldFromCamera::from_parts(
            Rotation3::from_euler_angles(0.0, 0.05, 0.0),
            Vector3::new(0.3, 0.0, 0.1),
        );
        let camera_from_world = truth.inverse();
        let bearings: Vec<Vector3<f64>> = points
            .iter()
            .map(|p| camera_from_world.transform_point(p).coords.normalize())
            .collect();
        let seen: Vec<Descriptor> = (0..120).map(descriptor).collect();
        let strangers: Vec<Descriptor> = (5000..5120).map(descriptor).collect();
        let pnp = pnp();
        poses.extend([truth; 3]);
        let mut relocalise = |closer: &mut LoopCloser, frame, d: &[Descriptor]| {
            let corners = FrameCorners {
                frame,
                descriptors: d,
                bearings: &bearings,
                focal: 500.0,
            };
            closer.relocalise(&corners, &pnp, &poses, &mut rng)
        };
        assert!(relocalise(&mut closer, 3, &seen).is_none(), "not lost");
        closer.tracking_lost(2);
        assert!(relocalise(&mut closer, 3, &strangers).is_none());
        assert!(
            relocalise(&mut closer, 4, &seen).is_none(),
            "one frame alone"
        );
        let found = relocalise(&mut closer, 5, &seen).expect("relocalised");
        assert_eq!((found.match_keyframe, found.match_frame), (0, 0));
        assert!(found.landmarks.len() >= 100, "{}", found.landmarks.len());
        let error = (found.world_from_camera.translation() - truth.translation()).norm();
        assert!(error < 1e-6, "{error}");
        let previous = (found.previous.translation() - truth.translation()).norm();
        assert!(previous < 1e-6, "the frame before: {previous}");
        for &(i, p) in &found.landmarks {
            assert!((p - points[i]).norm() < 1e-9);
        }
    }

    /// A run started from a saved map is posed against its places from its first frames
    /// (two must agree), in the saved map's world, before its first keyframe and never after;
    /// that keyframe is then linked to the saved one, which merges the run into its map.
    #[test]
    fn a_run_on_a_saved_map_is_posed_in_it_before_its_first_keyframe() {
        let place = WorldFromCamera::from_parts(
            Rotation3::from_euler_angles(0.0, 0.4, 0.0),
            Vector3::new(5.0, 0.0, 2.0),
        );
        let world: Vec<Point3<f64>> = (place_points().iter())
            .map(|p| place.transform_point(p))
            .collect();
        let in_place = place.inverse();
        // Two places (one would weigh every descriptor by log 1 = 0): the first is seen.
        let keyframe = |frame, offset: u64| crate::SavedKeyframe {
            frame,
            world_from_camera: place,
            descriptors: (0..120).map(|i| descriptor(offset + i)).collect(),
            points: world
                .iter()
                .map(|p| Some(in_place.transform_point(p)))
                .collect(),
        };
        let map = crate::SavedMap {
            keyframes: vec![keyframe(40, 0), keyframe(41, 1000)],
            ..Default::default()
        };
        let mut closer = LoopCloser::with_map(LoopClosureParams::default(), &map);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let truth = WorldFromCamera::from_parts(
            Rotation3::from_euler_angles(0.0, 0.45, 0.0),
            Vector3::new(5.2, 0.0, 2.3),
        );
        let bearings: Vec<Vector3<f64>> = world
            .iter()
            .map(|p| truth.inverse().transform_point(p).coords.normalize())
            .collect();
        let seen: Vec<Descriptor> = (0..120).map(descriptor).collect();
        let strangers: Vec<Descriptor> = (5000..5120).map(descriptor).collect();
        let pnp = pnp();
        // The odometry has posed nothing yet: its poses say nothing of the saved world.
        let mut poses = vec![WorldFromCamera::identity(); 4];
        let relocalise =
            |closer: &mut LoopCloser, frame, d: &[Descriptor], poses: &[_], rng: &mut _| {
                let corners = FrameCorners {
                    frame,
                    descriptors: d,
                    bearings: &bearings,
                    focal: 500.0,
                };
                closer.relocalise(&corners, &pnp, poses, rng)
            };
        assert!(closer.may_relocalise());
        assert!(relocalise(&mut closer, 0, &strangers, &poses, &mut rng).is_none());
        assert!(
            relocalise(&mut closer, 1, &seen, &poses, &mut rng).is_none(),
            "one frame alone"
        );
        let found = relocalise(&mut closer, 2, &seen, &poses, &mut rng).expect("relocalised");
        assert_eq!((found.match_keyframe, found.match_frame), (0, 40));
        let error = (found.world_from_camera.translation() - truth.translation()).norm();
        assert!(error < 1e-6, "{error}");
        assert!((found.previous.translation() - truth.translation()).norm() < 1e-6);
        assert!(found.landmarks.len() >= 100, "{}", found.landmarks.len());
        poses[2] = found.world_from_camera;
        let keyframe = KeyframeObservation {
            frame: 2,
            descriptors: seen.clone(),
            points: world
                .iter()
                .map(|p| Some(truth.inverse().transform_point(p)))
                .collect(),
            ..Default::default()
        };
        let event = closer
            .add_keyframe(keyframe, &poses, &mut rng)
            .expect("linked");
        assert!(event.edge.relocalises && event.edge.match_saved);
        assert!(closer.in_saved_map());
        assert!(!closer.may_relocalise(), "the run has a keyframe now");
        assert!(relocalise(&mut closer, 3, &seen, &poses, &mut rng).is_none());
    }
}
