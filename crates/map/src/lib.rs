//! monocle's memory of the places it has seen, usable on its own.
//!
//! - [`places`]: a place index over keyframes' binary descriptors, with no vocabulary to
//!   train or download: multi-index hashing of the descriptors' 16-bit substrings, each
//!   substring weighted by how rare it is among the places.
//! - [`verify`]: a retrieved place verified by descriptor matches and a RANSAC similarity
//!   between the two keyframes' 3D points.
//! - [`loop_closure`]: the keyframes' places, loops confirmed by consecutive keyframes, and
//!   the Sim(3) pose graph (`monocle_optim::pose_graph`) whose optimum corrects the trajectory.
//! - [`saved`]: a map as bytes, versioned and checked, to save and reload.
//!
//! How retrieval works and what it measures is in `docs/map.md`.

pub mod loop_closure;
pub mod places;
pub mod saved;
pub mod verify;

pub use loop_closure::{
    FrameCorners, KeyframeObservation, LoopCloser, LoopClosureCost, LoopClosureParams, LoopEdge,
    LoopEvent, MapScope, Optimisation, Relocalisation,
};
pub use places::{PlaceId, PlaceIndex, PlaceMatch, QueryWorkspace};
pub use saved::{MapFormatError, SavedKeyframe, SavedMap};
pub use verify::{match_descriptors, verify, KeyframeView, Verified, VerifyParams};
