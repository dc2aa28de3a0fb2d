//! Wheel odometry simulated from a ground-truth camera trajectory, for tests and for trying
//! the fusion on sequences that have none. The noise model, per frame step of true distance
//! `d` and heading change `Δθ`:
//!
//! - distance `d (1 + σ_d n₁)`: unbiased relative noise (wheel slip);
//! - heading change `Δθ + σ_θ n₂ + κ d`: a random walk of `σ_θ` per step, and a drift of `κ`
//!   per metre, always the same way (unequal wheel radii);
//!
//! with `n₁, n₂` standard normal draws from the RNG passed in. The noisy increments are
//! integrated into the planar pose the log holds.

use std::fmt::Write as _;

use monocle_geometry::WorldFromCamera;
use rand::{Rng, RngExt as _};

use crate::planar::{yaw_of, Planar};
use crate::FusionConfig;

/// The noise of simulated wheel odometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelNoise {
    /// σ_d: relative distance noise per step.
    pub distance: f64,
    /// σ_θ: heading random walk per step (degrees).
    pub yaw_deg_per_step: f64,
    /// κ: heading drift per metre (degrees).
    pub drift_deg_per_m: f64,
}

impl Default for WheelNoise {
    /// 2 % distance noise, 0.2° per step, 0.1° per metre.
    fn default() -> Self {
        Self {
            distance: 0.02,
            yaw_deg_per_step: 0.2,
            drift_deg_per_m: 0.1,
        }
    }
}

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random_range(1e-300..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The vehicle's planar poses along a camera trajectory (camera poses in the first camera's
/// frame, metres), through the mounting of `config`.
pub fn vehicle_poses(camera: &[WorldFromCamera], config: &FusionConfig) -> Vec<Planar> {
    let (r_vc, t_vc) = (config.vehicle_from_camera(), config.camera_in_vehicle());
    camera
        .iter()
        .map(|c| {
            // T_V0_V = T_VC · T_C0_C · T_CV.
            let r = r_vc * c.rotation() * r_vc.inverse();
            let t = r_vc * c.translation() + t_vc - r * t_vc;
            Planar::new(t.x, t.y, yaw_of(&r))
        })
        .collect()
}

/// Simulated odometry, one sample per frame: the noisy planar pose of the vehicle.
pub fn simulate_wheel_odometry(
    camera: &[WorldFromCamera],
    config: &FusionConfig,
    noise: &WheelNoise,
    rng: &mut impl Rng,
) -> Vec<Planar> {
    let truth = vehicle_poses(camera, config);
    let mut out = Vec::with_capacity(truth.len());
    let Some(first) = truth.first() else {
        return out;
    };
    let mut pose = *first;
    out.push(pose);
    for w in truth.windows(2) {
        let local = w[0].local(&w[1]);
        let d = local.translation.norm().copysign(local.translation.x);
        let noisy_d = d * (1.0 + noise.distance * normal(rng));
        let noisy_yaw = local.yaw
            + noise.yaw_deg_per_step.to_radians() * normal(rng)
            + noise.drift_deg_per_m.to_radians() * d.abs();
        let heading = pose.yaw + 0.5 * noisy_yaw;
        pose.translation.x += noisy_d * heading.cos();
        pose.translation.y += noisy_d * heading.sin();
        pose.yaw += noisy_yaw;
        out.push(pose);
    }
    out
}

/// The CSV text of an odometry log (`timestamp,x,y,yaw`).
pub fn odometry_csv(times: &[f64], poses: &[Planar]) -> String {
    let mut s = String::from("timestamp,x,y,yaw\n");
    for (t, p) in times.iter().zip(poses) {
        let _ = writeln!(s, "{t},{},{},{}", p.translation.x, p.translation.y, p.yaw);
    }
    s
}
