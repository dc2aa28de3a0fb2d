//! Trajectory evaluation: Umeyama alignment (Sim(3), SE(3) or none) and the absolute
//! trajectory error, with the conventions of `evo_ape` (`-a` = SE(3), `-as` = Sim(3)).

mod align;
mod associate;
mod ate;
mod noise;
pub mod report;
mod rpe;
mod stats;

pub use align::{align, Alignment, Similarity};
pub use associate::associate;
pub use ate::{absolute_trajectory_error, TrajectoryError};
pub use noise::{reference_noise, ReferenceNoise};
pub use report::{evaluate, Report};
pub use rpe::{relative_pose_error, segment_errors, RelativeError, SegmentError};
pub use stats::{path_length, ErrorStats};

/// Bad evaluation input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// The trajectories differ in length.
    #[error("{estimate} estimated poses for {reference} reference poses")]
    LengthMismatch {
        /// Estimated poses.
        estimate: usize,
        /// Reference poses.
        reference: usize,
    },
    /// Too few poses to align.
    #[error("alignment needs at least {needed} poses, got {got}")]
    TooFew {
        /// Needed.
        needed: usize,
        /// Given.
        got: usize,
    },
    /// A NaN or infinity in a pose.
    #[error("non-finite pose {0}")]
    NonFinite(usize),
    /// Sim(3) alignment onto a reference that does not move: no scale fits it.
    #[error("the reference does not move (its {poses} matched positions coincide): a Sim(3) alignment has no scale to fit; align with se3 or none")]
    MotionlessReference {
        /// Matched poses.
        poses: usize,
    },
}
