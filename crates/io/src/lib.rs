//! Input and output for monocular visual odometry.
//!
//! - [`camera`]: camera models behind one trait ([`camera::CameraModel`]): pinhole,
//!   radial-tangential (plumb bob), Kannala–Brandt fisheye and the VAMR course's radial model;
//!   point undistortion and an image undistortion remap with its valid-region mask.
//! - [`dataset`]: the [`dataset::Dataset`] trait and loaders for image folders, the official
//!   KITTI odometry layout, the Malaga extract and the VAMR parking layout, auto-detected.
//! - [`trajectory`]: TUM and KITTI trajectory files; [`ply`]: point clouds.
//!
//! Every malformed input is an [`IoError`] that names the file (and the line where there is one).

pub mod calib;
pub mod camera;
pub mod dataset;
mod error;
pub mod image_io;
pub mod ply;
pub mod trajectory;

pub use camera::{Camera, CameraModel, Distortion, Intrinsics};
pub use dataset::{open_dataset, Dataset, Frame, Layout};
pub use error::IoError;
