//! Deterministic synthetic monocular sequences with exact ground truth.
//!
//! A scene of textured boxes on a textured ground plane inside a textured room is ray cast
//! through any camera model of `monocle-io` along a named [`Motion`]. Textures are random
//! rectangles at several scales (corners at every scale), mip-mapped and sampled trilinearly so
//! that distant surfaces do not alias. The same [`SimConfig`] always renders the same pixels.
//!
//! ```no_run
//! use monocle_sim::{Motion, SimConfig, SimSequence};
//! let seq = SimSequence::new(&SimConfig { motion: Motion::Forward, frames: 50, ..SimConfig::default() }).unwrap();
//! seq.write_dataset(std::path::Path::new("out/forward")).unwrap();
//! ```

mod bal;
mod board;
pub mod data;
mod motion;
mod render;
mod scene;
mod sequence;
mod texture;

pub use board::{BoardSpec, BoardViews};
pub use motion::{trajectory, Motion};
pub use render::Renderer;
pub use scene::{Scene, SceneBox};
pub use sequence::{CameraPreset, SimConfig, SimError, SimSequence};
pub use texture::Texture;
