//! Fusing a whole VO trajectory with an odometry log: metric camera poses.

use monocle_geometry::WorldFromCamera;
use nalgebra::{Matrix4, Rotation3, Vector2, Vector3, Vector4};

use crate::ekf::{GapBridge, ScaleEkf, StepSource, VisualStep};
use crate::planar::{rot2, wrap_angle, yaw_of, Planar};
use crate::{FusionConfig, FusionError, OdometryGap, OdometryStep};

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
    /// Per odometry gap given, what its relative pose did in the final pass.
    pub gaps: Vec<GapBridge>,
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

/// The VO's poses in the world W's axes (W = the first vehicle pose): camera rotations,
/// positions (visual units) and vehicle headings, through the configured mounting.
pub(crate) struct VehicleView {
    pub r_wc: Vec<Rotation3<f64>>,
    pub c_w: Vec<Vector3<f64>>,
    pub yaw_v: Vec<f64>,
}

impl VehicleView {
    pub fn of(visual: &[WorldFromCamera], config: &FusionConfig) -> Self {
        let r_vc = config.vehicle_from_camera();
        let r_wc: Vec<Rotation3<f64>> = visual.iter().map(|p| r_vc * p.rotation()).collect();
        let c_w = visual.iter().map(|p| r_vc * p.translation()).collect();
        let yaw_v = r_wc.iter().map(|r| yaw_of(&(r * r_vc.inverse()))).collect();
        Self { r_wc, c_w, yaw_v }
    }

    /// The visual increment from frame `from` to `to`, in the vehicle frame at `from`, and
    /// its climb.
    pub fn step(&self, from: usize, to: usize) -> (VisualStep, f64) {
        let dc = self.c_w[to] - self.c_w[from];
        (
            VisualStep {
                displacement: rot2(-self.yaw_v[from]) * Vector2::new(dc.x, dc.y),
                yaw: wrap_angle(self.yaw_v[to] - self.yaw_v[from]),
            },
            dc.z,
        )
    }
}

/// Whether step `k - 1 → k` is a visual increment: both frames posed in one map.
pub(crate) fn usable_step(frames: &[VisualFrame], k: usize) -> bool {
    frames[k] == VisualFrame::Posed && frames[k - 1] != VisualFrame::Placeholder
}

/// One frame step's inputs to the filter.
#[derive(Debug, Clone, Copy)]
struct StepInput {
    /// The visual increment, when both frames are posed in one map.
    visual: Option<VisualStep>,
    /// Its climb (visual units).
    dz: f64,
    odometry: Option<OdometryStep>,
    /// A new map (and scale) starts across this step.
    new_scale: bool,
}

/// One pass of the filter over the steps: per frame, the state, the height and the log-scale
/// with its variance; per step, what drove it.
struct Pass {
    states: Vec<nalgebra::Vector4<f64>>,
    heights: Vec<f64>,
    log_scale: Vec<Option<(f64, f64)>>,
    sources: Vec<StepSource>,
    gaps: Vec<GapBridge>,
    last: Option<(Vector4<f64>, Matrix4<f64>)>,
}

/// Runs the filter over `steps` from the origin; `pinned[i]`, when given, fixes the
/// log-scale (and its variance) used for step `i`. Each gap `(from, to, motion)` (frame
/// indices of this pass, `from < to`) is bridged by the relative pose `motion`.
fn run_pass(
    steps: &[StepInput],
    gaps: &[(usize, usize, Planar)],
    lever: Vector2<f64>,
    z0: f64,
    pinned: Option<&[Option<(f64, f64)>]>,
    config: &FusionConfig,
) -> Pass {
    let mut ekf = ScaleEkf::new(lever);
    let (mut z, mut pending_dz) = (z0, 0.0);
    let mut pass = Pass {
        states: vec![ekf.state()],
        heights: vec![z],
        log_scale: vec![None],
        sources: Vec::with_capacity(steps.len()),
        gaps: vec![GapBridge::Unavailable; gaps.len()],
        last: None,
    };
    for (i, step) in steps.iter().enumerate() {
        if step.new_scale {
            ekf.reset_scale();
        }
        if let Some(Some((lambda, var))) = pinned.map(|p| p[i]) {
            ekf.pin_log_scale(lambda, var);
        }
        // Step i runs from frame i to frame i + 1.
        if gaps.iter().any(|g| g.0 == i) {
            ekf.open_gap(config);
        }
        let scale_before = ekf.scale();
        let source = ekf.step(step.visual, step.odometry, config);
        // Height comes from vision alone (wheel odometry is planar): climbs seen before the
        // scale is known are added once it is.
        if step.visual.is_some() {
            pending_dz += step.dz;
        }
        if let Some((s, _)) = scale_before.or(ekf.scale()) {
            z += s * pending_dz;
            pending_dz = 0.0;
        }
        if let Some(g) = gaps.iter().position(|g| g.1 == i + 1) {
            pass.gaps[g] = ekf.close_gap(&gaps[g].2, config);
        }
        pass.sources.push(source);
        pass.states.push(ekf.state());
        pass.heights.push(z);
        pass.log_scale.push(ekf.log_scale());
    }
    pass.last = Some((ekf.state(), ekf.covariance()));
    pass
}

/// The inverse-variance combination of two estimates of a log-scale.
fn combine(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    match (a, b) {
        (Some((la, va)), Some((lb, vb))) => {
            let (wa, wb) = (1.0 / va.max(1e-18), 1.0 / vb.max(1e-18));
            Some(((la * wa + lb * wb) / (wa + wb), 1.0 / (wa + wb)))
        }
        (one, None) | (None, one) => one,
    }
}

/// Fuses the VO's camera poses (world = first camera, visual units) with the odometry of each
/// frame step (`odometry[k]` is the step `k → k+1`, `None` in a gap), and with the relative
/// pose across each of `gaps` (a pose log's [`crate::OdometryLog::gaps`]; none for a speed
/// log): through a gap the filter coasts on vision, and when the log resumes the odometry's
/// motion over the whole gap updates the state against the pose cloned at its start.
///
/// The trajectory is fused offline, in three passes: the filter forward, the filter backward
/// over the reversed steps, and the filter forward again with each step's scale fixed to the
/// inverse-variance combination of the two passes' (a two-filter smoother of the scale). A
/// forward filter alone can only correct the scale from here on; the smoothed scale is the one
/// every frame's data support, on both sides of it, and bridges odometry gaps by both ends.
pub fn fuse(
    visual: &[WorldFromCamera],
    frames: &[VisualFrame],
    odometry: &[Option<OdometryStep>],
    gaps: &[OdometryGap],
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
    if let Some(g) = gaps.iter().find(|g| !(g.from < g.to && g.to < n)) {
        return Err(FusionError::Mismatch(format!(
            "an odometry gap from frame {} to frame {} (of {n} frames)",
            g.from, g.to
        )));
    }
    if n == 0 {
        return Ok(Fused {
            poses: Vec::new(),
            scale: Vec::new(),
            sources: Vec::new(),
            gaps: Vec::new(),
            state: None,
        });
    }
    let t_vc = config.camera_in_vehicle();
    let view = VehicleView::of(visual, config);
    let (r_wc, yaw_v) = (&view.r_wc, &view.yaw_v);
    let lever = Vector2::new(t_vc.x, t_vc.y);

    // Step k-1 → k, forward and reversed.
    let usable = |k: usize| usable_step(frames, k);
    let visual_step = |from: usize, to: usize| view.step(from, to);
    let forward: Vec<StepInput> = (1..n)
        .map(|k| {
            let (v, dz) = visual_step(k - 1, k);
            StepInput {
                visual: usable(k).then_some(v),
                dz,
                odometry: odometry[k - 1],
                new_scale: frames[k] == VisualFrame::NewScale,
            }
        })
        .collect();
    let backward: Vec<StepInput> = (1..n)
        .rev()
        .map(|k| {
            let (v, dz) = visual_step(k, k - 1);
            StepInput {
                visual: usable(k).then_some(v),
                dz,
                odometry: odometry[k - 1].map(|o| OdometryStep {
                    distance: -o.distance,
                    yaw: o.yaw.map(|y| -y),
                }),
                new_scale: frames[k] == VisualFrame::NewScale,
            }
        })
        .collect();
    let gaps_forward: Vec<(usize, usize, Planar)> =
        gaps.iter().map(|g| (g.from, g.to, g.motion)).collect();
    let gaps_backward: Vec<(usize, usize, Planar)> = gaps
        .iter()
        .map(|g| (n - 1 - g.to, n - 1 - g.from, g.motion.inverse()))
        .collect();
    let ahead = run_pass(&forward, &gaps_forward, lever, t_vc.z, None, config);
    let behind = run_pass(&backward, &gaps_backward, lever, 0.0, None, config);
    let smoothed: Vec<Option<(f64, f64)>> = (0..n)
        .map(|k| combine(ahead.log_scale[k], behind.log_scale[n - 1 - k]))
        .collect();
    // Step k-1 → k uses the scale smoothed at frame k.
    let pinned: Vec<Option<(f64, f64)>> = (1..n).map(|k| smoothed[k]).collect();
    let pass = run_pass(
        &forward,
        &gaps_forward,
        lever,
        t_vc.z,
        Some(&pinned),
        config,
    );

    let poses = (0..n)
        .map(|k| {
            let x = pass.states[k];
            let c = Vector2::new(x[0], x[1]) + rot2(x[2]) * lever;
            let correction =
                Rotation3::from_axis_angle(&Vector3::z_axis(), wrap_angle(x[2] - yaw_v[k]));
            let centre = Vector3::new(c.x, c.y, pass.heights[k]);
            camera_in_first_camera(&(correction * r_wc[k]), &centre, config)
        })
        .collect();
    let scale = smoothed
        .iter()
        .map(|s| s.map(|(l, v)| (l.exp(), v.max(0.0).sqrt())))
        .collect();
    Ok(Fused {
        poses,
        scale,
        sources: pass.sources,
        gaps: pass.gaps,
        state: pass.last,
    })
}
