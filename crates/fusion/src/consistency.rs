//! Do vision and odometry describe the same motion? Checked before their fusion is trusted.
//!
//! Two tests, over the frame steps where both sources have a step:
//! - **Direction of travel** (a planar hand-eye calibration of the mounting's yaw): each
//!   visual step, seen through the configured mounting in the vehicle frame, should point
//!   where the odometry says the vehicle went (forward, turned by half the step's heading
//!   change). The weighted mean of the angle between them is the yaw the configured mounting
//!   is off by; a camera looking out of the side of a car configured as looking forward is off
//!   by 90°, and its fused trajectory runs sideways.
//! - **Standstill**: odometry that says the vehicle stood still while vision saw it move (a
//!   log of zeros, a frozen counter, a clock that does not match the frames').
//!
//! Either finding makes the fused trajectory worse than vision alone; the caller says so.

use serde::Serialize;

use crate::fuse::{usable_step, VehicleView};
use crate::{FusionConfig, OdometryStep, VisualFrame};
use monocle_geometry::WorldFromCamera;

/// Frame steps compared, below which no finding is made.
pub const MIN_COMPARED_STEPS: usize = 10;

/// A mounting yaw off by more than this (degrees) is a finding.
pub const MAX_MOUNTING_YAW_OFFSET_DEG: f64 = 15.0;

/// The coherence the direction test needs to speak: the length of the weighted mean of the
/// steps' unit angle vectors (1 when every step agrees).
pub const MIN_DIRECTION_COHERENCE: f64 = 0.5;

/// The share of the steps vision saw moving on which the odometry stood still, above which
/// that is a finding.
pub const MAX_STILL_FRACTION: f64 = 0.5;

/// What vision and odometry say of each other over a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Consistency {
    /// Frame steps where both sources moved, compared for the direction of travel.
    pub compared_steps: usize,
    /// The yaw (degrees, counter-clockwise about up) from the VO's direction of travel, seen
    /// through the configured mounting, to the odometry's: how far the configured mounting's
    /// yaw is off. Near 0 when the mounting is right.
    pub mounting_yaw_offset_deg: Option<f64>,
    /// How well the compared steps agree on that offset: 1 when all agree, near 0 when they
    /// scatter.
    pub direction_coherence: Option<f64>,
    /// The camera's yaw on the vehicle (the `mounting_rpy_deg` yaw) the data imply.
    pub estimated_mounting_yaw_deg: Option<f64>,
    /// Frame steps on which vision saw the vehicle move.
    pub vision_moving_steps: usize,
    /// Of those, the steps on which the odometry says it stood still.
    pub odometry_still_steps: usize,
    /// What is wrong, a sentence a finding; empty when the two agree.
    pub problems: Vec<String>,
}

impl Consistency {
    /// Whether the two sources agree.
    pub fn is_consistent(&self) -> bool {
        self.problems.is_empty()
    }
}

/// The value at quantile `q` of `values` (sorted in place); 0 when empty.
fn quantile(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * q).round() as usize]
}

/// Tests the VO's poses (`visual`, with what each frame is worth, `frames`) against the
/// odometry of each frame step (`odometry[k]` is step `k → k+1`), as [`crate::fuse`] would
/// combine them with `config`.
pub fn check_consistency(
    visual: &[WorldFromCamera],
    frames: &[VisualFrame],
    odometry: &[Option<OdometryStep>],
    config: &FusionConfig,
) -> Consistency {
    let n = visual.len().min(frames.len()).min(odometry.len() + 1);
    let view = VehicleView::of(&visual[..n], config);
    // (visual displacement in the vehicle frame, odometry step) per usable step.
    let pairs: Vec<_> = (1..n)
        .filter(|&k| usable_step(frames, k))
        .filter_map(|k| odometry[k - 1].map(|o| (view.step(k - 1, k).0.displacement, o)))
        .filter(|(d, o)| d.iter().all(|v| v.is_finite()) && o.distance.is_finite())
        .collect();
    let visual_length = |d: &nalgebra::Vector2<f64>| d.norm();
    let typical_visual = quantile(
        &mut pairs
            .iter()
            .map(|(d, _)| visual_length(d))
            .collect::<Vec<_>>(),
        0.75,
    );
    let typical_odometry = quantile(
        &mut pairs
            .iter()
            .map(|(_, o)| o.distance.abs())
            .collect::<Vec<_>>(),
        0.75,
    );
    let moving: Vec<_> = pairs
        .iter()
        .filter(|(d, _)| typical_visual > 0.0 && visual_length(d) > 0.25 * typical_visual)
        .collect();
    let still_below = (0.01 * typical_odometry).max(1e-3);
    let still = moving
        .iter()
        .filter(|(_, o)| o.distance.abs() < still_below)
        .count();

    // Direction: the angle from each visual step to the odometry's, weighted by both lengths.
    let (mut sum_cos, mut sum_sin, mut weight, mut compared) = (0.0, 0.0, 0.0, 0);
    for (d, o) in &moving {
        if o.distance.abs() < still_below {
            continue;
        }
        let half_turn = 0.5 * o.yaw.unwrap_or(0.0);
        let odo = nalgebra::Vector2::new(half_turn.cos(), half_turn.sin()) * o.distance;
        let w = d.norm() * odo.norm();
        let angle = (d.x * odo.y - d.y * odo.x).atan2(d.dot(&odo));
        sum_cos += w * angle.cos();
        sum_sin += w * angle.sin();
        weight += w;
        compared += 1;
    }
    let direction = (compared >= MIN_COMPARED_STEPS && weight > 0.0).then(|| {
        (
            sum_sin.atan2(sum_cos).to_degrees(),
            (sum_cos.hypot(sum_sin) / weight).clamp(0.0, 1.0),
        )
    });
    let configured_yaw = config.mounting_rpy_deg[2];
    let mut consistency = Consistency {
        compared_steps: compared,
        mounting_yaw_offset_deg: direction.map(|d| d.0),
        direction_coherence: direction.map(|d| d.1),
        estimated_mounting_yaw_deg: direction
            .filter(|d| d.1 >= MIN_DIRECTION_COHERENCE)
            .map(|d| wrap_degrees(configured_yaw + d.0)),
        vision_moving_steps: moving.len(),
        odometry_still_steps: still,
        problems: Vec::new(),
    };
    if moving.len() >= MIN_COMPARED_STEPS && still as f64 > MAX_STILL_FRACTION * moving.len() as f64
    {
        consistency.problems.push(format!(
            "the odometry says the vehicle stood still on {still} of the {} frame steps on which vision saw it move: a log of zeros, a frozen counter, or timestamps in another clock than the frames'",
            moving.len()
        ));
    }
    if let (Some((offset, coherence)), Some(yaw)) =
        (direction, consistency.estimated_mounting_yaw_deg)
    {
        if coherence >= MIN_DIRECTION_COHERENCE && offset.abs() > MAX_MOUNTING_YAW_OFFSET_DEG {
            consistency.problems.push(format!(
                "vision and odometry disagree on the direction of travel by {offset:.0}° over {compared} frame steps: the camera's mounting is probably wrong; the data put its yaw at {yaw:.0}° (the config says {configured_yaw}°): set `mounting_rpy_deg = [{}, {}, {yaw:.0}]` in the [odometry] section",
                config.mounting_rpy_deg[0], config.mounting_rpy_deg[1]
            ));
        }
    }
    consistency
}

/// An angle in degrees, in (−180, 180].
fn wrap_degrees(a: f64) -> f64 {
    crate::planar::wrap_angle(a.to_radians()).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{camera_poses_of_vehicle, Planar};

    /// A car driving a gentle S-curve: its planar poses, and the odometry of each step.
    fn drive(n: usize) -> (Vec<Planar>, Vec<Option<OdometryStep>>) {
        let (mut x, mut y, mut yaw) = (0.0, 0.0, 0.0);
        let mut poses = vec![Planar::new(x, y, yaw)];
        let mut steps = Vec::new();
        for k in 1..n {
            let turn = 0.02 * (k as f64 * 0.05).sin();
            let distance = 0.5;
            x += distance * (yaw + 0.5 * turn).cos();
            y += distance * (yaw + 0.5 * turn).sin();
            yaw += turn;
            poses.push(Planar::new(x, y, yaw));
            steps.push(Some(OdometryStep {
                distance,
                yaw: Some(turn),
            }));
        }
        (poses, steps)
    }

    /// The VO of a camera mounted as `truth` says: its poses in the first camera, at a scale
    /// of 0.3 units per metre.
    fn vision(vehicle: &[Planar], truth: &FusionConfig) -> Vec<WorldFromCamera> {
        let some: Vec<_> = vehicle.iter().map(|p| Some(*p)).collect();
        camera_poses_of_vehicle(&some, truth)
            .into_iter()
            .map(|p| {
                let p = p.unwrap();
                WorldFromCamera::from_parts(*p.rotation(), p.translation() * 0.3)
            })
            .collect()
    }

    #[test]
    fn a_wrong_mounting_and_a_log_of_zeros_are_found_and_a_right_one_is_not() {
        let (vehicle, steps) = drive(120);
        let sideways = FusionConfig {
            mounting_rpy_deg: [0.0, 0.0, -90.0],
            ..FusionConfig::default()
        };
        let visual = vision(&vehicle, &sideways);
        let frames = vec![VisualFrame::Posed; visual.len()];

        let right = check_consistency(&visual, &frames, &steps, &sideways);
        assert!(right.is_consistent(), "{right:?}");
        assert!(
            right.mounting_yaw_offset_deg.unwrap().abs() < 1.0,
            "{right:?}"
        );
        assert!(right.direction_coherence.unwrap() > 0.99);
        assert_eq!(right.compared_steps, 119);

        let forward = FusionConfig::default();
        let wrong = check_consistency(&visual, &frames, &steps, &forward);
        assert!(!wrong.is_consistent());
        let yaw = wrong.estimated_mounting_yaw_deg.unwrap();
        assert!((yaw + 90.0).abs() < 1.0, "{wrong:?}");
        assert!(
            wrong.problems[0].contains("mounting_rpy_deg = [0, 0, -90]"),
            "{wrong:?}"
        );

        let zeros = vec![
            Some(OdometryStep {
                distance: 0.0,
                yaw: Some(0.0),
            });
            steps.len()
        ];
        let frozen = check_consistency(&visual, &frames, &zeros, &sideways);
        assert_eq!(frozen.odometry_still_steps, frozen.vision_moving_steps);
        assert!(frozen.problems[0].contains("stood still"), "{frozen:?}");

        // Too little to judge: no finding.
        let few = check_consistency(&visual[..6], &frames[..6], &steps[..5], &forward);
        assert!(few.is_consistent() && few.mounting_yaw_offset_deg.is_none());
    }
}
