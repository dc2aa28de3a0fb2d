//! Feature tracking: image pyramids and pyramidal Lucas–Kanade with a forward–backward check.
//!
//! The tracker arrives with the features/tracking issue; this crate defines the types it takes
//! and produces so that other crates can be written against them.

/// Parameters of pyramidal KLT.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KltParams {
    /// Window side in pixels (odd).
    pub window: u32,
    /// Pyramid levels, including the full-resolution one.
    pub levels: u32,
    /// Iteration cap per level.
    pub max_iterations: u32,
    /// Stop when the update is below this (pixels).
    pub epsilon: f32,
    /// Reject tracks whose forward–backward round trip exceeds this (pixels).
    pub max_forward_backward: f32,
}

/// Outcome of tracking one point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackStatus {
    /// Tracked and passed every check.
    Tracked,
    /// Left the image (or its valid region).
    OutOfBounds,
    /// The normal equations were singular: a textureless window.
    Textureless,
    /// The forward–backward error exceeded the threshold.
    ForwardBackward,
    /// The iteration did not converge.
    Diverged,
}
