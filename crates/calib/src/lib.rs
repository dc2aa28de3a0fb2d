//! Camera calibration from a checkerboard.
//!
//! - [`detect_board`]: the inner corners of a checkerboard in a gray image, ordered row by row
//!   and refined to subpixel accuracy; partial and blurred views are refused.
//! - [`calibrate`]: intrinsics, distortion and every view's pose from the detected views:
//!   Zhang's closed form ("A Flexible New Technique for Camera Calibration", Z. Zhang, 2000),
//!   then Levenberg–Marquardt on the reprojection error through the `monocle-camera` model, with
//!   outlier views dropped.
//! - [`Coverage`]: where in the image the corners fell, to warn about an uncovered image.
//!
//! Board frame: the first inner corner is the origin, x along a row (columns), y down the
//! columns (rows), z into the board; a view's pose is `camera_from_board`.

mod board;
mod calibrate;
mod corners;
mod coverage;
mod error;
mod grid;
mod homography;
mod model_kind;
mod refine;
mod zhang;

pub use board::Board;
pub use calibrate::{calibrate, CalibOptions, Calibration, CameraModelKind, ViewResult};
pub use corners::{detect_board, DetectOptions, Detection, Rejected};
pub use coverage::Coverage;
pub use error::CalibError;
pub use homography::homography;
pub use zhang::{poses_from_homographies, zhang_intrinsics, BoardPose, ZhangInit};
