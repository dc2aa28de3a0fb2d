//! Input and output for monocular visual odometry.
//!
//! - [`calibration`]: camera calibration files, one module per format (monocle's `K.txt` and
//!   `camera.toml`, KITTI `calib.txt`, TUM mono `camera.txt`, OpenCV YAML / XML, Kalibr, ROS
//!   `camera_info`, EuRoC `sensor.yaml`), read into one [`calibration::Calibration`];
//! - [`dataset`]: the [`dataset::Dataset`] trait and loaders for image folders, the official
//!   KITTI odometry layout, the Malaga extract and the VAMR parking layout, auto-detected.
//! - [`trajectory`]: TUM and KITTI trajectory files; [`ply`]: point clouds.
//! - [`bag`]: ROS 1 bags and ROS 2 MCAP bags, streamed; their camera messages decoded.
//! - [`timestamp`]: timestamps kept exactly as the dataset wrote them.
//!
//! Every file is written atomically ([`atomic`]). Every malformed input is an [`IoError`] that names the file (and the line where there is one).

pub mod atomic;
pub mod bag;
pub mod calibration;
pub mod dataset;
mod error;
pub mod image_io;
pub mod ply;
pub mod text;
pub mod timestamp;
pub mod trajectory;

pub use dataset::{open_dataset, open_dataset_with, Dataset, Frame, Layout, OpenOptions};
pub use error::IoError;
pub use timestamp::Timestamp;
