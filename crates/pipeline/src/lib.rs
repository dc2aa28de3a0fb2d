//! The monocular visual-odometry pipeline: bootstrap with automatic keyframe selection, P3P
//! localisation, candidate promotion, windowed bundle adjustment and re-initialisation, composed
//! from the other monocle crates.
//!
//! [`VisualOdometry::process`] takes one frame at a time and returns its pose
//! ([`FrameResult`]); [`VisualOdometry::trajectory`] holds every pose with the refinements of
//! later bundle adjustments. Conventions: `docs/conventions.md` (poses are camera-to-world,
//! world = the first camera; the scale is that of the first initialisation, unit baseline).

mod bootstrap;
pub mod config;
mod error;
mod frame;
mod localise;
mod map;
mod mapping;
pub mod run;
mod tracks;
mod vo;
mod window_ba;

pub use config::{ConfigError, PipelineConfig};
pub use error::PipelineError;
pub use frame::{FrameResult, FrameStatus, StageTimes};
pub use map::MapPoint;
pub use monocle_geometry::WorldFromCamera;
pub use run::{run_dataset, run_dataset_from, FrameSource, RunError, RunOutput, TimeStats};
pub use vo::{TrackView, VisualOdometry};
