//! Feature tracking, usable on its own: an image [`Pyramid`] built once per frame (and reused
//! as the previous frame's pyramid at the next step), and pyramidal Lucas–Kanade ([`track`])
//! with bilinear subpixel sampling, a convergence threshold, an iteration cap, a status and
//! an error per track, and the forward–backward check (Kalal et al. 2010).
//!
//! Coordinates are pixels with the centre of the top-left pixel at (0, 0).

pub mod affine;
mod klt;
mod klt_params;
mod pyramid;

pub use klt::{track, track_into, KltParams, Track, TrackError, TrackStatus};
pub use pyramid::{remaining_sigma, Level, Pyramid};
