//! The KLT's parameters, their one check, and what it gives per point.

/// Parameters of pyramidal KLT.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KltParams {
    /// Window side in pixels (odd, 3..=51).
    pub window: u32,
    /// Pyramid levels to use (at most those of the pyramids).
    pub levels: u32,
    /// Iteration cap per level.
    pub max_iterations: u32,
    /// Stop when the update is below this (pixels).
    pub epsilon: f32,
    /// Reject tracks whose forward–backward round trip exceeds this (pixels); `None` skips
    /// the backward pass.
    pub max_forward_backward: Option<f32>,
    /// Pyramid levels of the backward pass (0 = as many as the forward pass). The backward
    /// pass starts at the original point, so a good track needs no coarse search: fewer
    /// levels halve its cost, while a drifted track still fails to return.
    pub backward_levels: u32,
    /// Reject windows whose structure tensor's smaller eigenvalue, per pixel of the window,
    /// is below this (OpenCV's `minEigThreshold`, in grey levels²).
    pub min_eigenvalue: f32,
}

impl Default for KltParams {
    fn default() -> Self {
        Self {
            window: 21,
            levels: 4,
            max_iterations: 30,
            epsilon: 0.01,
            max_forward_backward: Some(1.0),
            backward_levels: 0,
            min_eigenvalue: 1e-2,
        }
    }
}

/// Outcome of tracking one point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackStatus {
    /// Tracked and passed every check.
    Tracked,
    /// Left the image.
    OutOfBounds,
    /// The structure tensor is near singular: a textureless or edge-only window.
    Textureless,
    /// The forward–backward error exceeded the threshold.
    ForwardBackward,
    /// The input point was not finite.
    Invalid,
}

/// One tracked point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Position in the next image.
    pub position: [f32; 2],
    /// Whether and why not it was tracked.
    pub status: TrackStatus,
    /// Mean absolute intensity difference between the template and the tracked window.
    pub error: f32,
    /// Forward–backward round-trip distance (pixels); 0 when the check is off.
    pub forward_backward: f32,
}

/// Bad tracker input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// The two pyramids are of different images sizes.
    #[error("pyramids differ in size: {0:?} vs {1:?}")]
    SizeMismatch((usize, usize), (usize, usize)),
    /// A parameter out of range.
    #[error("invalid KLT parameter `{parameter}`: {message}")]
    InvalidParameter {
        /// The field of [`KltParams`].
        parameter: &'static str,
        /// Why.
        message: String,
    },
    /// The images are smaller than the tracking window.
    #[error("images of {width}x{height} are smaller than the {window}x{window} tracking window")]
    WindowLargerThanImage {
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
        /// Window side.
        window: usize,
    },
    /// Guesses and points differ in number.
    #[error("{guesses} guesses for {points} points")]
    GuessCount {
        /// Guesses.
        guesses: usize,
        /// Points.
        points: usize,
    },
}

/// The largest KLT window side.
const MAX_WINDOW: usize = 51;

/// The most pyramid levels: each halves the image, so 16 reach one pixel from 65536 (more
/// would only allocate empty levels).
pub const MAX_LEVELS: u32 = 16;

/// The most Gauss–Newton iterations per level: far above the few a window needs.
pub const MAX_ITERATIONS: u32 = 1000;

impl KltParams {
    /// Checks every parameter's range; the error names the parameter. The one statement of
    /// these rules: configuration files are checked through it too.
    pub fn validate(&self) -> Result<(), TrackError> {
        let invalid = |parameter, message| Err(TrackError::InvalidParameter { parameter, message });
        let w = self.window as usize;
        if w.is_multiple_of(2) || !(3..=MAX_WINDOW).contains(&w) {
            return invalid(
                "window",
                format!("must be odd in 3..={MAX_WINDOW}, got {w}"),
            );
        }
        if !(1..=MAX_LEVELS).contains(&self.levels) {
            return invalid(
                "levels",
                format!("must be in 1..={MAX_LEVELS}, got {}", self.levels),
            );
        }
        if self.backward_levels > MAX_LEVELS {
            return invalid(
                "backward_levels",
                format!(
                    "must be at most {MAX_LEVELS} (0 = all), got {}",
                    self.backward_levels
                ),
            );
        }
        if !(1..=MAX_ITERATIONS).contains(&self.max_iterations) {
            return invalid(
                "max_iterations",
                format!(
                    "must be in 1..={MAX_ITERATIONS}, got {}",
                    self.max_iterations
                ),
            );
        }
        let positive = |v: f32| v.is_finite() && v > 0.0;
        if !(self.epsilon.is_finite() && self.epsilon >= 0.0) {
            return invalid(
                "epsilon",
                format!("must be finite and ≥ 0, got {}", self.epsilon),
            );
        }
        if !(self.min_eigenvalue.is_finite() && self.min_eigenvalue >= 0.0) {
            return invalid(
                "min_eigenvalue",
                format!("must be finite and ≥ 0, got {}", self.min_eigenvalue),
            );
        }
        if let Some(fb) = self.max_forward_backward {
            if !positive(fb) {
                return invalid(
                    "max_forward_backward",
                    format!("must be a positive number, got {fb}"),
                );
            }
        }
        Ok(())
    }
}
