//! Errors of the pipeline.

use crate::config::ConfigError;

/// What stops the pipeline from processing a frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PipelineError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A frame of another size than the camera's.
    #[error("frame {index} is {got_w}x{got_h}, the camera is {want_w}x{want_h}")]
    ImageSize {
        /// Frame index.
        index: usize,
        /// Frame width.
        got_w: u32,
        /// Frame height.
        got_h: u32,
        /// Camera width.
        want_w: u32,
        /// Camera height.
        want_h: u32,
    },
    /// The image is too small for the tracker's pyramid and window.
    #[error("images of {0}x{1} are too small to track (at least 64x64)")]
    ImageTooSmall(u32, u32),
    /// A mask of another size than the camera's.
    #[error("the mask is {got_w}x{got_h}, the camera is {want_w}x{want_h}")]
    MaskSize {
        /// Mask width.
        got_w: u32,
        /// Mask height.
        got_h: u32,
        /// Camera width.
        want_w: u32,
        /// Camera height.
        want_h: u32,
    },
    /// A mask that leaves too little of the image to track.
    #[error(
        "the mask leaves {used} of {total} pixels (white is used, black never): nothing to track"
    )]
    MaskEmpty {
        /// Pixels the mask keeps.
        used: usize,
        /// Pixels of the image.
        total: usize,
    },
    /// A saved map that this pipeline cannot start from.
    #[error("the map is refused: {0}")]
    MapRefused(String),
}
