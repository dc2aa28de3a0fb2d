//! Fusing a whole VO trajectory with an odometry log: metric camera poses.

use monocle_geometry::WorldFromCamera;
use nalgebra::{Matrix4, Rotation3, Vector2, Vector3, Vector4};

use crate::ekf::{ScaleEkf, StepSource, VisualStep};
use crate::planar::{rot2, wrap_angle, yaw_of, Planar};
use crate::{FusionConfig, FusionError, OdometryStep};

/// What the VO says of a frame, as far as fusion is concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VisualFrame {
    /// Posed in the current map: its step from the previous frame is a visual increment.
    Posed,
    /// Only a placeholder pose (bootstrapping, lost): a rotation, no translation to trust.
    Placeholder,
    /// The first frame of a new map (an initialisation): a new, unrelated scale starts here.
    NewScale,
}

/// The fused trajectory and what the filter estimated along it.
#[derive(Debug, Clone, PartialEq)]
pub struct Fused {
    /// Metric camera poses, world = the first camera.
    pub poses: Vec<WorldFromCamera>,
    /// Per frame, the scale (metres per visual unit) and the standard deviation of its log,
    /// once the scale is known.
    pub scale: Vec<Option<(f64, f64)>>,
    /// Per frame step, what drove it.
    pub sources: Vec<StepSource>,
    /// The filter's final state `[px, py, θ, λ]` (the vehicle in the world of its first pose)
    /// and covariance; `None` without frames.
    pub state: Option<(Vector4<f64>, Matrix4<f64>)>,
}

/// The camera poses of the vehicle's planar poses (dead reckoning), world = the first camera.
pub fn camera_poses_of_vehicle(
    vehicle: &[Option<Planar>],
    config: &FusionConfig,
) -> Vec<Option<WorldFromCamera>> {
    let (r_vc, t_vc) = (config.vehicle_from_camera(), config.camera_in_vehicle());
    let first = vehicle.iter().flatten().next().copied();
    vehicle
        .iter()
        .map(|v| {
            let (v, first) = (v.as_ref()?, first?);
            let local = first.local(v);
            let r_wv = Rotation3::from_axis_angle(&Vector3::z_axis(), local.yaw);
            let t_wv = Vector3::new(local.translation.x, local.translation.y, 0.0);
            Some(camera_in_first_camera(
                &(r_wv * r_vc),
                &(r_wv * t_vc + t_wv),
                config,
            ))
        })
        .collect()
}

/// A camera pose in the world W (= the first vehicle pose), as a pose in the first camera.
fn camera_in_first_camera(
    r_wc: &Rotation3<f64>,
    c_w: &Vector3<f64>,
    config: &FusionConfig,
) -> WorldFromCamera {
    let (r_vc, t_vc) = (config.vehicle_from_camera(), config.camera_in_vehicle());
    // T_C0_C = T_W_C0⁻¹ T_W_C, with T_W_C0 the mounting.
    let r = r_vc.inverse() * r_wc;
    let t = r_vc.inverse() * (c_w - t_vc);
    WorldFromCamera::from_parts(r, t)
}

/// Fuses the VO's camera poses (world = first camera, visual units) with the odometry of each
/// frame step (`odometry[k]` is the step `k → k+1`, `None` in a gap).
pub fn fuse(
    visual: &[WorldFromCamera],
    frames: &[VisualFrame],
    odometry: &[Option<OdometryStep>],
    config: &FusionConfig,
) -> Result<Fused, FusionError> {
    config.validate()?;
    let n = visual.len();
    if frames.len() != n || odometry.len() + 1 != n.max(1) {
        return Err(FusionError::Mismatch(format!(
            "{n} poses, {} frame states and {} odometry steps (one per pair of frames expected)",
            frames.len(),
            odometry.len()
        )));
    }
    if visual
        .iter()
        .any(|p| !p.translation().iter().all(|v| v.is_finite()))
    {
        return Err(FusionError::Mismatch("a visual pose is not finite".into()));
    }
    let (r_vc, t_vc) = (config.vehicle_from_camera(), config.camera_in_vehicle());
    // The VO in W's axes: camera rotation, position (visual units) and vehicle heading.
    let r_wc: Vec<Rotation3<f64>> = visual.iter().map(|p| r_vc * p.rotation()).collect();
    let c_w: Vec<Vector3<f64>> = visual.iter().map(|p| r_vc * p.translation()).collect();
    let yaw_v: Vec<f64> = r_wc.iter().map(|r| yaw_of(&(r * r_vc.inverse()))).collect();

    let mut ekf = ScaleEkf::new(Vector2::new(t_vc.x, t_vc.y));
    let mut z = t_vc.z;
    let mut pending_dz = 0.0;
    let mut poses = Vec::with_capacity(n);
    let mut scale = Vec::with_capacity(n);
    let mut sources = Vec::with_capacity(n.saturating_sub(1));
    let pose_of = |ekf: &ScaleEkf, k: usize, z: f64| {
        let x = ekf.state();
        let c = Vector2::new(x[0], x[1]) + rot2(x[2]) * Vector2::new(t_vc.x, t_vc.y);
        let correction =
            Rotation3::from_axis_angle(&Vector3::z_axis(), wrap_angle(x[2] - yaw_v[k]));
        camera_in_first_camera(&(correction * r_wc[k]), &Vector3::new(c.x, c.y, z), config)
    };
    if n > 0 {
        poses.push(pose_of(&ekf, 0, z));
        scale.push(ekf.scale());
    }
    for k in 1..n {
        if frames[k] == VisualFrame::NewScale {
            ekf.reset_scale();
        }
        let usable = frames[k] == VisualFrame::Posed && frames[k - 1] != VisualFrame::Placeholder;
        let dc = c_w[k] - c_w[k - 1];
        let step = VisualStep {
            displacement: rot2(-yaw_v[k - 1]) * Vector2::new(dc.x, dc.y),
            yaw: wrap_angle(yaw_v[k] - yaw_v[k - 1]),
        };
        let scale_before = ekf.scale();
        let source = ekf.step(usable.then_some(step), odometry[k - 1], config);
        // Height comes from vision alone (wheel odometry is planar): climbs seen before the
        // scale is known are added once it is.
        if usable {
            pending_dz += dc.z;
        }
        if let Some((s, _)) = scale_before.or(ekf.scale()) {
            z += s * pending_dz;
            pending_dz = 0.0;
        }
        let _ = source;
        sources.push(source);
        poses.push(pose_of(&ekf, k, z));
        scale.push(ekf.scale());
    }
    Ok(Fused {
        poses,
        scale,
        sources,
        state: (n > 0).then(|| (ekf.state(), ekf.covariance())),
    })
}
