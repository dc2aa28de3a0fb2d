//! Camera models behind one trait, [`CameraModel`]: projection of camera-frame points to pixels
//! with the 2x3 Jacobian, and back to unit bearings.
//!
//! - [`Pinhole`], [`RadialTangential`] (Brown–Conrady / OpenCV plumb bob),
//!   [`KannalaBrandt`] (OpenCV fisheye, equidistant), [`VamrRadial`] (the VAMR course's
//!   radial model on pixel offsets) and [`Fov`] (the arctan model of DSO and TUM mono VO);
//! - [`Camera`]: an image size and one of them, chosen at run time from a [`Distortion`] (as
//!   `camera.toml` writes it);
//! - [`undistort_point`]: a distorted pixel as its ideal pinhole counterpart sees it.
//!
//! Pixel convention: the centre of the top-left pixel is (0, 0), so a pixel with integer
//! coordinates (u, v) covers [u − ½, u + ½] × [v − ½, v + ½] (as OpenCV). Points are in the
//! camera frame: x right, y down, z along the optical axis, metres.
//!
//! This crate depends on nalgebra, serde and thiserror only: take it alone for the models.

mod camera;
mod error;
mod fov;
mod intrinsics;
mod kannala_brandt;
mod model;
mod pinhole;
pub mod presets;
mod radial_tangential;
mod undistort;
mod vamr_radial;

pub use camera::{Camera, Distortion};
pub use error::CameraError;
pub use fov::Fov;
pub use intrinsics::Intrinsics;
pub use kannala_brandt::KannalaBrandt;
pub use model::CameraModel;
pub(crate) use model::{bearing, check_coefficients, monotonic_limit, perspective_jacobian};
pub use pinhole::Pinhole;
pub use radial_tangential::RadialTangential;
pub use undistort::undistort_point;
pub use vamr_radial::VamrRadial;

#[cfg(test)]
mod tests;
