//! Geometry for monocular visual odometry, usable on its own.
//!
//! - [`pose`]: rigid transforms typed by the direction they map (`WorldFromCamera`,
//!   `CameraFromWorld`, …), so that a world-to-camera transform can never be used where a
//!   camera-to-world one is meant; [`lie`]: SO(3) / SE(3) exp and log; [`sim3`]:
//!   similarities typed the same way, and Umeyama's least-squares fit between point sets.
//! - [`two_view`]: essential (8-point on bearings; 5-point in [`five_point`]) and fundamental
//!   (Hartley 8-point) matrices,
//!   decomposition with cheirality, Sampson error.
//! - [`pnp`]: P3P returning every real solution, DLT; [`refine`]: LM pose refinement with a
//!   Huber loss, on pixels through any
//!   [`monocle_camera::CameraModel`] or on bearings.
//! - [`triangulate`]: linear, midpoint and refined triangulation, parallax and depth checks.
//! - [`ransac`]: one generic, seeded RANSAC; [`estimators`]: its two-view and PnP estimators.
//!
//! Conventions (see `docs/conventions.md`): the camera frame has x right, y down, z forward;
//! `A_from_B` maps coordinates expressed in frame B into frame A: `p_A = A_from_B * p_B`.
//! Solvers take bearings (unit vectors in the camera frame), so they work with any camera
//! model; thresholds are in pixels through a focal length.

pub mod depth;
mod error;
pub mod estimators;
pub mod five_point;
pub mod lie;
mod linalg;
pub mod pnp;
mod poly;
pub mod pose;
pub mod ransac;
pub mod refine;
pub mod rotation;
pub mod sim3;
pub mod triangulate;
pub mod two_view;

pub use error::GeometryError;
pub use pose::{Camera, CameraFromCamera, CameraFromWorld, Pose, World, WorldFromCamera};
pub use sim3::{umeyama, Sim3, Sim3Tangent};
