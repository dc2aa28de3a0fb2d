//! The pose graph over every keyframe (odometry edges, loop edges), and the correction it
//! gives each frame.

use monocle_geometry::{Sim3, WorldFromCamera};
use monocle_optim::{optimise_pose_graph, PoseGraphEdge, WorldFromKeyframe};
use nalgebra::SVector;

use super::{LoopCloser, Optimisation, LOOP_WEIGHT, LOSS_WEIGHT};

impl LoopCloser {
    /// Optimises the pose graph of every keyframe from the odometry's `poses`; keeps the
    /// corrections.
    pub(super) fn optimise(&mut self, poses: &[WorldFromCamera]) -> Option<Optimisation> {
        let vo: Vec<WorldFromKeyframe> = self
            .keyframes
            .iter()
            .map(|k| Some(Sim3::from_pose(k.saved.as_ref().or(poses.get(k.frame))?)))
            .collect::<Option<_>>()?;
        // The run's keyframes follow a saved map's, which the graph holds as saved.
        let run = self.saved;
        let steps: Vec<f64> = vo[run..]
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
        let mut edges: Vec<PoseGraphEdge> = (run + 1..vo.len())
            .map(|k| PoseGraphEdge {
                from: k - 1,
                to: k,
                measured: vo[k - 1].inverse() * vo[k],
                weight: if self.keyframes[k].map == self.keyframes[k - 1].map {
                    weight
                } else {
                    weight * LOSS_WEIGHT
                },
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
        let summary = optimise_pose_graph(
            &mut nodes,
            &edges,
            0..run.max(1),
            self.params.max_iterations,
        )
        .ok()?;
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
        // The run's keyframes only (a saved map's come first).
        let mut k = self.saved;
        let mut m = 0;
        let mut corrected: Vec<WorldFromCamera> = poses
            .iter()
            .enumerate()
            .map(|(f, pose)| {
                while k + 1 < self.keyframes.len() && self.keyframes[k + 1].frame <= f {
                    k += 1;
                }
                while self
                    .starts
                    .get(m)
                    .is_some_and(|s| self.keyframes[s.first_keyframe].frame <= f)
                {
                    m += 1;
                }
                // Frames posed against a new map before its first keyframe move with it.
                let correction = match self.starts.get(m) {
                    Some(s) if f >= s.first_posed => self.corrections[s.first_keyframe],
                    _ => self.corrections[k],
                };
                (correction * Sim3::from_pose(pose)).rigid()
            })
            .collect();
        for s in &self.starts {
            bridge(&mut corrected, s.lost, s.first_posed);
        }
        corrected
    }
}

/// Poses frames `from..to` (only extrapolated through a loss of tracking) again, on the way
/// from frame `from - 1`'s corrected pose to frame `to`'s: the rotation turned and the
/// centre moved in proportion. The two ends are corrected into one map, the guess between
/// them no longer joins them.
fn bridge(poses: &mut [WorldFromCamera], from: usize, to: usize) {
    let (Some(start), Some(&end)) = (
        from.checked_sub(1).and_then(|f| poses.get(f)),
        poses.get(to),
    ) else {
        return;
    };
    let start = Sim3::from_pose(start);
    let step = (start.inverse() * Sim3::from_pose(&end)).tangent();
    let n = (to - from + 1) as f64;
    for (i, pose) in poses[from..to].iter_mut().enumerate() {
        *pose = start.retract(&(step * ((i + 1) as f64 / n))).rigid();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use monocle_geometry::Pose;
    use nalgebra::{Rotation3, Vector3};

    /// The frames between two corrected ends are posed on the way from one to the other: a
    /// quarter turn and 4 m over frames 3..6 go in equal steps.
    #[test]
    fn a_bridge_joins_its_ends_in_equal_steps() {
        let mut poses: Vec<WorldFromCamera> = (0..10)
            .map(|i| Pose::from_parts(Rotation3::identity(), Vector3::new(0.0, 0.0, i as f64)))
            .collect();
        let turned = Rotation3::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2);
        for (i, p) in poses.iter_mut().enumerate().skip(6) {
            *p = Pose::from_parts(turned, Vector3::new(0.0, 0.0, 2.0 + i as f64));
        }
        // 3..6 are junk (a frozen guess) before the bridge.
        for p in &mut poses[3..6] {
            *p = Pose::from_parts(Rotation3::identity(), Vector3::new(50.0, 0.0, 0.0));
        }
        bridge(&mut poses, 3, 6);
        for (k, f) in (3..6).enumerate() {
            let t = (k + 1) as f64 / 4.0;
            let angle = poses[f].rotation().angle();
            assert!(
                (angle - t * std::f64::consts::FRAC_PI_2).abs() < 1e-9,
                "{f}: {angle}"
            );
            // In the start's frame the centre moves along the straight step (0, 0, 6).
            let local = poses[2].inverse().transform_point(&poses[f].centre());
            assert!(
                (local.coords - Vector3::new(0.0, 0.0, 6.0 * t)).norm() < 1e-9,
                "{f}: {local}"
            );
        }
        assert_eq!(poses[6].rotation(), &turned);
        // Nothing to bridge from before the first frame or to beyond the last.
        let before = poses.clone();
        bridge(&mut poses, 0, 3);
        bridge(&mut poses, 8, 12);
        assert_eq!(poses, before);
    }
}
