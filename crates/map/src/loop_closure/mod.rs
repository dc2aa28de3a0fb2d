//! Loop closure over keyframes: each new keyframe is looked up among the places seen long
//! enough ago, the best candidates are verified geometrically, a loop confirmed by
//! consecutive keyframes becomes an edge of a Sim(3) pose graph over every keyframe, and the
//! optimised graph corrects the trajectory.
//!
//! The visual odometry is left as it runs: the correction is a similarity per keyframe from
//! the odometry's world into the corrected one, applied to its poses on the way out (as
//! VINS-Mono's pose graph corrects its odometry's drift). Everything counts keyframes, never
//! time, and draws from the generator it is given, so a rerun gives the same bytes.

use monocle_features::Descriptor;
use monocle_geometry::{Camera, Sim3, World, WorldFromCamera};
use nalgebra::{Point2, Point3};
use rand::RngExt;
use std::time::{Duration, Instant};

use crate::places::{PlaceIndex, PlaceMatch, QueryWorkspace};
use crate::verify::{verify, KeyframeView, VerifyParams};

mod agreement;
mod correction;
mod global;
mod relocalise;
mod saved_map;

pub use relocalise::{FrameCorners, Relocalisation};
pub use saved_map::MapScope;

/// A loop edge's weight relative to an odometry edge's.
const LOOP_WEIGHT: f64 = 0.1;
/// The weight, relative to an odometry edge's, of the edge across a loss of tracking (from
/// the last keyframe before it to the first of the map begun after it): the odometry only
/// extrapolated over the frames it lost, so the edge barely holds, and only until a loop
/// places the new map. It is not zero, so that a map no loop reaches stays where the
/// extrapolation put it.
const LOSS_WEIGHT: f64 = 1e-4;
/// The drift allowed across a loss, as a fraction of the distance extrapolated over it (the
/// step from the last keyframe before the loss to the first after): the lost frames' motion
/// is a guess at constant velocity.
const LOSS_DRIFT: f64 = 0.5;

/// Settings of loop closure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopClosureParams {
    /// A keyframe is a loop candidate only this many frames or more before the query …
    pub min_frames_apart: usize,
    /// … and this many keyframes or more: keyframes nearer the query (still in the
    /// odometry's bundle-adjustment window with it) are related to it by shared landmarks
    /// already.
    pub min_keyframes_apart: usize,
    /// Retrieved places verified per keyframe, best first.
    pub candidates: usize,
    /// A retrieved place is verified only if its similarity is at least this fraction of the
    /// previous keyframe's (which shares most of the query's view).
    pub min_similarity_ratio: f32,
    /// Consecutive keyframes that must find the same stretch of the map (within
    /// `consistency_keyframes` of each other) before a loop is accepted.
    pub consistent: usize,
    /// How far apart, in keyframes, consecutive keyframes' loop candidates may be to agree.
    pub consistency_keyframes: usize,
    /// After the first loop, the pose graph is optimised again when a loop is accepted at
    /// least this many keyframes after the last optimisation.
    pub optimise_every: usize,
    /// Levenberg–Marquardt iterations of the pose graph.
    pub max_iterations: usize,
    /// After the run, once a loop was closed: fuse the landmarks the loops matched and adjust
    /// every keyframe and landmark together ([`LoopCloser::adjusted_trajectory`]).
    pub global_adjustment: bool,
    /// The odometry's drift is taken to be at most this fraction of the path driven: a loop
    /// whose relative position departs from the odometry's by more (plus one typical
    /// keyframe step) is a place that only looks the same (a repeated texture, a twin
    /// building), and is refused.
    pub max_drift: f64,
    /// The verification.
    pub verify: VerifyParams,
}

impl Default for LoopClosureParams {
    fn default() -> Self {
        Self {
            min_frames_apart: 100,
            min_keyframes_apart: 30,
            candidates: 3,
            min_similarity_ratio: 0.25,
            consistent: 2,
            consistency_keyframes: 6,
            optimise_every: 20,
            max_iterations: 20,
            global_adjustment: true,
            max_drift: 0.1,
            verify: VerifyParams::default(),
        }
    }
}

/// What a keyframe brings: its frame, and per corner a descriptor and the landmark it
/// observes in the keyframe's camera frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct KeyframeObservation {
    /// The frame's index.
    pub frame: usize,
    /// The descriptors.
    pub descriptors: Vec<Descriptor>,
    /// One per descriptor: the landmark in the camera frame, `None` for a corner without one.
    pub points: Vec<Option<Point3<f64>>>,
    /// One per descriptor: the odometry's number of that landmark, if it has one (loops
    /// fuse the landmarks they match).
    pub landmarks: Vec<Option<u32>>,
    /// Every landmark the keyframe observes, by number, and the pixel it is seen at (the
    /// global adjustment after a loop; dropped without it).
    pub seen: Vec<(u32, Point2<f64>)>,
}

/// A loop found: the query keyframe sees the place the matched keyframe saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopEdge {
    /// The query keyframe's frame.
    pub query_frame: usize,
    /// The matched keyframe's frame.
    pub match_frame: usize,
    /// The query's keyframe number.
    pub query_keyframe: usize,
    /// The matched keyframe's number.
    pub match_keyframe: usize,
    /// Maps the query's camera frame into the matched keyframe's.
    pub match_from_query: Sim3<Camera, Camera>,
    /// Descriptor matches with 3D points on both sides.
    pub matches: usize,
    /// Inliers of the similarity.
    pub inliers: usize,
    /// The place's retrieval similarity.
    pub similarity: f32,
    /// The matched keyframe belongs to a map begun before a loss of tracking that no earlier
    /// loop links to the query's: this loop relocalises the query's map into that one.
    pub relocalises: bool,
    /// The matched keyframe is one of a saved map's ([`LoopCloser::with_map`]): its frame is
    /// a frame of the run that saved the map, not of this one.
    pub match_saved: bool,
}

/// One optimisation of the pose graph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Optimisation {
    /// Keyframes in the graph.
    pub keyframes: usize,
    /// Loop edges in the graph.
    pub loops: usize,
    /// Weighted squared error before and after.
    pub initial_cost: f64,
    /// After.
    pub final_cost: f64,
    /// Iterations run.
    pub iterations: usize,
    /// The correction at the newest keyframe: its corrected pose's centre minus the
    /// odometry's (in the odometry's units), and the scale the correction applies.
    pub shift: f64,
    /// The scale of the correction at the newest keyframe.
    pub scale: f64,
}

/// What one keyframe's loop closure did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopEvent {
    /// The loop accepted.
    pub edge: LoopEdge,
    /// The optimisation it started, if one ran.
    pub optimisation: Option<Optimisation>,
}

/// What loop closure has cost so far, per stage, summed over the keyframes (wall time: it is
/// measured, never used in a decision, so it leaves the results as they are).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopClosureCost {
    /// Keyframes added.
    pub keyframes: usize,
    /// Retrieval: querying the place index and adding the keyframe to it.
    pub retrieve: Duration,
    /// The gates and the geometric verification of the candidates retrieved.
    pub verify: Duration,
    /// The pose-graph optimisations started by loops (not the one after the last frame).
    pub optimise: Duration,
}

/// A map begun after a loss of tracking.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MapStart {
    /// The frame tracking was lost on.
    lost: usize,
    /// The first frame posed against the new map; those from `lost` to it were extrapolated.
    first_posed: usize,
    /// The new map's first keyframe (its number).
    first_keyframe: usize,
}

#[derive(Debug, Clone, PartialEq)]
struct Keyframe {
    frame: usize,
    points: Vec<Option<Point3<f64>>>,
    landmarks: Vec<Option<u32>>,
    seen: Vec<(u32, Point2<f64>)>,
    /// The map (counted from 0, one more after each loss of tracking) it belongs to.
    map: usize,
    /// Its pose, for a keyframe of a saved map (held as it was saved).
    saved: Option<WorldFromCamera>,
}

/// The keyframes seen, the loops found and the correction they give.
#[derive(Debug, Clone, Default)]
pub struct LoopCloser {
    params: LoopClosureParams,
    index: PlaceIndex,
    keyframes: Vec<Keyframe>,
    loops: Vec<LoopEdge>,
    /// The last keyframe with a verified candidate: (keyframe, candidate keyframe, streak).
    streak: Option<(usize, usize, usize)>,
    /// The keyframe of the last optimisation.
    optimised_at: Option<usize>,
    /// Per keyframe of the last optimisation: odometry world → corrected world.
    corrections: Vec<Sim3<World, World>>,
    query_ws: QueryWorkspace,
    found: Vec<PlaceMatch>,
    /// Per map (one per loss of tracking, plus the first): the map it was merged into by a
    /// loop, itself if none (a union-find forest).
    merged_into: Vec<usize>,
    /// The maps begun after a loss, in order (map `m` is `starts[m - 1]`).
    starts: Vec<MapStart>,
    /// Tracking was lost on this frame since the last keyframe: the next one begins a new
    /// map …
    pending_loss: Option<usize>,
    /// … whose first frame posed is this one.
    pending_start: Option<usize>,
    /// The keyframes of a saved map, the first ones (map 0): the run's begin after them.
    saved: usize,
    cost: LoopClosureCost,
    /// The last frame relocalised after a loss, the keyframe it was posed against, and its
    /// pose.
    relocalisation_streak: Option<(usize, usize, WorldFromCamera)>,
    /// The relocalisation whose frame is to be the next keyframe.
    pending_relocalisation: Option<relocalise::PendingRelocalisation>,
    /// Pairs of landmarks the accepted loops matched: one landmark seen twice.
    fused: Vec<(u32, u32)>,
}

impl LoopCloser {
    /// An empty memory.
    pub fn new(params: LoopClosureParams) -> Self {
        Self {
            params,
            index: PlaceIndex::new(),
            merged_into: vec![0],
            ..Self::default()
        }
    }

    /// Whether the run's current map was relocalised into the saved map it started from.
    pub fn in_saved_map(&self) -> bool {
        self.saved > 0 && self.root(self.current_map()) == 0
    }

    /// Tracking was lost: the odometry begins a new map, whose first keyframe is tied to the
    /// old map only by the extrapolation over the lost frames, until a loop relocalises it.
    /// `frame` is the frame of the loss.
    pub fn tracking_lost(&mut self, frame: usize) {
        if self.keyframes.len() > self.saved {
            self.pending_loss.get_or_insert(frame);
            self.relocalisation_streak = None;
        }
    }

    /// After a loss, the new map was initialised with `frame` as its first frame posed: the
    /// frames from the loss to it have only extrapolated poses.
    pub fn map_begins(&mut self, frame: usize) {
        if self.pending_loss.is_some() {
            self.pending_start = Some(frame);
        }
    }

    /// The maps the keyframes form: one, plus one per loss of tracking that no loop has
    /// linked back since.
    pub fn maps(&self) -> usize {
        let first = usize::from(self.saved > 0);
        let mut roots: Vec<usize> = (first..self.merged_into.len())
            .map(|m| self.root(m))
            .collect();
        roots.sort_unstable();
        roots.dedup();
        roots.len()
    }

    fn root(&self, map: usize) -> usize {
        root(&self.merged_into, map)
    }

    /// The map of the next keyframe.
    fn current_map(&self) -> usize {
        self.merged_into.len() - 1
    }

    /// The loops accepted so far.
    pub fn loops(&self) -> &[LoopEdge] {
        &self.loops
    }

    /// The keyframes seen.
    pub fn keyframes(&self) -> usize {
        self.keyframes.len()
    }

    /// Takes keyframe `observation` (its pose and every earlier frame's in `poses`, the
    /// odometry's current estimates): looks for a loop, verifies it, and optimises the pose
    /// graph when one is accepted and due.
    pub fn add_keyframe<R: RngExt + ?Sized>(
        &mut self,
        observation: KeyframeObservation,
        poses: &[WorldFromCamera],
        rng: &mut R,
    ) -> Option<LoopEvent> {
        let id = self.keyframes.len();
        if let Some(lost) = self.pending_loss.take() {
            let map = self.merged_into.len();
            self.merged_into.push(map);
            self.streak = None;
            let first_posed = self
                .pending_start
                .take()
                .unwrap_or(observation.frame)
                .clamp(lost, observation.frame);
            self.starts.push(MapStart {
                lost,
                first_posed,
                first_keyframe: id,
            });
        }
        let edge = match self.relocalisation_edge(id, observation.frame) {
            Some(edge) => Some(edge),
            None => self.find_loop(id, &observation, poses, rng),
        };
        let t = Instant::now();
        self.index.add(&observation.descriptors);
        self.cost.retrieve += t.elapsed();
        self.cost.keyframes += 1;
        self.keyframes.push(Keyframe {
            frame: observation.frame,
            points: observation.points,
            landmarks: observation.landmarks,
            // Kept only for the adjustment that reads it.
            seen: match self.params.global_adjustment {
                true => observation.seen,
                false => Vec::new(),
            },
            map: self.current_map(),
            saved: None,
        });
        let edge = edge?;
        self.loops.push(edge);
        if edge.relocalises {
            let (a, b) = (
                self.root(self.keyframes[edge.match_keyframe].map),
                self.root(self.current_map()),
            );
            // The older map stays the root, so that the world stays the first map's.
            self.merged_into[a.max(b)] = a.min(b);
        }
        // A relocalisation is optimised at once: it moves a whole map.
        let due = edge.relocalises
            || self
                .optimised_at
                .is_none_or(|k| id >= k + self.params.optimise_every);
        let t = Instant::now();
        let optimisation = due.then(|| self.optimise(poses)).flatten();
        self.cost.optimise += t.elapsed();
        Some(LoopEvent { edge, optimisation })
    }

    /// The verified, consistent loop of keyframe `id`, if any.
    fn find_loop<R: RngExt + ?Sized>(
        &mut self,
        id: usize,
        observation: &KeyframeObservation,
        poses: &[WorldFromCamera],
        rng: &mut R,
    ) -> Option<LoopEdge> {
        let p = &self.params;
        let frame = observation.frame;
        let keyframes = &self.keyframes;
        let current = self.root(self.current_map());
        let merged_into = &self.merged_into;
        // A keyframe of another map shares no landmark with the query's: it is a candidate
        // however recent.
        let t = Instant::now();
        let eligible = |q: u32| {
            let k = &keyframes[q as usize];
            k.saved.is_some()
                || root(merged_into, k.map) != current
                || (k.frame + p.min_frames_apart <= frame
                    && q as usize + p.min_keyframes_apart <= id)
        };
        self.index.query(
            &observation.descriptors,
            eligible,
            p.candidates,
            &mut self.query_ws,
            &mut self.found,
        );
        self.cost.retrieve += t.elapsed();
        if self.found.is_empty() {
            return None;
        }
        let t = Instant::now();
        let candidates = std::mem::take(&mut self.found);
        // The previous keyframe shares most of the query's view: the scale of a revisit's
        // similarity.
        let neighbour = id
            .checked_sub(1)
            .map_or(0.0, |previous| self.query_ws.similarity(previous as u32));
        let query = KeyframeView {
            descriptors: &observation.descriptors,
            points: &observation.points,
        };
        let mut accepted = None;
        for c in &candidates {
            if c.similarity < self.params.min_similarity_ratio * neighbour {
                continue;
            }
            let k = c.place as usize;
            if !self.reachable(k, observation, poses) {
                continue;
            }
            let view = KeyframeView {
                descriptors: self.index.descriptors(c.place),
                points: &self.keyframes[k].points,
            };
            let Some(v) = verify(&query, &view, &self.params.verify, rng) else {
                continue;
            };
            if !self.within_drift(k, frame, &v.candidate_from_query, poses) {
                continue;
            }
            // Consecutive keyframes agreeing on the stretch of map extend the streak.
            let streak = match self.streak {
                Some((last, candidate, n))
                    if last + 1 == id
                        && candidate.abs_diff(k) <= self.params.consistency_keyframes =>
                {
                    n + 1
                }
                _ => 1,
            };
            self.streak = Some((id, k, streak));
            if streak >= self.params.consistent {
                let matched = &self.keyframes[k].landmarks;
                let landmark = |l: &[Option<u32>], i: usize| l.get(i).copied().flatten();
                self.fused.extend(v.pairs.iter().filter_map(|&(i, j)| {
                    Some((landmark(&observation.landmarks, i)?, landmark(matched, j)?))
                }));
                accepted = Some(LoopEdge {
                    query_frame: frame,
                    match_frame: self.keyframes[k].frame,
                    query_keyframe: id,
                    match_keyframe: k,
                    match_from_query: v.candidate_from_query,
                    matches: v.matches,
                    inliers: v.inliers,
                    similarity: c.similarity,
                    relocalises: self.root(self.keyframes[k].map) != current,
                    match_saved: self.keyframes[k].saved.is_some(),
                });
            }
            break;
        }
        self.found = candidates;
        self.cost.verify += t.elapsed();
        accepted
    }

    /// What loop closure has cost so far, per stage.
    pub fn cost(&self) -> LoopClosureCost {
        self.cost
    }
}

/// The map `map` was merged into, through every merge since (`merged_into[m]` is `m` for a
/// map merged into none).
fn root(merged_into: &[usize], mut map: usize) -> usize {
    while merged_into[map] != map {
        map = merged_into[map];
    }
    map
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A loss begins a map at the next keyframe (never before the first one), several losses
    /// before a keyframe begin one, and no loop links them here.
    #[test]
    fn each_loss_begins_a_map_at_the_next_keyframe() {
        let mut closer = LoopCloser::new(LoopClosureParams::default());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let poses = vec![WorldFromCamera::identity(); 100];
        let keyframe = |frame| KeyframeObservation {
            frame,
            ..Default::default()
        };
        closer.tracking_lost(0);
        assert!(closer.add_keyframe(keyframe(1), &poses, &mut rng).is_none());
        assert_eq!(closer.maps(), 1);
        closer.tracking_lost(5);
        closer.tracking_lost(7);
        closer.map_begins(9);
        assert_eq!(closer.maps(), 1, "a map begins at a keyframe");
        closer.add_keyframe(keyframe(12), &poses, &mut rng);
        assert_eq!(closer.maps(), 2);
        assert_eq!(
            closer.starts,
            vec![MapStart {
                lost: 5,
                first_posed: 9,
                first_keyframe: 1
            }]
        );
        closer.add_keyframe(keyframe(14), &poses, &mut rng);
        assert_eq!(closer.maps(), 2);
        assert_eq!(
            closer.corrected_trajectory(&poses),
            poses,
            "no loop, no change"
        );
    }
}
