//! Corner detection for visual odometry, usable on its own.
//!
//! - [`response`]: Harris (`det M − κ tr² M`) and Shi–Tomasi (`λ_min(M)`) responses from Sobel
//!   or Scharr gradients, with a box or Gaussian window.
//! - [`detect`]: grid-localized detection (as in the VAMR mini-project): non-maxima suppression, a
//!   minimum quality relative to the best response, a quota per cell, a minimum distance to
//!   points already tracked, masks, subpixel refinement; and the "N strongest, uniformly
//!   spread" selection (OpenCV's `goodFeaturesToTrack`).
//! - [`equalize`]: global histogram equalisation and CLAHE.
//! - [`smooth`]: Gaussian smoothing, the corner response's derivative scale.
//! - [`descriptor`]: upright BRIEF, 256-bit binary descriptors at corners, for recognising
//!   places.
//!
//! Coordinates are pixels with the centre of the top-left pixel at (0, 0).

pub mod descriptor;
pub mod detect;
pub mod equalize;
pub mod response;
pub mod smooth;

pub use descriptor::{describe, describe_into, BriefPattern, Descriptor};
pub use detect::{detect_grid, detect_strongest, Corner, DetectError, GridParams};
pub use response::{corner_response, Gradient, Response, ResponseMap, ResponseParams, Window};
