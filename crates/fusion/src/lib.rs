//! Metric scale for monocular visual odometry from wheel odometry.
//!
//! A monocular VO sees no scale, and its scale drifts. Every ground robot and car has wheel
//! odometry, or at least a speed signal; [`fuse`] runs an extended Kalman filter
//! ([`ekf::ScaleEkf`]) over the VO's trajectory and an [`OdometryLog`], and gives metric
//! camera poses. The state is the vehicle's planar pose and the VO's log-scale; each frame step
//! is predicted with the visual increment and updated with the odometry's (`docs/fusion.md`).
//!
//! - [`config`]: the camera's mounting on the vehicle and the noise models;
//! - [`consistency`]: whether vision and odometry describe the same motion (mounting,
//!   standstill), checked before their fusion is trusted;
//! - [`odometry`]: `timestamp,x,y,yaw` and `timestamp,speed` logs, interpolated to frames;
//! - [`simulate`]: wheel odometry simulated from a ground-truth trajectory, seeded;
//! - [`planar`]: planar poses.

pub mod config;
pub mod consistency;
pub mod ekf;
mod error;
mod fuse;
pub mod odometry;
pub mod planar;
pub mod simulate;

pub use config::FusionConfig;
pub use consistency::{check_consistency, Consistency};
pub use ekf::{GapBridge, StepSource};
pub use error::FusionError;
pub use fuse::{camera_poses_of_vehicle, fuse, Fused, VisualFrame};
pub use odometry::{OdometryGap, OdometryKind, OdometryLog, OdometryStep};
pub use planar::Planar;
