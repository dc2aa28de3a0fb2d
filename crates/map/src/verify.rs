//! Geometric verification of a retrieved place: its descriptors matched to the query's, then
//! a similarity between the two keyframes' 3D points by RANSAC, scored by the angle at which
//! each camera would see the other's points moved by it.
//!
//! A similarity, not a rigid motion: a monocular map's scale has drifted between the two
//! visits. The test is on angles in both cameras, not on 3D distances, since a monocular
//! point's depth is far less certain than its direction.

use monocle_features::Descriptor;
use monocle_geometry::ransac::{ransac, Estimator, RansacParams};
use monocle_geometry::{umeyama, Camera, Sim3};
use nalgebra::{Point3, Vector3};
use rand::RngExt;

/// What a keyframe offers a verification: its descriptors, and for each the 3D point it
/// observes in the keyframe's camera frame (`None` for a corner without a landmark).
#[derive(Debug, Clone, Copy)]
pub struct KeyframeView<'a> {
    /// The descriptors.
    pub descriptors: &'a [Descriptor],
    /// One per descriptor: its landmark in the keyframe's camera frame.
    pub points: &'a [Option<Point3<f64>>],
}

/// Settings of a verification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerifyParams {
    /// The largest Hamming distance of a descriptor match.
    pub max_hamming: u32,
    /// A match's distance must be below this fraction of the second best's (Lowe's ratio).
    pub ratio: f32,
    /// The largest angle (radians) at which a moved point may be seen from where it was
    /// observed, in both cameras, to be an inlier.
    pub max_angle: f64,
    /// RANSAC iterations at most.
    pub iterations: usize,
    /// Inliers needed to accept the similarity.
    pub min_inliers: usize,
    /// The query camera must be nearer the candidate's than this fraction of the inliers'
    /// median depth: a place revisited, not the same far structure seen from far apart
    /// (whose poorly triangulated depths would make a poor constraint).
    pub max_translation_ratio: f64,
}

impl Default for VerifyParams {
    fn default() -> Self {
        Self {
            max_hamming: 64,
            ratio: 0.8,
            max_angle: 0.01,
            iterations: 300,
            min_inliers: 30,
            max_translation_ratio: 0.4,
        }
    }
}

/// A verified similarity between two keyframes.
#[derive(Debug, Clone, PartialEq)]
pub struct Verified {
    /// Maps the query keyframe's camera frame into the candidate's.
    pub candidate_from_query: Sim3<Camera, Camera>,
    /// Descriptor matches with a 3D point on both sides.
    pub matches: usize,
    /// Of those, the similarity's inliers.
    pub inliers: usize,
    /// The inliers: (the query's descriptor, the candidate's descriptor).
    pub pairs: Vec<(usize, usize)>,
}

/// The index of the nearest descriptor of `to` with a point, if it passes the distance and
/// ratio tests.
fn nearest(d: &Descriptor, to: &KeyframeView, params: &VerifyParams) -> Option<usize> {
    let (mut best, mut second) = ((u32::MAX, usize::MAX), u32::MAX);
    for (j, (e, p)) in to.descriptors.iter().zip(to.points).enumerate() {
        if p.is_none() {
            continue;
        }
        let h = d.hamming(e);
        if h < best.0 {
            second = best.0;
            best = (h, j);
        } else if h < second {
            second = h;
        }
    }
    let passes = best.0 <= params.max_hamming
        && (second == u32::MAX || (best.0 as f32) < params.ratio * second as f32);
    passes.then_some(best.1)
}

/// Mutual nearest-neighbour matches between the points of `a` and `b`, as index pairs.
pub fn match_descriptors(
    a: &KeyframeView,
    b: &KeyframeView,
    params: &VerifyParams,
) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (i, (d, p)) in a.descriptors.iter().zip(a.points).enumerate() {
        if p.is_none() {
            continue;
        }
        let Some(j) = nearest(d, b, params) else {
            continue;
        };
        if nearest(&b.descriptors[j], a, params) == Some(i) {
            out.push((i, j));
        }
    }
    out
}

/// RANSAC over 3D–3D matches: minimal samples of three points (Umeyama), the residual the
/// larger of the two viewing angles (radians).
struct SimilarityEstimator<'a> {
    query: &'a [Point3<f64>],
    candidate: &'a [Point3<f64>],
}

fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

impl Estimator for SimilarityEstimator<'_> {
    type Model = Sim3<Camera, Camera>;
    const MIN_SAMPLES: usize = 3;

    fn len(&self) -> usize {
        self.query.len()
    }

    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Self::Model>) {
        let q: Vec<_> = sample.iter().map(|&i| self.query[i]).collect();
        let c: Vec<_> = sample.iter().map(|&i| self.candidate[i]).collect();
        out.extend(umeyama(&q, &c, true));
    }

    fn fit_inliers(&self, inliers: &[usize], _seed: &Self::Model) -> Option<Self::Model> {
        let q: Vec<_> = inliers.iter().map(|&i| self.query[i]).collect();
        let c: Vec<_> = inliers.iter().map(|&i| self.candidate[i]).collect();
        umeyama(&q, &c, true)
    }

    fn residual(&self, model: &Self::Model, i: usize) -> f64 {
        let (q, c) = (self.query[i], self.candidate[i]);
        let in_candidate = model.transform_point(&q);
        let in_query = model.inverse().transform_point(&c);
        angle(&in_candidate.coords, &c.coords).max(angle(&in_query.coords, &q.coords))
    }
}

/// Verifies that `query` sees the place `candidate` saw: the similarity between them with
/// at least `min_inliers` inliers, or `None`.
pub fn verify<R: RngExt + ?Sized>(
    query: &KeyframeView,
    candidate: &KeyframeView,
    params: &VerifyParams,
    rng: &mut R,
) -> Option<Verified> {
    let matches = match_descriptors(query, candidate, params);
    if matches.len() < params.min_inliers.max(3) {
        return None;
    }
    let point = |v: &KeyframeView, i: usize| v.points[i].unwrap_or_else(Point3::origin);
    let q: Vec<_> = matches.iter().map(|&(i, _)| point(query, i)).collect();
    let c: Vec<_> = matches.iter().map(|&(_, j)| point(candidate, j)).collect();
    let estimator = SimilarityEstimator {
        query: &q,
        candidate: &c,
    };
    let ransac_params = RansacParams {
        threshold: params.max_angle,
        confidence: 0.999,
        max_iterations: params.iterations,
        min_iterations: params.iterations.min(20),
        local_optimisation: true,
    };
    let found = ransac(&estimator, &ransac_params, rng).ok()?;
    if found.num_inliers < params.min_inliers || !found.model.is_valid() {
        return None;
    }
    let mut depths: Vec<f64> = c
        .iter()
        .zip(&found.inliers)
        .filter(|(_, &inlier)| inlier)
        .map(|(p, _)| p.coords.norm())
        .collect();
    depths.sort_by(f64::total_cmp);
    let median_depth = depths[depths.len() / 2];
    let apart = found.model.translation.norm();
    (apart <= params.max_translation_ratio * median_depth).then(|| Verified {
        candidate_from_query: found.model,
        matches: matches.len(),
        inliers: found.num_inliers,
        pairs: (matches.iter().zip(&found.inliers))
            .filter_map(|(&m, &inlier)| inlier.then_some(m))
            .collect(),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::Rotation3;
    use rand::SeedableRng;

    /// A pseudo-random descriptor, one per seed.
    pub(crate) fn descriptor(seed: u64) -> Descriptor {
        let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x1234_5678;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        Descriptor([next(), next(), next(), next()])
    }

    /// A query keyframe seeing 80 of a candidate's points through a known similarity, 20 of
    /// them mismatched, is verified with that similarity; unrelated descriptors are not.
    #[test]
    fn a_known_similarity_is_verified_and_a_stranger_is_not() {
        let truth = Sim3::<Camera, Camera>::new(
            0.7,
            Rotation3::from_euler_angles(0.02, 0.3, -0.01),
            Vector3::new(0.5, -0.1, 0.8),
        );
        let candidate_points: Vec<Point3<f64>> = (0..100)
            .map(|i| {
                let f = i as f64;
                Point3::new(
                    (f * 0.37).sin() * 4.0,
                    (f * 0.11).cos() - 0.5,
                    6.0 + (f * 0.7).sin() * 3.0,
                )
            })
            .collect();
        let candidate_desc: Vec<_> = (0..100).map(descriptor).collect();
        let inverse = truth.inverse();
        // The query: the first 80 points, moved into its frame; 20 of them with the wrong
        // point (a mismatch the descriptors cannot tell).
        let query_points: Vec<Option<Point3<f64>>> = (0..80)
            .map(|i| {
                let p = if i % 4 == 0 {
                    candidate_points[(i + 37) % 100] + Vector3::new(1.0, 0.5, 2.0)
                } else {
                    candidate_points[i]
                };
                Some(inverse.transform_point(&p))
            })
            .collect();
        let mut query_desc: Vec<_> = candidate_desc[..80].to_vec();
        for (k, d) in query_desc.iter_mut().enumerate() {
            d.0[k % 4] ^= 0xff << (k % 50); // A few bits changed.
        }
        let cand_points: Vec<_> = candidate_points.iter().copied().map(Some).collect();
        let (q, c) = (
            KeyframeView {
                descriptors: &query_desc,
                points: &query_points,
            },
            KeyframeView {
                descriptors: &candidate_desc,
                points: &cand_points,
            },
        );
        let params = VerifyParams::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let v = verify(&q, &c, &params, &mut rng).expect("verified");
        assert_eq!(v.matches, 80);
        assert_eq!(v.inliers, 60);
        let error = (v.candidate_from_query.inverse() * truth).tangent().norm();
        assert!(error < 1e-9, "{error}");
        // The same seed, the same answer.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        assert_eq!(verify(&q, &c, &params, &mut rng), Some(v));
        // Strangers: other descriptors match nothing.
        let strangers: Vec<_> = (1000..1080).map(descriptor).collect();
        let s = KeyframeView {
            descriptors: &strangers,
            points: &query_points,
        };
        assert!(verify(&s, &c, &params, &mut rng).is_none());
        // Descriptors without points are never matched.
        let none = vec![None; 80];
        let blind = KeyframeView {
            descriptors: &query_desc,
            points: &none,
        };
        assert!(match_descriptors(&blind, &c, &params).is_empty());
    }
}
