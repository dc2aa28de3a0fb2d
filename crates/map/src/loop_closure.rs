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
use monocle_optim::{optimise_pose_graph, PoseGraphEdge, WorldFromKeyframe};
use nalgebra::{Point3, SVector};
use rand::RngExt;

use crate::places::{PlaceIndex, PlaceMatch, QueryWorkspace};
use crate::verify::{verify, KeyframeView, VerifyParams};

/// A loop edge's weight relative to an odometry edge's.
const LOOP_WEIGHT: f64 = 0.1;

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

#[derive(Debug, Clone, PartialEq)]
struct Keyframe {
    frame: usize,
    points: Vec<Option<Point3<f64>>>,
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
}

impl LoopCloser {
    /// An empty memory.
    pub fn new(params: LoopClosureParams) -> Self {
        Self {
            params,
            index: PlaceIndex::new(),
            ..Self::default()
        }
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
        let edge = self.find_loop(id, &observation, poses, rng);
        self.index.add(&observation.descriptors);
        self.keyframes.push(Keyframe {
            frame: observation.frame,
            points: observation.points,
        });
        let edge = edge?;
        self.loops.push(edge);
        let due = self
            .optimised_at
            .is_none_or(|k| id >= k + self.params.optimise_every);
        let optimisation = due.then(|| self.optimise(poses)).flatten();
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
        let eligible = |q: u32| {
            keyframes[q as usize].frame + p.min_frames_apart <= frame
                && q as usize + p.min_keyframes_apart <= id
        };
        self.index.query(
            &observation.descriptors,
            eligible,
            p.candidates,
            &mut self.query_ws,
            &mut self.found,
        );
        if self.found.is_empty() {
            return None;
        }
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
                accepted = Some(LoopEdge {
                    query_frame: frame,
                    match_frame: self.keyframes[k].frame,
                    query_keyframe: id,
                    match_keyframe: k,
                    match_from_query: v.candidate_from_query,
                    matches: v.matches,
                    inliers: v.inliers,
                    similarity: c.similarity,
                });
            }
            break;
        }
        self.found = candidates;
        accepted
    }

    /// Whether the odometry allows keyframe `matched` and the query to see one place: their
    /// distance is within the drift allowed ([`Self::drift_allowance`]) plus the distance a
    /// verification accepts between the cameras (a fraction of the query's median depth).
    /// Cheap, so that a place which cannot be the query's is never verified.
    fn reachable(
        &self,
        matched: usize,
        observation: &KeyframeObservation,
        poses: &[WorldFromCamera],
    ) -> bool {
        let (Some(a), Some(b)) = (
            poses.get(self.keyframes[matched].frame),
            poses.get(observation.frame),
        ) else {
            return false;
        };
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
        (b.centre() - a.centre()).norm()
            <= self.drift_allowance(matched, observation.frame, poses) + view
    }

    /// How far the odometry may have drifted between keyframe `matched` and `frame`:
    /// `max_drift` of the path driven between them, plus a typical keyframe step.
    fn drift_allowance(&self, matched: usize, frame: usize, poses: &[WorldFromCamera]) -> f64 {
        let centres: Vec<_> = self.keyframes[matched..]
            .iter()
            .filter_map(|k| poses.get(k.frame).map(|p| p.centre()))
            .chain(poses.get(frame).map(|p| p.centre()))
            .collect();
        let steps: Vec<f64> = centres.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let path: f64 = steps.iter().sum();
        self.params.max_drift * path + path / steps.len().max(1) as f64
    }

    /// Whether a loop from keyframe `matched` to the query at `frame`, measured as
    /// `matched_from_query`, agrees with the odometry within its drift: the two relative
    /// positions differ by at most [`Self::drift_allowance`].
    fn within_drift(
        &self,
        matched: usize,
        frame: usize,
        matched_from_query: &Sim3<Camera, Camera>,
        poses: &[WorldFromCamera],
    ) -> bool {
        let (Some(a), Some(b)) = (poses.get(self.keyframes[matched].frame), poses.get(frame))
        else {
            return false;
        };
        // Where the odometry puts the query in the matched keyframe's frame, against where the
        // loop does.
        let odometry = a.inverse().transform_point(&b.centre());
        let measured = Point3::from(matched_from_query.translation);
        (odometry - measured).norm() <= self.drift_allowance(matched, frame, poses)
    }

    /// Optimises the pose graph of every keyframe from the odometry's `poses`; keeps the
    /// corrections.
    fn optimise(&mut self, poses: &[WorldFromCamera]) -> Option<Optimisation> {
        let vo: Vec<WorldFromKeyframe> = self
            .keyframes
            .iter()
            .map(|k| Some(Sim3::from_pose(poses.get(k.frame)?)))
            .collect::<Option<_>>()?;
        let steps: Vec<f64> = vo
            .windows(2)
            .map(|w| (w[1].translation - w[0].translation).norm())
            .collect();
        let mut sorted = steps.clone();
        sorted.sort_by(f64::total_cmp);
        let typical = sorted
            .get(sorted.len() / 2)
            .copied()
            .unwrap_or(1.0)
            .max(1e-6);
        // One over the standard deviations of (rotation, translation, log scale): a degree
        // in twenty keyframes' rotation, a twentieth of a typical step, half a percent of
        // scale.
        let weight = SVector::<f64, 7>::from_column_slice(&[
            500.0,
            500.0,
            500.0,
            20.0 / typical,
            20.0 / typical,
            20.0 / typical,
            200.0,
        ]);
        let mut edges: Vec<PoseGraphEdge> = (1..vo.len())
            .map(|k| PoseGraphEdge {
                from: k - 1,
                to: k,
                measured: vo[k - 1].inverse() * vo[k],
                weight,
            })
            .collect();
        edges.extend(self.loops.iter().map(|l| PoseGraphEdge {
            from: l.match_keyframe,
            to: l.query_keyframe,
            measured: l.match_from_query,
            // A tenth of the odometry's weight: a loop edge comes from one pair of views of
            // landmarks whose depths are uncertain, an odometry edge from a window adjusted
            // over many frames; and the second lap yields a loop edge per keyframe, all
            // seeing the first lap through the same map (measured on the rendered loop
            // drive: 1× gives 0.47 m on seed 2, 0.3× 0.29 m, 0.1× 0.24 m, 0.03× 0.23 m).
            weight: weight * LOOP_WEIGHT,
        }));
        let mut nodes = vo.clone();
        let summary =
            optimise_pose_graph(&mut nodes, &edges, 0, self.params.max_iterations).ok()?;
        self.corrections = nodes
            .iter()
            .zip(&vo)
            .map(|(corrected, odometry)| *corrected * odometry.inverse())
            .collect();
        let last = vo.len() - 1;
        self.optimised_at = Some(last);
        Some(Optimisation {
            keyframes: vo.len(),
            loops: self.loops.len(),
            initial_cost: summary.initial_cost,
            final_cost: summary.final_cost,
            iterations: summary.iterations,
            shift: (nodes[last].translation - vo[last].translation).norm(),
            scale: nodes[last].scale / vo[last].scale,
        })
    }

    /// `pose` corrected by the newest correction (the odometry's newest pose as a corrected
    /// trajectory would report it now); `pose` itself before any loop.
    pub fn corrected_online(&self, pose: &WorldFromCamera) -> WorldFromCamera {
        match self.corrections.last() {
            None => *pose,
            Some(c) => (*c * Sim3::from_pose(pose)).rigid(),
        }
    }

    /// Every frame of `poses` (the odometry's final estimates) corrected: the pose graph
    /// optimised once more over them, each frame moved with the keyframe at or before it. With
    /// no loop, `poses` as they are.
    pub fn corrected_trajectory(&mut self, poses: &[WorldFromCamera]) -> Vec<WorldFromCamera> {
        if self.loops.is_empty() || self.optimise(poses).is_none() {
            return poses.to_vec();
        }
        let mut k = 0;
        poses
            .iter()
            .enumerate()
            .map(|(f, pose)| {
                while k + 1 < self.keyframes.len() && self.keyframes[k + 1].frame <= f {
                    k += 1;
                }
                (self.corrections[k] * Sim3::from_pose(pose)).rigid()
            })
            .collect()
    }
}
