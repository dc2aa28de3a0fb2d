//! monocle's memory of the places it has seen, usable on its own.
//!
//! - [`places`]: a place index over keyframes' binary descriptors, with no vocabulary to
//!   train or download: multi-index hashing of the descriptors' 16-bit substrings, each
//!   substring weighted by how rare it is among the places.
//!
//! How retrieval works and what it measures is in `docs/map.md`.

pub mod places;

pub use places::{PlaceId, PlaceIndex, PlaceMatch, QueryWorkspace};
