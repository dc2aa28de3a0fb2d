//! Geometry for monocular visual odometry.
//!
//! - [`pose`]: rigid transforms typed by the direction they map (`WorldFromCamera`,
//!   `CameraFromWorld`, …), so that a world-to-camera transform can never be used where a
//!   camera-to-world one is meant.
//! - [`lie`]: SO(3) / SE(3) exponential and logarithm maps with small-angle branches.
//!
//! Conventions (see `docs/conventions.md`): the camera frame has x right, y down, z forward;
//! `A_from_B` maps coordinates expressed in frame B into frame A: `p_A = A_from_B * p_B`.

pub mod lie;
pub mod pose;

pub use pose::{Camera, CameraFromCamera, CameraFromWorld, Pose, World, WorldFromCamera};
