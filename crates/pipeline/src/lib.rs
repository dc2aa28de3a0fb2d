//! The monocular visual-odometry pipeline: bootstrap, localisation, mapping and windowed BA,
//! composed from the other monocle crates.
//!
//! The pipeline arrives with its own issue; so far this crate holds its configuration
//! ([`config::PipelineConfig`], every tunable, TOML, validated) and the per-frame output that
//! the command line and other consumers are written against.

pub mod config;

pub use config::{ConfigError, PipelineConfig};

use monocle_geometry::WorldFromCamera;

/// What the pipeline reports for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameResult {
    /// Index of the frame in the input.
    pub index: usize,
    /// Estimated camera-to-world pose (world = first camera).
    pub pose: WorldFromCamera,
    /// Whether the pose came from tracking (as opposed to a re-initialisation or a guess).
    pub tracked: bool,
}
