//! Plain files of monocular visual odometry: what a run reads besides its frames, and what it
//! writes.
//!
//! - [`calibration`]: camera calibration files, one module per format (monocle's `K.txt` and
//!   `camera.toml`, KITTI `calib.txt`, TUM mono `camera.txt`, OpenCV YAML / XML, Kalibr, ROS
//!   `camera_info`, EuRoC `sensor.yaml`), read into one [`calibration::Calibration`];
//! - [`trajectory`]: TUM, KITTI and EuRoC trajectory files; [`ply`]: point clouds;
//! - [`image_io`]: frames decoded to 8-bit gray, PNGs written;
//! - [`timestamp`]: timestamps kept exactly as the dataset wrote them;
//! - [`text`]: the text-file conventions every parser shares.
//!
//! Dataset layouts live in `monocle-datasets`, ROS bags in `monocle-rosbag`.
//!
//! Every file is written atomically ([`atomic`]). Every malformed input is an [`IoError`] that
//! names the file (and the line where there is one).

pub mod atomic;
pub mod calibration;
mod error;
pub mod image_io;
pub mod ply;
pub mod text;
pub mod timestamp;
pub mod trajectory;

pub use error::IoError;
pub use timestamp::Timestamp;
