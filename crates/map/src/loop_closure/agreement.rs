//! Whether a verified loop agrees with the odometry: its drift bounds how far the query
//! can be from the place it claims to see, and a loss of tracking bounds where the map begun
//! after it can lie. Measured on the corrected poses (the odometry's where no loop reached).

use monocle_geometry::{Camera, Sim3, World, WorldFromCamera};
use nalgebra::Point3;

use super::{KeyframeObservation, LoopCloser, LOSS_DRIFT};

impl LoopCloser {
    /// Keyframe `keyframe`'s pose (the query's, at `query_frame`, when `keyframe` is not one
    /// yet) as the newest corrections put it: the odometry's pose in a map that no loop has
    /// reached, and a saved keyframe's as saved.
    pub(super) fn corrected(
        &self,
        keyframe: usize,
        query_frame: usize,
        poses: &[WorldFromCamera],
    ) -> Option<Sim3<World, Camera>> {
        let k = self.keyframes.get(keyframe);
        if let Some(saved) = k.and_then(|k| k.saved) {
            return Some(Sim3::from_pose(&saved));
        }
        let frame = k.map_or(query_frame, |k| k.frame);
        let pose = Sim3::from_pose(poses.get(frame)?);
        Some(
            match self.corrections.get(keyframe).or(self.corrections.last()) {
                Some(c) => *c * pose,
                None => pose,
            },
        )
    }

    /// The corrected centre of keyframe `k` (the query when `k` is `self.keyframes.len()`).
    pub(super) fn centre(
        &self,
        k: usize,
        query_frame: usize,
        poses: &[WorldFromCamera],
    ) -> Option<Point3<f64>> {
        self.corrected(k, query_frame, poses)
            .map(|p| Point3::from(p.translation))
    }

    /// Whether the odometry allows keyframe `matched` and the query to see one place: their
    /// distance is within the drift allowed ([`Self::drift_allowance`]) plus the distance a
    /// verification accepts between the cameras (a fraction of the query's median depth).
    /// Cheap, so that a place which cannot be the query's is never verified.
    ///
    /// A keyframe of an older map that no loop has linked to the query's yet is measured
    /// without the new map's heading, which the loss left unknown: its distance from the last
    /// keyframe before the loss (in its own map) must match the query's distance from the
    /// new map's first keyframe (in the query's), within the drift, the view and the
    /// distance extrapolated over the loss. Only the map just before the query's is reached
    /// that way; older ones through it, once linked.
    pub(super) fn reachable(
        &self,
        matched: usize,
        observation: &KeyframeObservation,
        poses: &[WorldFromCamera],
    ) -> bool {
        let mut depths: Vec<f64> = observation
            .points
            .iter()
            .flatten()
            .map(|p| p.coords.norm())
            .collect();
        if depths.is_empty() {
            return false;
        }
        depths.sort_by(f64::total_cmp);
        let view = self.params.verify.max_translation_ratio * depths[depths.len() / 2];
        let query = self.keyframes.len();
        let frame = observation.frame;
        let allowance = self.drift_allowance(matched, frame, poses) + view;
        let Some(q) = self.centre(query, frame, poses) else {
            return false;
        };
        let current = self.current_map();
        if self.root(self.keyframes[matched].map) == self.root(current) {
            return self
                .centre(matched, frame, poses)
                .is_some_and(|m| (q - m).norm() <= allowance);
        }
        // A saved map and the run's are unrelated until a loop relates them: no prior.
        if self.keyframes[matched].saved.is_some() {
            return true;
        }
        let Some((first, before)) = self.across_the_loss() else {
            return false;
        };
        if self.root(self.keyframes[before].map) != self.root(self.keyframes[matched].map) {
            return false;
        }
        let (Some(f), Some(b), Some(m)) = (
            self.centre(first, frame, poses),
            self.centre(before, frame, poses),
            self.centre(matched, frame, poses),
        ) else {
            return false;
        };
        let gap = (f - b).norm();
        ((m - b).norm() - (q - f).norm()).abs() <= allowance + gap
    }

    /// The first keyframe of the query's map (the query itself if it is the first) and the
    /// last keyframe before it: the two sides of the loss that began the map.
    fn across_the_loss(&self) -> Option<(usize, usize)> {
        let current = self.current_map();
        let first = self
            .keyframes
            .iter()
            .position(|k| k.map == current)
            .unwrap_or(self.keyframes.len());
        Some((first, first.checked_sub(1)?))
    }

    /// How far the odometry may have drifted between keyframe `matched` and `frame`:
    /// `max_drift` of the path driven between them, plus a typical keyframe step, plus
    /// [`LOSS_DRIFT`] of each step extrapolated across a loss of tracking.
    /// For a keyframe of a saved map, the path is the run's since its first keyframe.
    pub(super) fn drift_allowance(
        &self,
        matched: usize,
        frame: usize,
        poses: &[WorldFromCamera],
    ) -> f64 {
        let query = self.keyframes.len();
        let matched = if self.keyframes[matched].saved.is_some() {
            self.saved
        } else {
            matched
        };
        let centres: Vec<_> = (matched..=query)
            .filter_map(|k| self.centre(k, frame, poses))
            .collect();
        let steps: Vec<f64> = centres.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let path: f64 = steps.iter().sum();
        // Whether each step ends on a keyframe that begins a map (or the query, if it does).
        let map = |k: usize| {
            self.keyframes
                .get(k)
                .map_or(self.current_map(), |kf| kf.map)
        };
        let extrapolated: f64 = steps
            .iter()
            .zip(matched + 1..=query)
            .filter(|&(_, k)| map(k) != map(k - 1))
            .map(|(s, _)| s)
            .sum();
        self.params.max_drift * path + path / steps.len().max(1) as f64 + LOSS_DRIFT * extrapolated
    }

    /// Whether a loop from keyframe `matched` to the query at `frame`, measured as
    /// `matched_from_query`, agrees with the odometry within its drift: the two relative
    /// positions differ by at most [`Self::drift_allowance`]. A keyframe of a map not linked to
    /// the query's has no relative position to agree with: see
    /// [`Self::relocalises_near_the_loss`].
    pub(super) fn within_drift(
        &self,
        matched: usize,
        frame: usize,
        matched_from_query: &Sim3<Camera, Camera>,
        poses: &[WorldFromCamera],
    ) -> bool {
        let query = self.keyframes.len();
        if self.root(self.keyframes[matched].map) != self.root(self.current_map()) {
            return self.keyframes[matched].saved.is_some()
                || self.relocalises_near_the_loss(matched, frame, matched_from_query, poses);
        }
        let (Some(a), Some(b)) = (
            self.corrected(matched, frame, poses),
            self.corrected(query, frame, poses),
        ) else {
            return false;
        };
        // Where the odometry puts the query in the matched keyframe's frame (in the matched
        // keyframe's units), against where the loop does.
        let odometry = a.inverse().transform_point(&Point3::from(b.translation));
        let measured = Point3::from(matched_from_query.translation);
        (odometry - measured).norm() <= self.drift_allowance(matched, frame, poses)
    }

    /// Whether a loop from keyframe `matched`, of the map before the query's, relocalises
    /// the query's map by a similarity that keeps the place of the loss: the new map is the
    /// old one's continuation through an extrapolation, wrong in heading perhaps (the lost
    /// frames may have turned) but pivoting about the last keyframe before the loss, which the
    /// similarity must move by no more than the extrapolation's error ([`LOSS_DRIFT`] of the
    /// step across the loss) plus the new map's own drift since and a typical step. A place
    /// that only looks the same (a repeated texture) moves it by its distance from the true
    /// one.
    fn relocalises_near_the_loss(
        &self,
        matched: usize,
        frame: usize,
        matched_from_query: &Sim3<Camera, Camera>,
        poses: &[WorldFromCamera],
    ) -> bool {
        let query = self.keyframes.len();
        let Some((first, before)) = self.across_the_loss() else {
            return false;
        };
        let (Some(m), Some(q), Some(b), Some(f)) = (
            self.corrected(matched, frame, poses),
            self.corrected(query, frame, poses),
            self.centre(before, frame, poses),
            self.centre(first, frame, poses),
        ) else {
            return false;
        };
        // The new map's world into the old one's, as the loop measures it.
        let correction: Sim3<World, World> = m * *matched_from_query * q.inverse();
        let moved = (correction.transform_point(&b) - b).norm();
        let centres: Vec<_> = (first..=query)
            .filter_map(|k| self.centre(k, frame, poses))
            .collect();
        let path: f64 = centres.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let gap = (f - b).norm();
        let step = (path + gap) / centres.len() as f64;
        moved <= self.params.max_drift * path + LOSS_DRIFT * gap + step
    }
}
