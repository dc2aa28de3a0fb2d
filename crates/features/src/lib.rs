//! Corner detection for visual odometry: Harris and Shi–Tomasi responses, localized on a grid
//! with non-maxima suppression and a quota per cell.
//!
//! The detectors arrive with the features/tracking issue; this crate defines the types they
//! take and produce so that other crates can be written against them.

/// A detected corner, in pixel coordinates (centre of the top-left pixel = (0, 0)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    /// Column.
    pub x: f32,
    /// Row.
    pub y: f32,
    /// Corner response (Harris or minimum eigenvalue).
    pub score: f32,
}

/// Which corner response to compute.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Response {
    /// `det M − κ (tr M)²` (Harris & Stephens 1988).
    Harris {
        /// κ, typically 0.04–0.06.
        kappa: f32,
    },
    /// The smaller eigenvalue of M (Shi & Tomasi 1994).
    ShiTomasi,
}

/// Grid-localized detection (seed s000, algorithm 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridParams {
    /// Grid rows.
    pub rows: u32,
    /// Grid columns.
    pub cols: u32,
    /// Corners kept per cell.
    pub per_cell: u32,
    /// Non-maxima suppression radius (pixels).
    pub nms_radius: f32,
    /// Minimum response relative to the best in the cell.
    pub min_quality: f32,
    /// Minimum distance to points already tracked (pixels).
    pub min_distance: f32,
}
