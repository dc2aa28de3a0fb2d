/// Why a calibration could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibError {
    /// A board definition, option or input that makes no sense.
    #[error("{0}")]
    Invalid(String),
    /// Too few usable views.
    #[error("{found} views with the whole board found, at least {needed} are needed: {hint}")]
    TooFewViews {
        /// Views given.
        found: usize,
        /// Views needed.
        needed: usize,
        /// What to do about it.
        hint: String,
    },
    /// Views that do not determine the camera (the board parallel in every view, …).
    #[error("the views do not determine the camera: {0}")]
    Degenerate(String),
}
