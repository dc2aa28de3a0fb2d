//! The monocular visual-odometry pipeline, composed from the other monocle crates: bootstrap
//! with automatic keyframe selection, P3P localisation, candidate promotion, windowed bundle
//! adjustment and re-initialisation.
//!
//! [`VisualOdometry::process`] takes one frame at a time and returns its pose
//! ([`FrameResult`]); [`VisualOdometry::trajectory`] holds every pose with the refinements of
//! later bundle adjustments. Conventions: `docs/conventions.md` (poses are camera-to-world,
//! world = the first camera; the scale is that of the first initialisation, unit baseline).
//!
//! Inside (`docs/architecture.md`): the frontend (`frontend/`: equalisation, pyramid, KLT,
//! detection, the track store) turns each frame into observations; the backend (`backend/`:
//! map, poses, keyframe window, localisation, triangulation, bundle adjustment) consumes them;
//! one state machine (`state.rs`) decides which step a frame takes: the bootstrap's
//! (`bootstrap/`) or tracking's (`tracking.rs`).

mod backend;
mod bootstrap;
pub mod config;
mod context;
mod error;
mod frame;
mod frontend;
mod memory;
mod relocalise;
mod state;
mod support;
mod tracking;
mod vo;

pub use backend::MapPoint;
pub use config::{ConfigError, PipelineConfig};
pub use error::PipelineError;
pub use frame::{FrameResult, FrameStatus, Stage, StageFailure, StageTimes};
pub use monocle_geometry::WorldFromCamera;
pub use monocle_map::{LoopClosureCost, LoopEdge, LoopEvent, MapScope, Optimisation, SavedMap};
pub use vo::{TrackView, VisualOdometry};
