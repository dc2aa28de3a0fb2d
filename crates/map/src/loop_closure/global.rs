//! After the loops: every keyframe and landmark of the run adjusted together.
//!
//! The pose graph corrects the keyframes' poses but leaves their landmarks, and each
//! revisited place's landmarks twice over (once per visit). Here the landmarks are moved
//! with the correction of the first keyframe that saw them, the pairs the loops matched are
//! fused into one landmark, and one bundle adjustment over every keyframe's observations
//! refines poses and points at once, as ORB-SLAM's global adjustment after a loop does
//! ("ORB-SLAM: a Versatile and Accurate Monocular SLAM System", Mur-Artal et al., 2015,
//! §VIII). The frames between keyframes move with the keyframe before them.

use monocle_camera::CameraModel;
use monocle_geometry::depth::upper_median;
use monocle_geometry::lie::skew;
use monocle_geometry::{Pose, World, WorldFromCamera};
use monocle_optim::{bundle_adjust, BaOptions, BundleProblem, Observation, PosePrior, RobustLoss};
use nalgebra::{DMatrix, DVector, Matrix6, Point3, Vector6};

use super::LoopCloser;

/// The relative-pose prior weighs as many observations as this (measured on the loop drives:
/// 3 leaves the scale free to wander along the circuit, 100 keeps the pose graph's distortion).
const PRIOR_OBSERVATIONS: f64 = 10.0;
/// Levenberg–Marquardt iterations of the global adjustment.
const ITERATIONS: usize = 10;
/// Huber threshold and outlier threshold (pixels), as the odometry's windows use.
const HUBER_PIXELS: f64 = 3.0;

impl LoopCloser {
    /// [`Self::corrected_trajectory`], then, once a loop was closed in a run with one map
    /// and no saved map, refined by the global adjustment: `landmarks` are the odometry's
    /// landmarks by number in its world (`None` for a rejected one), seen through `camera`.
    pub fn adjusted_trajectory<P: CameraModel + Sync>(
        &mut self,
        poses: &[WorldFromCamera],
        landmarks: &[Option<Point3<f64>>],
        camera: &P,
    ) -> Vec<WorldFromCamera> {
        let corrected = self.corrected_trajectory(poses);
        let whole = self.saved == 0 && self.maps() == 1;
        if !self.params.global_adjustment
            || self.loops.is_empty()
            || !whole
            || self.corrections.len() != self.keyframes.len()
        {
            return corrected;
        }
        let adjusted = self.global_adjustment(&corrected, landmarks, camera, PRIOR_OBSERVATIONS);
        let Some(keyframe_poses) = adjusted else {
            return corrected;
        };
        // Each frame moves with the keyframe at or before it (the first keyframe's, which is
        // held, before it).
        let mut k = 0;
        (0..corrected.len())
            .map(|f| {
                while k + 1 < self.keyframes.len() && self.keyframes[k + 1].frame <= f {
                    k += 1;
                }
                let frame = self.keyframes[k].frame;
                let delta: Pose<World, World> = keyframe_poses[k] * corrected[frame].inverse();
                delta * corrected[f]
            })
            .collect()
    }

    /// The keyframes' poses after the global adjustment from `corrected`, each consecutive
    /// pair held near its relative pose there by `prior_observations` observations' worth
    /// (none at 0), or `None` when it has too little to adjust or does not lower the cost.
    fn global_adjustment<P: CameraModel + Sync>(
        &self,
        corrected: &[WorldFromCamera],
        landmarks: &[Option<Point3<f64>>],
        camera: &P,
        prior_observations: f64,
    ) -> Option<Vec<WorldFromCamera>> {
        let n = landmarks.len();
        // Union–find over the fused pairs; the older landmark stands for both.
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let find = |parent: &mut Vec<u32>, mut l: u32| {
            while parent[l as usize] != l {
                parent[l as usize] = parent[parent[l as usize] as usize];
                l = parent[l as usize];
            }
            l
        };
        for &(a, b) in &self.fused {
            if (a as usize) < n && (b as usize) < n {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
        // Points in keyframe order of first sight, each moved with the correction of the
        // keyframe that saw it first; one observation per keyframe and point.
        const NONE: usize = usize::MAX;
        let mut point_of = vec![NONE; n];
        let mut last_seen_by = Vec::new();
        let mut points = Vec::new();
        let mut observations = Vec::new();
        for (k, keyframe) in self.keyframes.iter().enumerate() {
            for &(l, pixel) in &keyframe.seen {
                let Some(&Some(position)) = landmarks.get(l as usize) else {
                    continue;
                };
                let r = find(&mut parent, l) as usize;
                if point_of[r] == NONE {
                    point_of[r] = points.len();
                    points.push(self.corrections[k].transform_point(&position));
                    last_seen_by.push(NONE);
                }
                let point = point_of[r];
                if last_seen_by[point] != k {
                    last_seen_by[point] = k;
                    observations.push(Observation {
                        camera: k,
                        point,
                        pixel,
                    });
                }
            }
        }
        // A point seen once says nothing of the poses.
        let mut count = vec![0u32; points.len()];
        for o in &observations {
            count[o.point] += 1;
        }
        let mut kept = vec![NONE; points.len()];
        let mut n_kept = 0;
        for (p, &c) in count.iter().enumerate() {
            if c >= 2 {
                kept[p] = n_kept;
                n_kept += 1;
            }
        }
        let points = (points.iter().enumerate())
            .filter_map(|(p, x)| (kept[p] != NONE).then_some(*x))
            .collect();
        observations.retain_mut(|o| {
            o.point = kept[o.point];
            o.point != NONE
        });
        // The first keyframe holds the gauge; the scale is the prior's, or without one the
        // second keyframe's.
        let fixed = if prior_observations > 0.0 { 1 } else { 2 };
        let cameras = self
            .keyframes
            .iter()
            .map(|k| corrected[k.frame].inverse())
            .collect();
        let fixed_cameras = (0..self.keyframes.len()).map(|k| k < fixed).collect();
        let mut problem = BundleProblem {
            cameras,
            points,
            observations,
            fixed_cameras,
            fixed_points: vec![],
            prior: None,
        };
        if prior_observations > 0.0 {
            problem.prior = relative_pose_prior(&problem, camera, prior_observations);
        }
        let options = BaOptions {
            loss: RobustLoss::Huber(HUBER_PIXELS),
            max_iterations: ITERATIONS,
            outlier_threshold: HUBER_PIXELS,
            ..BaOptions::default()
        };
        let summary = bundle_adjust(&mut problem, camera, &options).ok()?;
        (summary.final_cost < summary.initial_cost)
            .then(|| problem.cameras.iter().map(|c| c.inverse()).collect())
    }
}

/// A prior holding each keyframe's pose relative to the one before it where the pose graph
/// put it: the odometry's relative motion, corrected. The error of the pair `(k, k + 1)`
/// under the left update `T = exp(δ) T̄` is `log(T₁ T₀⁻¹ (T̄₁ T̄₀⁻¹)⁻¹) ≈ δ₁ − Ad(T̄₁ T̄₀⁻¹) δ₀`,
/// weighted as `weight` observations would weigh it: a pixel's worth of rotation is `1 / f`
/// rad, of translation `d / f` m at the median depth `d`.
fn relative_pose_prior<P: CameraModel>(
    problem: &BundleProblem,
    camera: &P,
    weight: f64,
) -> Option<PosePrior> {
    let n = problem.cameras.len();
    if n < 2 {
        return None;
    }
    let mut depths: Vec<f64> = (problem.observations.iter())
        .map(|o| {
            problem.cameras[o.camera]
                .transform_point(&problem.points[o.point])
                .z
        })
        .filter(|z| z.is_finite() && *z > 0.0)
        .collect();
    let depth = upper_median(&mut depths)?;
    let focal = camera.intrinsics().mean_focal();
    let (w_rotation, w_translation) = (weight * focal * focal, weight * (focal / depth).powi(2));
    let w = Matrix6::from_diagonal(&Vector6::new(
        w_rotation,
        w_rotation,
        w_rotation,
        w_translation,
        w_translation,
        w_translation,
    ));
    let mut information = DMatrix::zeros(6 * n, 6 * n);
    for k in 0..n - 1 {
        let relative = problem.cameras[k + 1] * problem.cameras[k].inverse();
        let (r, t) = (relative.rotation().matrix(), relative.translation());
        let mut adjoint = Matrix6::zeros();
        adjoint.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
        adjoint.fixed_view_mut::<3, 3>(3, 3).copy_from(r);
        adjoint
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(skew(t) * r));
        let wa = w * adjoint;
        let (a, b) = (6 * k, 6 * (k + 1));
        let mut add = |row: usize, col: usize, m: Matrix6<f64>| {
            let mut v = information.fixed_view_mut::<6, 6>(row, col);
            v += m;
        };
        add(a, a, adjoint.transpose() * wa);
        add(b, b, w);
        add(a, b, -wa.transpose());
        add(b, a, -wa);
    }
    Some(PosePrior {
        cameras: (0..n).collect(),
        means: problem.cameras.clone(),
        information,
        gradient: DVector::zeros(6 * n),
    })
}

#[cfg(test)]
mod tests {
    use super::super::{Keyframe, LoopEdge};
    use super::*;
    use monocle_camera::{Camera, Intrinsics};
    use monocle_geometry::{Camera as CameraFrame, CameraFromWorld, Sim3};
    use nalgebra::{Point2, Rotation3, Vector3};

    /// A 640x480 pinhole camera of focal length 400 px.
    fn vga_camera() -> Camera {
        Camera::pinhole(
            640,
            480,
            Intrinsics::new(400.0, 400.0, 320.0, 240.0).unwrap(),
        )
        .unwrap()
    }

    /// A camera `z` along a straight road, looking along it (+z).
    fn on_road(z: f64) -> WorldFromCamera {
        Pose::from_parts(Rotation3::identity(), Vector3::new(0.0, 0.0, z))
    }

    /// Two visits of one road: the second's keyframes and landmarks drifted together (so the
    /// odometry agrees with itself) and its landmarks numbered anew. Fusing the pairs the loop
    /// matched pulls the second visit onto the first; without them it stays where it drifted.
    #[test]
    fn fused_landmarks_pull_a_drifted_revisit_onto_the_first_visit() {
        let camera = vga_camera();
        let truth: Vec<Point3<f64>> = (0..300)
            .map(|i| {
                let f = i as f64;
                Point3::new((f * 0.7).sin() * 6.0, (f * 0.3).cos() * 3.0, f * 0.1 + 16.0)
            })
            .collect();
        let n = truth.len() as u32;
        let first: Vec<WorldFromCamera> = (0..8).map(|k| on_road(k as f64 * 1.5)).collect();
        // The second visit's odometry drifted by half a metre and a degree, its landmarks
        // with it.
        let drifted: Pose<World, World> = Pose::from_parts(
            Rotation3::from_axis_angle(&Vector3::y_axis(), 0.017),
            Vector3::new(0.3, 0.0, 0.4),
        );
        let second: Vec<WorldFromCamera> = first.iter().map(|p| drifted * *p).collect();
        let mut landmarks: Vec<Option<Point3<f64>>> = truth.iter().map(|p| Some(*p)).collect();
        landmarks.extend(truth.iter().map(|p| Some(drifted.transform_point(p))));
        let mut closer = LoopCloser::new(Default::default());
        let mut poses = Vec::new();
        for (lap, visit) in [&first, &second].into_iter().enumerate() {
            for (k, odometry) in visit.iter().enumerate() {
                let true_camera = first[k].inverse();
                let seen = (0..n)
                    .filter_map(|l| {
                        let px =
                            camera.project(&true_camera.transform_point(&truth[l as usize]))?;
                        Some((l + lap as u32 * n, px))
                    })
                    .collect();
                closer.keyframes.push(Keyframe {
                    frame: poses.len(),
                    points: vec![],
                    landmarks: vec![],
                    seen,
                    map: 0,
                    saved: None,
                });
                poses.push(*odometry);
            }
        }
        closer.corrections = vec![Sim3::identity(); poses.len()];
        closer.loops.push(LoopEdge {
            query_frame: 8,
            match_frame: 0,
            query_keyframe: 8,
            match_keyframe: 0,
            match_from_query: Sim3::<CameraFrame, CameraFrame>::identity(),
            matches: 0,
            inliers: 0,
            similarity: 1.0,
            relocalises: false,
            match_saved: false,
        });
        let error = |adjusted: &[WorldFromCamera]| {
            (8..16)
                .map(|k| (adjusted[k].translation() - first[k - 8].translation()).norm())
                .fold(0.0, f64::max)
        };
        let alone = closer
            .global_adjustment(&poses, &landmarks, &camera, 0.0)
            .unwrap();
        closer.fused = (0..n).map(|l| (l, l + n)).collect();
        let fused = closer
            .global_adjustment(&poses, &landmarks, &camera, 0.0)
            .unwrap();
        assert!(error(&poses) > 0.4, "{}", error(&poses));
        assert!(error(&alone) > 0.4, "alone: {}", error(&alone));
        assert!(error(&fused) < 1e-3, "fused: {}", error(&fused));
    }

    /// The prior costs nothing for a motion of the whole world (every relative pose kept)
    /// and costs moving one keyframe alone.
    #[test]
    fn the_relative_pose_prior_holds_relative_poses_only() {
        let camera = vga_camera();
        let cameras: Vec<CameraFromWorld> = (0..6)
            .map(|k| {
                let yaw = Rotation3::from_axis_angle(&Vector3::y_axis(), 0.3 * k as f64);
                Pose::from_parts(yaw, Vector3::new(0.2 * k as f64, 0.1, 1.5 * k as f64)).inverse()
            })
            .collect();
        let points = vec![Point3::new(0.0, 0.0, 10.0)];
        let observations = (0..6)
            .map(|camera| Observation {
                camera,
                point: 0,
                pixel: Point2::new(320.0, 240.0),
            })
            .collect();
        let problem = BundleProblem::new(cameras.clone(), points, observations);
        let prior = relative_pose_prior(&problem, &camera, 10.0).unwrap();
        let cost = |moved: &[CameraFromWorld]| {
            let mut d = DVector::zeros(6 * moved.len());
            for (k, (m, c)) in moved.iter().zip(&cameras).enumerate() {
                let rel = *m * c.inverse();
                let xi = monocle_geometry::lie::se3_log(rel.rotation(), rel.translation());
                d.fixed_rows_mut::<6>(6 * k).copy_from(&xi);
            }
            d.dot(&(&prior.information * &d))
        };
        let world: Pose<World, World> = Pose::from_parts(
            Rotation3::from_euler_angles(1e-4, -2e-4, 3e-4),
            Vector3::new(1e-4, 2e-4, -1e-4),
        );
        let whole: Vec<CameraFromWorld> = cameras.iter().map(|c| *c * world).collect();
        let mut one = cameras.clone();
        one[3] = one[3] * world;
        assert!(cost(&one) > 0.1, "{}", cost(&one));
        assert!(
            cost(&whole) < 1e-6 * cost(&one),
            "{} {}",
            cost(&whole),
            cost(&one)
        );
    }
}
